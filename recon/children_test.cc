#include "recon/children.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/error.h"

namespace hairlab {
namespace {

TEST(Children, StayWithinSpreadAndInsideTheVolume) {
  // The hair volume: a thin sheet of red points in z = 0.
  std::vector<Eigen::Vector3f> pts, cols;
  for (float x = -0.05f; x <= 0.05f; x += 0.001f)
    for (float y = -0.12f; y <= 0.01f; y += 0.001f) {
      pts.emplace_back(x, y, 0);
      cols.emplace_back(1, 0, 0);
    }
  const std::vector<uint8_t> seen(pts.size(), 1);
  ChildOptions o;
  o.count_per_guide = 20;
  o.spread_m = 0.02;
  o.noise_m = 0.0002;
  o.voxel_m = 0.002;
  o.volume_tolerance_m = 0.002;
  const HairVolume volume(pts, cols, seen, o.voxel_m, o.volume_tolerance_m);
  Strands3D guides(1);
  for (int k = 0; k < 50; ++k) guides[0].points.emplace_back(0, -0.002f * k, 0);
  ChildSummary sum;
  const HairModel hair = GrowChildren(guides, volume, o, &sum);
  ASSERT_EQ(hair.NumStrands(), 21);
  EXPECT_EQ(sum.children, 20);
  double max_z = 0, max_r = 0;
  for (int64_t s = 1; s < hair.NumStrands(); ++s) {
    for (const auto& p : hair.Strand(s)) {
      max_z = std::max(max_z, static_cast<double>(std::abs(p.z())));
      max_r = std::max(max_r, static_cast<double>(std::hypot(p.x(), p.z())));
    }
  }
  EXPECT_LE(max_r, o.spread_m + 5 * o.noise_m);
  // Without the volume, offsets up to 20 mm off the sheet; inside it, within
  // the voxel reach (2 voxels) of the sheet.
  EXPECT_LE(max_z, 2 * o.voxel_m + 5 * o.noise_m);
  EXPECT_GT(sum.pulled_in, 0);
  // Colored from the cloud where emitted.
  EXPECT_NEAR(hair.colors[hair.offsets[5]].x(), 1.0f, 1e-6);
  EXPECT_NEAR(hair.colors[hair.offsets[5]].y(), 0.0f, 1e-6);
  // Deterministic: the same children again.
  const HairModel again = GrowChildren(guides, volume, o);
  EXPECT_EQ(again.points, hair.points);
}

TEST(Children, ClumpingConvergesToTheGuideAtTheTip) {
  std::vector<Eigen::Vector3f> pts, cols;
  for (float x = -0.05f; x <= 0.05f; x += 0.002f)
    for (float y = -0.12f; y <= 0.01f; y += 0.002f)
      for (float z = -0.05f; z <= 0.05f; z += 0.002f) {
        pts.emplace_back(x, y, z);
        cols.emplace_back(0, 1, 0);
      }
  ChildOptions o;
  o.clumping = 1.0;
  o.noise_m = 0;
  const HairVolume volume(pts, cols, std::vector<uint8_t>(pts.size(), 1), o.voxel_m, o.volume_tolerance_m);
  Strands3D guides(1);
  for (int k = 0; k < 50; ++k) guides[0].points.emplace_back(0, -0.002f * k, 0);
  const HairModel hair = GrowChildren(guides, volume, o);
  for (int64_t s = 1; s < hair.NumStrands(); ++s) {
    const auto st = hair.Strand(s);
    EXPECT_LT(std::hypot(st.back().x(), st.back().z()), 1e-6);
    EXPECT_LE(std::hypot(st.front().x(), st.front().z()), o.spread_m + 1e-6);
  }
}

TEST(Children, BadOptionsAreRejected) {
  ChildOptions o;
  o.clumping = 2;
  EXPECT_THROW(o.Check(), Error);
}

}  // namespace
}  // namespace hairlab
