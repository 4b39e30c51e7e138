#include "sim/head.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <numbers>

#include "core/error.h"
#include "core/rng.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

const Head& ProceduralHead() {
  static const Head head = Head::Build(HeadOptions{}, ".");
  return head;
}

TEST(Head, ProceduralMeshIsClosedAndSized) {
  const Head& head = ProceduralHead();
  const TriangleMesh& mesh = head.mesh();
  EXPECT_GE(mesh.NumTriangles(), 20000);
  EXPECT_LE(mesh.NumTriangles(), 60000);
  // Closed: every edge is shared by exactly two triangles, in opposite directions.
  std::map<std::pair<int, int>, int> directed;
  for (const auto& t : mesh.triangles)
    for (int k = 0; k < 3; ++k) ++directed[{t[k], t[(k + 1) % 3]}];
  int64_t unmatched = 0;
  for (const auto& [e, n] : directed) {
    EXPECT_EQ(n, 1);
    auto it = directed.find({e.second, e.first});
    if (it == directed.end() || it->second != 1) ++unmatched;
  }
  EXPECT_EQ(unmatched, 0);
  // Adult dimensions: top at +0.12, breadth ~15.5 cm, neck cut at -0.30.
  const Eigen::AlignedBox3f box = mesh.Bounds();
  EXPECT_NEAR(box.max().y(), 0.12f, 0.004f);
  EXPECT_NEAR(box.min().y(), -0.30f, 0.004f);
  EXPECT_NEAR(box.sizes().x(), 0.155 + 2 * 0.008, 0.02);  // ears stick out a little
  EXPECT_NEAR(head.top_y(), 0.12f, 1e-6f);
  // Outward orientation: the enclosed volume (divergence theorem) is positive,
  // about a head and neck (~4-6 litres).
  double volume = 0;
  for (const auto& t : mesh.triangles)
    volume += mesh.vertices[t[0]].cast<double>().dot(
                  mesh.vertices[t[1]].cast<double>().cross(mesh.vertices[t[2]].cast<double>())) /
              6.0;
  EXPECT_GT(volume, 0.0035);
  EXPECT_LT(volume, 0.0075);
}

TEST(Head, ProceduralSdfSignsAndGradient) {
  const Head& head = ProceduralHead();
  EXPECT_LT(head.SignedDistance(Eigen::Vector3f(0, 0.03f, 0)), -0.05f);
  EXPECT_NEAR(head.SignedDistance(Eigen::Vector3f(0, 0.22f, -0.01f)), 0.10f, 0.005f);
  EXPECT_GT(head.SignedDistance(Eigen::Vector3f(0.3f, 0, 0)), 0.15f);
  // The vertices lie on the zero level; gradients point outward, away from the centre.
  const TriangleMesh& mesh = head.mesh();
  double max_abs = 0;
  for (size_t i = 0; i < mesh.vertices.size(); i += 37)
    max_abs = std::max<double>(max_abs, std::abs(head.SignedDistance(mesh.vertices[i])));
  EXPECT_LT(max_abs, 2e-4);
  EXPECT_GT(head.Gradient(Eigen::Vector3f(0, 0.12f, -0.01f)).dot(Eigen::Vector3f::UnitY()), 0.99f);
  EXPECT_GT(head.Gradient(Eigen::Vector3f(0, 0.03f, -0.11f)).dot(-Eigen::Vector3f::UnitZ()), 0.95f);
  EXPECT_NEAR(head.Gradient(Eigen::Vector3f(0.2f, 0.05f, 0)).norm(), 1.0f, 1e-5f);
  // PushOut reaches the clearance.
  const Eigen::Vector3f q = head.PushOut(Eigen::Vector3f(0.05f, 0.08f, -0.03f), 0.002f);
  EXPECT_GE(head.SignedDistance(q), 0.002f - 1e-6f);
}

TEST(Head, ScalpAreaAndHairline) {
  const Head& head = ProceduralHead();
  // An adult scalp is ~500-700 cm^2.
  EXPECT_GT(head.ScalpArea(), 0.045);
  EXPECT_LT(head.ScalpArea(), 0.075);
  EXPECT_NEAR(head.HairlineY(0), 0.12f - 0.065f, 1e-6f);
  EXPECT_NEAR(head.HairlineY(std::numbers::pi_v<float> / 2), 0.12f - 0.095f, 1e-6f);
  EXPECT_NEAR(head.HairlineY(std::numbers::pi_v<float>), 0.12f - 0.15f, 1e-6f);
  EXPECT_FALSE(head.AboveHairline(Eigen::Vector3f(0, 0.0f, 0.09f)));  // the face
  EXPECT_TRUE(head.AboveHairline(Eigen::Vector3f(0, 0.0f, -0.11f)));  // the back
  Rng rng(7);
  for (int i = 0; i < 2000; ++i) {
    const ScalpPoint s = head.SampleScalp(rng);
    ASSERT_TRUE(head.AboveHairline(s.position));
    ASSERT_LT(std::abs(head.SignedDistance(s.position)), 1e-4f);
    ASSERT_NEAR(s.normal.norm(), 1.0f, 1e-4f);
  }
}

