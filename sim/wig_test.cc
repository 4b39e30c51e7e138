#include "sim/wig.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>

#include "core/error.h"
#include "core/parallel.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

const Head& TestHead() {
  static const Head head = Head::Build(HeadOptions{}, ".");
  return head;
}

WigOptions SmallWig(int64_t strands) {
  WigOptions o;
  o.num_strands = strands;
  return o;
}

// The default long straight wig with 5k strands, generated once.
const Wig& DefaultWig() {
  static const Wig wig = GenerateWig(SmallWig(5000), TestHead(), 1, ".");
  return wig;
}

TEST(Wig, CountsAndSegmentLengths) {
  const Wig& wig = DefaultWig();
  ASSERT_EQ(wig.strands.NumStrands(), 5000);
  ASSERT_EQ(wig.wisp_id.size(), 5000u);
  EXPECT_NO_THROW(wig.strands.Validate("wig"));
  double lo = 1, hi = 0;
  for (int64_t i = 0; i < wig.strands.NumStrands(); ++i) {
    const auto s = wig.strands.Strand(i);
    ASSERT_GE(s.size(), 2u);
    for (size_t k = 1; k < s.size(); ++k) {
      const double l = (s[k] - s[k - 1]).norm();
      lo = std::min(lo, l);
      hi = std::max(hi, l);
    }
  }
  EXPECT_GE(lo, 0.001);
  EXPECT_LE(hi, 0.002);
  EXPECT_EQ(wig.summary.strands, 5000);
  EXPECT_EQ(wig.summary.points, wig.strands.NumPoints());
}

TEST(Wig, NoPointInsideTheHead) {
  const Wig& wig = DefaultWig();
  const Head& head = TestHead();
  int64_t inside = 0;
  float worst = 1;
  for (const auto& p : wig.strands.points) {
    const float d = head.SignedDistance(p);
    inside += d < 0;
    worst = std::min(worst, d);
  }
  EXPECT_EQ(inside, 0) << "deepest point " << worst * 1000 << " mm";
}

TEST(Wig, RootsOnTheScalpAndAreaUniform) {
  const Wig& wig = DefaultWig();
  const Head& head = TestHead();
  constexpr int kBins = 6;
  auto bin_of = [&](const Eigen::Vector3f& p) {
    const float a = head.Azimuth(p) + std::numbers::pi_v<float>;
    return std::min(kBins - 1, static_cast<int>(a / (2 * std::numbers::pi_v<float>)*kBins));
  };
  std::vector<int> counts(kBins, 0);
  for (int64_t i = 0; i < wig.strands.NumStrands(); ++i) {
    const Eigen::Vector3f& r = wig.strands.Strand(i)[0];
    ASSERT_LT(std::abs(head.SignedDistance(r)), 0.001f);
    ASSERT_GE(r.y(), head.HairlineY(head.Azimuth(r)) - 0.001f);
    ++counts[bin_of(r)];
  }
  // Expected share of each azimuth sector: scalp area by a lattice on the mesh.
  const TriangleMesh& mesh = head.mesh();
  const std::vector<double> areas = mesh.TriangleAreas();
  std::vector<double> bin_area(kBins, 0);
  double total = 0;
  for (int32_t t : head.scalp_triangles()) {
    const auto& tri = mesh.triangles[t];
    constexpr int kN = 5;
    for (int i = 0; i < kN; ++i)
      for (int j = 0; i + j < kN; ++j) {
        const Eigen::Vector3f& a = mesh.vertices[tri[0]];
        const Eigen::Vector3f p = a + (i + 1.0f / 3) / kN * (mesh.vertices[tri[1]] - a) +
                                  (j + 1.0f / 3) / kN * (mesh.vertices[tri[2]] - a);
        if (!head.AboveHairline(p)) continue;
        bin_area[bin_of(p)] += areas[t];
        total += areas[t];
      }
  }
  double chi2 = 0;
  for (int b = 0; b < kBins; ++b) {
    const double expected = 5000 * bin_area[b] / total;
    chi2 += (counts[b] - expected) * (counts[b] - expected) / expected;
  }
  EXPECT_LT(chi2, 20.5);  // p = 0.001 for 5 degrees of freedom
}

