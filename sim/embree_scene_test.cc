#include "sim/embree_scene.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "core/rng.h"
#include "sim/fast_math.h"
#include "sim/scene.h"

namespace hairlab {
namespace {

// Three strands laid out one after another in the curve buffer (with the NaN
// vertex between two): each hit reports its own true strand, albedo scale and
// tangent, and a ray through where a segment joining two strands would lie
// hits nothing.
TEST(EmbreeScene, CurveHitsReportTheirStrandAndNothingJoinsStrands) {
  SceneOptions options;
  options.hair.albedo_variation = 0.3;
  SceneGeometry g;
  g.fibre_radius_m = 1e-3f;
  const std::vector<Eigen::Vector3f> s0{{0, 0, 0}, {0.1f, 0, 0}, {0.2f, 0, 0}};
  const std::vector<Eigen::Vector3f> s1{{0.2f, 0.05f, 0}, {0.1f, 0.05f, 0}, {0, 0.05f, 0}};
  const std::vector<Eigen::Vector3f> s2{{0, 0.1f, 0}, {0, 0.2f, 0}};
  g.hair.AddStrand(s0);
  g.hair.AddStrand(s1);
  g.hair.AddStrand(s2);
  g.strand_ids = {7, 3, 5};
  const EmbreeScene scene(std::move(g), options);
  EXPECT_EQ(scene.num_curve_segments(), 5);
  const Eigen::Vector3f dir(0, 0, 1);
  struct Case {
    Eigen::Vector3f at;
    int32_t strand;
    Eigen::Vector3f tangent;
  };
  const std::vector<Case> cases{{{0.05f, 0, 0}, 7, {1, 0, 0}},
                                {{0.15f, 0, 0}, 7, {1, 0, 0}},
                                {{0.15f, 0.05f, 0}, 3, {-1, 0, 0}},
                                {{0.05f, 0.05f, 0}, 3, {-1, 0, 0}},
                                {{0, 0.15f, 0}, 5, {0, 1, 0}}};
  for (const Case& c : cases) {
    const Hit hit = scene.Intersect(c.at - dir, dir);
    ASSERT_EQ(hit.surface, Surface::kHair) << c.at.transpose();
    EXPECT_EQ(hit.strand, c.strand);
    EXPECT_NEAR((hit.tangent - c.tangent).norm(), 0, 1e-6);
    EXPECT_EQ(hit.albedo_scale, scene.StrandAlbedoScale(c.strand));
    EXPECT_NEAR(hit.t, 1.0f, 2e-3f);
  }
  // Where the joins of strand 0's end to strand 1's start, and of strand 1's
  // end to strand 2's start, would be.
  for (const Eigen::Vector3f& at :
       {Eigen::Vector3f(0.2f, 0.025f, 0), Eigen::Vector3f(0, 0.075f, 0)})
    EXPECT_FALSE(scene.Intersect(at - dir, dir).Valid()) << at.transpose();
  for (const Eigen::Vector3f& at :
       {Eigen::Vector3f(0.1f, 0.025f, 0), Eigen::Vector3f(0.1f, 0.075f, 0)})
    EXPECT_FALSE(scene.Intersect(at - dir, dir).Valid()) << at.transpose();
}

// The lane-wise footprint look-up gives exactly CameraRay's values, also at the
// image borders (clamped) and with a jittered footprint centre.
TEST(CameraRays, FootprintLanesMatchCameraRayExactly) {
  const CameraModel cam = CameraModel::KinectV2Depth();
  const CameraRays rays(cam, Rigid3::Identity());
  Rng rng(3);
  alignas(64) float ox[16], oy[16], cx[16], cy[16];
  for (int trial = 0; trial < 2000; ++trial) {
    const float x = static_cast<float>(rng.Uniform(-2.0, cam.width + 1.0));
    const float y = static_cast<float>(rng.Uniform(-2.0, cam.height + 1.0));
    for (int i = 0; i < 16; ++i) {
      ox[i] = static_cast<float>(rng.Uniform(-0.5, 0.5));
      oy[i] = static_cast<float>(rng.Uniform(-0.5, 0.5));
    }
    if (trial == 0) ox[0] = oy[0] = -0.5f;  // the footprint's corner
    rays.CameraRays16(x, y, ox, oy, cx, cy);
    for (int i = 0; i < 16; ++i) {
      const Eigen::Vector3f c = rays.CameraRay(x + ox[i], y + oy[i]);
      ASSERT_EQ(cx[i], c.x()) << x << " " << y << " lane " << i;
      ASSERT_EQ(cy[i], c.y()) << x << " " << y << " lane " << i;
    }
  }
}

// The table's warm-started undistortion gives PixelToRay's rays, also where
// the distortion folds in the image corners (the simulator's default colour
// camera): a warm start beyond the fold must not carry the outer preimage
// along the row.
TEST(CameraRays, TableMatchesPixelToRayWhereTheDistortionFolds) {
  CameraModel cam = CameraModel::KinectV2Color();
  cam.distortion = {0.0255, 0.0388, 0.00092, 0.00198, -0.1312};
  const CameraRays rays(cam, Rigid3::Identity());
  for (int y = 0; y < cam.height; y += 3) {
    for (int x = 0; x < cam.width; x += 7) {
      const Eigen::Vector3d want = cam.PixelToRay({double(x), double(y)});
      const Eigen::Vector3f got = rays.CameraRay(static_cast<float>(x), static_cast<float>(y));
      ASSERT_NEAR(got.x(), want.x(), 1e-5) << "pixel (" << x << ", " << y << ")";
      ASSERT_NEAR(got.y(), want.y(), 1e-5) << "pixel (" << x << ", " << y << ")";
    }
  }
}

// The default rig's color distortion folds over inside the image corners.
// Along every row the table's rays stay on the solution inside the fold:
// wherever the model has an inverse there, the ray projects back onto its
// pixel and its undistorted x never decreases from one such pixel to the next
// (on the folded solution it runs backwards).
TEST(CameraRays, DistortionThatFoldsInTheCornersKeepsEveryRowOnTheInnerSolution) {
  CameraModel cam = CameraModel::KinectV2Color();
  const RigOptions rig;
  cam.distortion = {rig.color_distortion[0], rig.color_distortion[1], rig.color_distortion[2],
                    rig.color_distortion[3], rig.color_distortion[4]};
  const CameraRays rays(cam, Rigid3::Identity());
  int64_t projected = 0;
  for (int y = 0; y < cam.height; y += 7) {
    float last_x = -1e30f;
    for (int x = 0; x < cam.width; ++x) {
      const Eigen::Vector3f c = rays.CameraRay(static_cast<float>(x), static_cast<float>(y));
      const Eigen::Vector2d back = cam.Project(c.cast<double>());
      const Eigen::Vector2d target((x - cam.cx) / cam.fx, (y - cam.cy) / cam.fy);
      const Eigen::Vector2d inverse = cam.Undistort(target);
      // An inverse inside the fold.
      if ((cam.Distort(inverse) - target).norm() < 1e-9 &&
          cam.RadialMapIncreasesTo(inverse.norm())) {
        ASSERT_GE(c.x(), last_x) << "row " << y << " pixel " << x;
        last_x = c.x();
        EXPECT_NEAR(back.x(), x, 1e-2) << "row " << y;
        EXPECT_NEAR(back.y(), y, 1e-2) << "row " << y;
        ++projected;
      }
    }
  }
  EXPECT_GT(projected, 150 * cam.width);  // most of the image has an inverse
}

// The ToF model's lean query reports each lane's distance, |cos| (hair: the
// fibre tangent's cosine) and IR reflectance as the full hit record gives them.
TEST(EmbreeScene, ReturnPacketMatchesTheHitRecords) {
  SceneOptions options;
  options.hair.albedo_variation = 0.3;
  options.hair.ir_reflectance = 0.5;
  SceneGeometry g;
  g.fibre_radius_m = 2e-3f;
  // A smooth-shaded bump (the head's path) and a flat wall behind it.
  SolidPart head;
  head.surface = Surface::kSkin;
  head.smooth_normals = true;
  head.material.ir_reflectance = 0.6;
  head.mesh.vertices = {{-0.2f, -0.2f, 1.0f}, {0.2f, -0.2f, 1.1f}, {0.2f, 0.2f, 1.0f},
                        {-0.2f, 0.2f, 0.9f}, {0, 0, 0.95f}};
  head.mesh.triangles = {{0, 1, 4}, {1, 2, 4}, {2, 3, 4}, {3, 0, 4}};
  g.solids.push_back(head);
  SolidPart wall;
  wall.surface = Surface::kWall;
  wall.material.ir_reflectance = 0.75;
  wall.mesh.vertices = {{-2, -2, 2}, {2, -2, 2}, {2, 2, 2}, {-2, 2, 2}};
  wall.mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  g.solids.push_back(wall);
  const std::vector<Eigen::Vector3f> strand{{-0.3f, -0.05f, 0.5f}, {0.0f, 0.0f, 0.55f},
                                            {0.3f, 0.05f, 0.5f}};
  g.hair.AddStrand(strand);
  g.strand_ids = {0};
  options.room.enabled = false;
  const EmbreeScene scene(std::move(g), options);
  const Eigen::Vector3f org(0, 0, 0);
  Rng rng(5);
  int kinds[3] = {0, 0, 0};  // hair, solid, miss
  for (int packet = 0; packet < 200; ++packet) {
    alignas(64) float dx[16], dy[16], dz[16];
    Eigen::Vector3f orgs[16], dirs[16];
    for (int i = 0; i < 16; ++i) {
      // Rays at the strand, the bump, the wall and past it.
      const Eigen::Vector3f d =
          Eigen::Vector3f(static_cast<float>(rng.Uniform(-1.2, 1.2)),
                          static_cast<float>(packet % 4 == 0 ? rng.Uniform(-0.004, 0.004)
                                                             : rng.Uniform(-1.2, 1.2)),
                          1.0f)
              .normalized();
      dx[i] = d.x();
      dy[i] = d.y();
      dz[i] = d.z();
      orgs[i] = org;
      dirs[i] = d;
    }
    ReturnPacket16 ret;
    Hit hits[16];
    scene.IntersectReturns16(16, org, dx, dy, dz, 0.0f, &ret);
    scene.Intersect16(16, orgs, dirs, 0.0f, hits);
    for (int i = 0; i < 16; ++i) {
      const Hit& h = hits[i];
      if (!h.Valid()) {
        ++kinds[2];
        EXPECT_EQ(ret.t[i], 0.0f);
        EXPECT_EQ(ret.ir[i], 0.0f);
        continue;
      }
      EXPECT_EQ(ret.t[i], h.t);
      EXPECT_NEAR(ret.ir[i], scene.IrReflectance(h), 1e-6f);
      if (h.surface == Surface::kHair) {
        ++kinds[0];
        EXPECT_EQ(ret.hair[i], 1);
        EXPECT_NEAR(ret.cosine[i], h.tangent.dot(dirs[i]), 1e-6f);
      } else {
        ++kinds[1];
        EXPECT_EQ(ret.hair[i], 0);
        EXPECT_NEAR(ret.cosine[i], std::abs(h.normal.dot(dirs[i])), 1e-6f);
      }
    }
  }
  EXPECT_GT(kinds[0], 10);
  EXPECT_GT(kinds[1], 100);
  EXPECT_GT(kinds[2], 100);
}

// The float polynomials against libm (double), over the ranges the renders use.
TEST(FastMath, SinCosAndLogAgreeWithLibm) {
  double worst_sc = 0, worst_log = 0;
  for (int i = 0; i <= 200000; ++i) {
    const float x = -10.0f + 30.0f * i / 200000;
    float s, c;
    SinCosF(x, &s, &c);
    worst_sc = std::max({worst_sc, std::abs(s - std::sin(static_cast<double>(x))),
                         std::abs(c - std::cos(static_cast<double>(x)))});
    const float u = std::ldexp(1.0f + i / 200001.0f, -(i % 25));  // (2^-24, 2)
    const double log_u = std::log(static_cast<double>(u));  // relative to float's ulp there
    worst_log = std::max(worst_log, std::abs(LogF(u) - log_u) / std::max(1.0, std::abs(log_u)));
  }
  EXPECT_LT(worst_sc, 5e-7);
  EXPECT_LT(worst_log, 2e-7);
}

// Box-Muller in float: standard normal moments.
TEST(FastMath, NormalPairsAreStandardNormal) {
  Rng rng(7);
  const int pairs = 200000;
  std::vector<uint64_t> draws(pairs);
  for (uint64_t& d : draws) d = rng.NextU64();
  std::vector<float> out(2 * pairs);
  NormalPairsF(pairs, draws.data(), out.data());
  double s = 0, s2 = 0, s4 = 0;
  for (float v : out) {
    s += v;
    s2 += v * v;
    s4 += static_cast<double>(v) * v * v * v;
  }
  const double n = static_cast<double>(out.size());
  EXPECT_NEAR(s / n, 0.0, 0.01);
  EXPECT_NEAR(s2 / n, 1.0, 0.01);
  EXPECT_NEAR(s4 / n, 3.0, 0.05);
}

}  // namespace
}  // namespace hairlab