TEST(Head, ScalpSamplingIsAreaUniform) {
  const Head& head = ProceduralHead();
  // Equal-area bins: split the scalp triangles into 8 azimuth sectors and
  // compare sample counts with each sector's area share (chi-square, 7 dof).
  const TriangleMesh& mesh = head.mesh();
  const std::vector<double> areas = mesh.TriangleAreas();
  constexpr int kBins = 8;
  auto bin_of = [&](const Eigen::Vector3f& p) {
    const float a = head.Azimuth(p) + std::numbers::pi_v<float>;
    return std::min(kBins - 1, static_cast<int>(a / (2 * std::numbers::pi_v<float>)*kBins));
  };
  // Area per bin by a fine lattice on each scalp triangle (above the hairline only).
  std::vector<double> bin_area(kBins, 0);
  for (int32_t t : head.scalp_triangles()) {
    const auto& tri = mesh.triangles[t];
    constexpr int kN = 6;
    for (int i = 0; i < kN; ++i)
      for (int j = 0; i + j < kN; ++j) {
        const float u = (i + 1.0f / 3) / kN, w = (j + 1.0f / 3) / kN;
        const Eigen::Vector3f& a = mesh.vertices[tri[0]];
        const Eigen::Vector3f p =
            a + u * (mesh.vertices[tri[1]] - a) + w * (mesh.vertices[tri[2]] - a);
        if (head.AboveHairline(p)) bin_area[bin_of(p)] += areas[t] / (kN * (kN + 1) / 2);
      }
  }
  double total_area = 0;
  for (double a : bin_area) total_area += a;
  EXPECT_NEAR(total_area, head.ScalpArea(), 0.01 * head.ScalpArea());
  constexpr int kSamples = 40000;
  std::vector<int> counts(kBins, 0);
  for (int i = 0; i < kSamples; ++i) {
    Rng rng(11, {static_cast<uint64_t>(i)});
    ++counts[bin_of(head.SampleScalp(rng).position)];
  }
  double chi2 = 0;
  for (int b = 0; b < kBins; ++b) {
    const double expected = kSamples * bin_area[b] / total_area;
    chi2 += (counts[b] - expected) * (counts[b] - expected) / expected;
  }
  EXPECT_LT(chi2, 24.3);  // p = 0.001 for 7 degrees of freedom
}

TEST(Head, OptionsCheck) {
  HeadOptions o;
  o.mesh_units = "in";
  EXPECT_THROW(CheckOptions(o), Error);
  o = HeadOptions{};
  o.mesh_scale = 0;
  EXPECT_THROW(CheckOptions(o), Error);
  o = HeadOptions{};
  o.mesh_voxel_m = 0.5;
  EXPECT_THROW(CheckOptions(o), Error);
  o = HeadOptions{};
  o.mesh_file = "does_not_exist.obj";
  try {
    Head::Build(o, "/nonexistent_dir");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("does_not_exist.obj"), std::string::npos) << e.what();
  }
}

TEST(Head, EulerAndPlacement) {
  const Eigen::Matrix3d r = EulerXyzDegrees({90, 0, 0});
  EXPECT_TRUE((r * Eigen::Vector3d::UnitY()).isApprox(Eigen::Vector3d::UnitZ(), 1e-12));
  const Eigen::Matrix3d r2 = EulerXyzDegrees({90, 0, 90});  // x first, then z
  EXPECT_TRUE((r2 * Eigen::Vector3d::UnitY()).isApprox(Eigen::Vector3d::UnitZ(), 1e-12));
  EXPECT_TRUE((r2 * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), 1e-12));
  const Placement p = MakePlacement({1, 2, 3}, {0, 0, 0}, 0.01);
  EXPECT_TRUE((p * Eigen::Vector3f(100, 0, 0)).isApprox(Eigen::Vector3f(2, 2, 3)));
}

// sintel.obj (Blender units = cm) placed with its top at y = 0.12 m.
HeadOptions SintelHeadOptions() {
  HeadOptions o;
  o.mesh_file = (testing::SharedDataDir() / "heads/sintel.obj").string();
  o.mesh_units = "cm";
  o.mesh_translation_m = {0, 0.12 - 0.455239, 0};
  return o;
}