TEST(Wig, SameSeedSameWigAtAnyThreadCount) {
  const WigOptions o = SmallWig(1500);
  SetThreadCount(1);
  const Wig a = GenerateWig(o, TestHead(), 7, ".");
  SetThreadCount(2);
  const Wig b = GenerateWig(o, TestHead(), 7, ".");
  SetThreadCount(0);
  ASSERT_EQ(a.strands.offsets, b.strands.offsets);
  EXPECT_EQ(a.wisp_id, b.wisp_id);
  bool same = true;
  for (size_t i = 0; i < a.strands.points.size(); ++i)
    same = same && a.strands.points[i] == b.strands.points[i];
  EXPECT_TRUE(same);
  const Wig c = GenerateWig(o, TestHead(), 8, ".");
  ASSERT_EQ(c.strands.NumStrands(), a.strands.NumStrands());
  EXPECT_GT((c.strands.Strand(0)[0] - a.strands.Strand(0)[0]).norm(), 1e-4f);
  EXPECT_NE(c.wisp_id, a.wisp_id);
}

// Lateral spread of the wisps at arc fraction t: the mean distance of each
// member's point at t to the closest point of its wisp's mean strand (the mean
// of the members' points at equal arc fractions).
double WispSpread(const Wig& wig, double t) {
  constexpr int kSamples = 60;
  std::map<int32_t, std::vector<int64_t>> by_wisp;
  for (int64_t i = 0; i < wig.strands.NumStrands(); ++i) by_wisp[wig.wisp_id[i]].push_back(i);
  auto at = [&](int64_t i, double f) {
    const auto s = wig.strands.Strand(i);
    return s[static_cast<size_t>(std::lround(f * (s.size() - 1)))];
  };
  double sum = 0;
  int64_t count = 0;
  for (const auto& [w, members] : by_wisp) {
    std::vector<Eigen::Vector3f> mean(kSamples + 1, Eigen::Vector3f::Zero());
    for (int64_t i : members)
      for (int k = 0; k <= kSamples; ++k) mean[k] += at(i, double(k) / kSamples) / members.size();
    for (int64_t i : members) {
      const Eigen::Vector3f p = at(i, t);
      float best = 1e9f;
      for (int k = 0; k < kSamples; ++k)
        best = std::min(best,
                        (ClosestPointOnTriangle(p, mean[k], mean[k + 1], mean[k + 1]) - p).norm());
      sum += best;
      ++count;
    }
  }
  return sum / count;
}

TEST(Wig, WispIdsAndClumping) {
  WigOptions o = SmallWig(2000);
  o.wisp_size = 40;
  o.length_sigma_m = 0;  // tips at one arc length (else the length spread dominates)
  o.clump_strength = 0;
  const Wig loose = GenerateWig(o, TestHead(), 3, ".");
  o.clump_strength = 0.8;
  const Wig clumped = GenerateWig(o, TestHead(), 3, ".");
  // ids in [0, k) with k = 2000 / 40, every id used (empty clusters are dropped).
  std::vector<int> used(50, 0);
  for (int32_t id : clumped.wisp_id) {
    ASSERT_GE(id, 0);
    ASSERT_LT(id, 50);
    used[id] = 1;
  }
  EXPECT_EQ(clumped.summary.wisps,
            *std::max_element(clumped.wisp_id.begin(), clumped.wisp_id.end()) + 1);
  EXPECT_GE(clumped.summary.wisps, 45);
  EXPECT_EQ(loose.wisp_id, clumped.wisp_id);  // clustering depends on the roots only
  // Clumping: the same roots; the lateral spread near the tips shrinks (by
  // about the pull, 0.8 * 0.9^1.5 = 0.68 at 90% of the length, less what
  // collision and the root spacing along the flow give back).
  for (int64_t i = 0; i < loose.strands.NumStrands(); ++i)
    ASSERT_EQ(loose.strands.Strand(i)[0], clumped.strands.Strand(i)[0]);
  const double loose_90 = WispSpread(loose, 0.9), clumped_90 = WispSpread(clumped, 0.9);
  EXPECT_LT(clumped_90, 0.6 * loose_90) << loose_90 << " vs " << clumped_90;
  EXPECT_LT(WispSpread(clumped, 0.75), 0.7 * WispSpread(loose, 0.75));
  EXPECT_LT(WispSpread(clumped, 0.5), WispSpread(loose, 0.5));
  // A wisp's roots are compact: mean root distance to the wisp centroid is a
  // few mm for ~40 roots over ~600 cm^2 (about 1.1 cm^2 each... ~15 cm^2 per wisp).
  EXPECT_LT(WispSpread(clumped, 0.0), 0.02);
}