TEST(Head, MeshHeadFromSharedData) {
  HAIRLAB_REQUIRE_SHARED_DATA();
  const Head head = Head::Build(SintelHeadOptions(), ".");
  EXPECT_FALSE(head.procedural());
  EXPECT_NEAR(head.top_y(), 0.12f, 1e-5f);
  // Inside the cranium, above the head, beside it.
  EXPECT_LT(head.SignedDistance(head.cranium_centre()), -0.04f);
  EXPECT_NEAR(head.SignedDistance(
                  Eigen::Vector3f(head.cranium_centre().x(), 0.22f, head.cranium_centre().z())),
              0.10f, 0.005f);
  EXPECT_GT(head.SignedDistance(Eigen::Vector3f(0.4f, 0.1f, 0)), 0.1f);
  EXPECT_GT(
      head.Gradient(Eigen::Vector3f(head.cranium_centre().x(), 0.125f, head.cranium_centre().z()))
          .y(),
      0.9f);
  // Mesh vertices are on the zero level of the voxel SDF within a voxel's interpolation error.
  double sum = 0;
  for (const auto& v : head.mesh().vertices) sum += std::abs(head.SignedDistance(v));
  EXPECT_LT(sum / head.mesh().NumVertices(), 0.001);
  EXPECT_GT(head.ScalpArea(), 0.03);
  EXPECT_LT(head.ScalpArea(), 0.10);
  Rng rng(3);
  for (int i = 0; i < 500; ++i) {
    const ScalpPoint s = head.SampleScalp(rng);
    ASSERT_TRUE(head.AboveHairline(s.position));
    ASSERT_LT(std::abs(head.SignedDistance(s.position)), 2e-4f);
  }
}

}  // namespace
}  // namespace hairlab

namespace hairlab {
namespace {

TEST(HeadBody, ProceduralShouldersAndTorsoAreClothedAndCollide) {
  HeadOptions o;
  o.body = true;
  const Head body = Head::Build(o, ".");
  const Head& bare = ProceduralHead();
  EXPECT_TRUE(bare.body_mesh().vertices.empty());  // off by default: as before
  const Eigen::AlignedBox3f box = body.body_mesh().Bounds();
  EXPECT_GT(body.body_mesh().NumTriangles(), 5000);
  EXPECT_NEAR(box.sizes().x(), 0.40, 0.02);           // shoulder width
  EXPECT_NEAR(box.min().y(), -0.70, 0.01);            // cut below the sensors' view
  EXPECT_LT(box.max().y(), body.top_y() - 0.2f);      // clothing starts below the neck
  // The skin keeps the head and the neck above the shoulders.
  EXPECT_NEAR(body.mesh().Bounds().max().y(), 0.12f, 0.004f);
  EXPECT_GT(body.mesh().Bounds().min().y(), -0.26f);
  // The body is part of the signed distance (hair drapes over the shoulders).
  const Eigen::Vector3f shoulder(0.15f, body.top_y() - 0.35f, -0.02f);
  EXPECT_LT(body.SignedDistance(shoulder), 0.0f);
  EXPECT_GT(bare.SignedDistance(shoulder), 0.05f);
  // The head itself is unchanged far from the body.
  const Eigen::Vector3f above(0, 0.2f, 0);
  EXPECT_FLOAT_EQ(body.SignedDistance(above), bare.SignedDistance(above));
  EXPECT_NEAR(body.ScalpArea() / bare.ScalpArea(), 1.0, 0.02);  // remeshed over a larger box
}

TEST(HeadBody, MeshBustsTakeClothingBelowTheCollar) {
  HAIRLAB_REQUIRE_SHARED_DATA();
  HeadOptions o;
  o.mesh_file = "heads/sintel_full_head.obj";
  o.body = true;
  const Head head = Head::Build(o, testing::SharedDataDir());
  const float collar = head.top_y() - static_cast<float>(o.clothing_below_m);
  ASSERT_GT(head.body_mesh().NumTriangles(), 0);
  for (const Eigen::Vector3i& t : head.body_mesh().triangles)
    ASSERT_LT((head.body_mesh().vertices[t[0]] + head.body_mesh().vertices[t[1]] +
               head.body_mesh().vertices[t[2]]).y() / 3, collar);
  for (const Eigen::Vector3i& t : head.mesh().triangles)
    ASSERT_GE((head.mesh().vertices[t[0]] + head.mesh().vertices[t[1]] + head.mesh().vertices[t[2]])
                  .y() / 3, collar);
  o.body = false;
  const Head bare = Head::Build(o, testing::SharedDataDir());
  EXPECT_EQ(bare.mesh().NumTriangles(), head.mesh().NumTriangles() + head.body_mesh().NumTriangles());
}

}  // namespace
}  // namespace hairlab