// The "wisp" clumping profile (clump_onset_m > 0, as in scenes/default.json):
// from clump_onset_m on, every member stays near its wisp's centre strand along
// the whole length, within about wisp_radius_m along the hair layer (the soft
// cap) and wisp_thickness_m across it, so wisps are ribbons a person can see.
TEST(Wig, WispProfileHoldsStrandsNearTheCentreStrand) {
  WigOptions o = SmallWig(3000);
  o.wisp_size = 200;
  o.clump_strength = 0.6;
  o.clump_normal_strength = 0.98;
  o.clump_onset_m = 0.04;
  o.wisp_radius_m = 0.008;
  o.wisp_thickness_m = 0.0007;
  const Wig wig = GenerateWig(o, TestHead(), 4, ".");
  // Loose: the same roots and growth, no clumping at all.
  WigOptions lo = o;
  lo.clump_strength = 0;
  lo.clump_normal_strength = 0;
  lo.wisp_radius_m = 0;
  lo.wisp_thickness_m = 0;
  const Wig loose = GenerateWig(lo, TestHead(), 4, ".");
  // The centre strand of each wisp, as the generator picks it: the member whose
  // root is closest to the wisp's root centroid.
  const int32_t wisps = wig.summary.wisps;
  ASSERT_GE(wisps, 13);
  std::vector<Eigen::Vector3d> centroid(wisps, Eigen::Vector3d::Zero());
  std::vector<int> members(wisps, 0);
  for (int64_t i = 0; i < wig.strands.NumStrands(); ++i) {
    centroid[wig.wisp_id[i]] += wig.strands.Strand(i)[0].cast<double>();
    ++members[wig.wisp_id[i]];
  }
  std::vector<int64_t> centre(wisps, -1);
  std::vector<double> best(wisps, 1e9);
  for (int64_t i = 0; i < wig.strands.NumStrands(); ++i) {
    const int32_t w = wig.wisp_id[i];
    const double d = (wig.strands.Strand(i)[0].cast<double>() - centroid[w] / members[w]).norm();
    if (d < best[w]) {
      best[w] = d;
      centre[w] = i;
    }
  }
  // Distance of each member's point at arc fraction t to its centre strand's polyline.
  auto distances = [&](const Wig& g, double t) {
    std::vector<float> out;
    for (int64_t i = 0; i < g.strands.NumStrands(); ++i) {
      const int64_t c = centre[g.wisp_id[i]];
      if (c == i) continue;
      const auto s = g.strands.Strand(i);
      const auto cs = g.strands.Strand(c);
      const Eigen::Vector3f p = s[static_cast<size_t>(std::lround(t * (s.size() - 1)))];
      float d = 1e9f;
      for (size_t k = 0; k + 1 < cs.size(); ++k)
        d = std::min(d, (ClosestPointOnTriangle(p, cs[k], cs[k + 1], cs[k + 1]) - p).norm());
      out.push_back(d);
    }
    std::sort(out.begin(), out.end());
    return out;
  };
  for (double t : {0.25, 0.5, 0.75}) {
    const std::vector<float> d = distances(wig, t), dl = distances(loose, t);
    const float median = d[d.size() / 2], p95 = d[d.size() * 95 / 100];
    const float loose_median = dl[dl.size() / 2];
    // The soft cap: nearly every member within the wisp radius (plus the thickness).
    EXPECT_LT(p95, o.wisp_radius_m + o.wisp_thickness_m) << "t " << t;
    EXPECT_LT(median, 0.75 * o.wisp_radius_m) << "t " << t;
    // Unclumped, the same members spread over the wisp's root footprint (~2 cm).
    EXPECT_GT(loose_median, 1.5 * median) << "t " << t;
  }
  // Roots do not move.
  for (int64_t i = 0; i < wig.strands.NumStrands(); ++i)
    ASSERT_EQ(wig.strands.Strand(i)[0], loose.strands.Strand(i)[0]);
}

TEST(Wig, LengthDistribution) {
  for (const char* preset : {"long_straight", "short", "curly"}) {
    WigOptions o = WigPreset(preset);
    o.num_strands = 1000;
    const Wig wig = GenerateWig(o, TestHead(), 5, ".");
    const std::vector<double> lengths = wig.strands.StrandLengths();
    double mean = 0, var = 0;
    for (double l : lengths) mean += l / lengths.size();
    for (double l : lengths) var += (l - mean) * (l - mean) / lengths.size();
    EXPECT_NEAR(mean, o.length_m, 0.05 * o.length_m) << preset;
    EXPECT_NEAR(std::sqrt(var), o.length_sigma_m, 0.3 * o.length_sigma_m) << preset;
  }
}

TEST(Wig, StraightHairHangsDown) {
  const Wig& wig = DefaultWig();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int64_t i = 0; i < wig.strands.NumStrands(); ++i) {
    const auto s = wig.strands.Strand(i);
    const size_t half = s.size() / 2;
    mean += (s.back() - s[half]).cast<double>().normalized();
  }
  mean /= wig.strands.NumStrands();
  EXPECT_GT(mean.normalized().dot(-Eigen::Vector3d::UnitY()), 0.95) << mean.transpose();
  EXPECT_GT(mean.norm(), 0.85);  // and they agree with one another
}

TEST(Wig, CurlyStrandsHaveTheHelixRadius) {
  WigOptions o = WigPreset("curly");
  o.num_strands = 300;
  o.clump_strength = 0;
  o.direction_noise_deg = 0;
  o.curl_radius_sigma = 0;
  const Wig wig = GenerateWig(o, TestHead(), 9, ".");
  // The axis is the moving average of the points over one turn (for a
  // circular helix that average is exactly the axis point).
  const double turn_arc = std::hypot(o.curl_period_m, 2 * std::numbers::pi * o.curl_radius_m);
  double sum = 0;
  int64_t count = 0;
  for (int64_t i = 0; i < wig.strands.NumStrands(); ++i) {
    const auto s = wig.strands.Strand(i);
    const double step = wig.strands.StrandLengths()[i] / (s.size() - 1);
    const int half = static_cast<int>(std::lround(turn_arc / step / 2));
    const int start = static_cast<int>((o.style_ramp_m + 0.02) / step) + half;
    for (int k = start; k + half < static_cast<int>(s.size()); ++k) {
      Eigen::Vector3d axis = Eigen::Vector3d::Zero();
      for (int j = k - half; j < k + half; ++j) axis += s[j].cast<double>();
      axis /= 2 * half;
      sum += (s[k].cast<double>() - axis).norm();
      ++count;
    }
  }
  ASSERT_GT(count, 1000);
  EXPECT_NEAR(sum / count, o.curl_radius_m, 0.2 * o.curl_radius_m);
}

TEST(Wig, DensityDisabledAndOptions) {
  WigOptions o;
  o.density_per_cm2 = 5;
  const Wig wig = GenerateWig(o, TestHead(), 1, ".");
  EXPECT_EQ(wig.strands.NumStrands(), std::llround(5 * TestHead().ScalpArea() * 1e4));
  o = WigOptions{};
  o.enabled = false;
  EXPECT_EQ(GenerateWig(o, TestHead(), 1, ".").strands.NumStrands(), 0);
  for (const auto& name : WigPresetNames()) EXPECT_NO_THROW(CheckOptions(WigPreset(name)));
  EXPECT_THROW(WigPreset("mohawk"), Error);
  o = WigOptions{};
  o.segment_length_m = 0;
  EXPECT_THROW(CheckOptions(o), Error);
  o = WigOptions{};
  o.clump_strength = 1.5;
  EXPECT_THROW(CheckOptions(o), Error);
  o = WigOptions{};
  EXPECT_THROW(OptionsFromJson(Json::parse(R"({"lenght_m": 0.2})"), &o, "scene.json"), Error);
  OptionsFromJson(Json::parse(R"({"length_m": 0.2, "curl_radius_m": 0.01})"), &o, "scene.json");
  EXPECT_EQ(o.length_m, 0.2);
  o = WigOptions{};
  o.strand_file = "missing.tfx";
  try {
    GenerateWig(o, TestHead(), 1, "/nonexistent_dir");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("missing.tfx"), std::string::npos) << e.what();
  }
}

TEST(Wig, ClusterRootsIsKMeans) {
  // Two well-separated blobs of 50 roots and wisp_size 50: two clusters, one per blob.
  std::vector<Eigen::Vector3f> roots;
  Rng rng(1);
  for (int b = 0; b < 2; ++b)
    for (int i = 0; i < 50; ++i)
      roots.emplace_back(b * 0.1f + 0.005f * static_cast<float>(rng.Normal()),
                         0.005f * static_cast<float>(rng.Normal()), 0.0f);
  const std::vector<int32_t> id = ClusterRoots(roots, {}, 0.0, 50, 10, 3);
  for (int i = 1; i < 50; ++i) EXPECT_EQ(id[i], id[0]);
  for (int i = 51; i < 100; ++i) EXPECT_EQ(id[i], id[50]);
  EXPECT_NE(id[0], id[50]);
}

TEST(Wig, ClusterRootsElongatesWispsAlongTheFlow) {
  // A 20 x 20 cm grid of roots (2 mm pitch) whose flow is +y: with elongation 4
  // the wisps' root extent along y is several times that along x; without, about equal.
  std::vector<Eigen::Vector3f> roots, dirs;
  for (int i = 0; i < 100; ++i)
    for (int j = 0; j < 100; ++j) {
      roots.emplace_back(0.002f * i, 0.002f * j, 0.0f);
      dirs.emplace_back(0.0f, 1.0f, 0.0f);
    }
  auto aspect = [&](double elongation) {
    const std::vector<int32_t> id = ClusterRoots(roots, dirs, 0.0, 400, 20, 5, elongation);
    const int k = *std::max_element(id.begin(), id.end()) + 1;
    std::vector<Eigen::Vector2d> mean(k, Eigen::Vector2d::Zero()), var(k, Eigen::Vector2d::Zero());
    std::vector<int> count(k, 0);
    for (size_t i = 0; i < roots.size(); ++i) {
      mean[id[i]] += roots[i].head<2>().cast<double>();
      ++count[id[i]];
    }
    for (int c = 0; c < k; ++c) mean[c] /= std::max(1, count[c]);
    for (size_t i = 0; i < roots.size(); ++i)
      var[id[i]] += (roots[i].head<2>().cast<double>() - mean[id[i]]).cwiseAbs2();
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    for (int c = 0; c < k; ++c) sum += var[c];
    return std::sqrt(sum.y() / sum.x());  // RMS extent along y over that along x
  };
  EXPECT_NEAR(aspect(1.0), 1.0, 0.3);
  EXPECT_GT(aspect(4.0), 2.5);
}

TEST(Wig, ExternalStrandFileFromSharedData) {
  HAIRLAB_REQUIRE_SHARED_DATA();
  const auto data = testing::SharedDataDir();
  // sintel_hair.tfx and sintel.obj share Blender units (cm) and their frame.
  HeadOptions ho;
  ho.mesh_file = "heads/sintel.obj";
  ho.mesh_units = "cm";
  ho.mesh_translation_m = {0, 0.12 - 0.455239, 0};
  const Head head = Head::Build(ho, data);  // relative to base_dir
  WigOptions o;
  o.strand_file = "hair/sintel_hair.tfx";
  o.strand_units = "cm";
  o.strand_translation_m = ho.mesh_translation_m;
  o.wisp_size = 10;
  o.children.enabled = false;  // the guides alone
  const Wig wig = GenerateWig(o, head, 1, data);
  ASSERT_EQ(wig.strands.NumStrands(), 228);
  ASSERT_EQ(wig.wisp_id.size(), 228u);
  for (int32_t id : wig.wisp_id) {
    ASSERT_GE(id, 0);
    ASSERT_LT(id, 23);
  }
  EXPECT_GE(wig.summary.wisps, 18);
  // Roots are the ends at the scalp: nearer the head than the tips, and close to it.
  std::vector<float> root_d;
  for (int64_t i = 0; i < wig.strands.NumStrands(); ++i) {
    const auto s = wig.strands.Strand(i);
    EXPECT_LE(std::abs(head.SignedDistance(s.front())), std::abs(head.SignedDistance(s.back())));
    root_d.push_back(std::abs(head.SignedDistance(s.front())));
  }
  std::sort(root_d.begin(), root_d.end());
  EXPECT_LT(root_d[root_d.size() / 2], 0.01f);
  // Placement in metres: the hair's top is near the head's top.
  EXPECT_NEAR(wig.strands.Bounds().max().y(), 0.12f + 0.0216f, 0.002f);
}

}  // namespace
}  // namespace hairlab
