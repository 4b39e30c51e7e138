#include "recon/merge_views.h"

#include <gtest/gtest.h>

namespace hairlab {
namespace {

Strand3D Line(Eigen::Vector3f root, Eigen::Vector3f dir, int n, int sensor) {
  Strand3D s;
  s.sensor = sensor;
  for (int k = 0; k < n; ++k) s.points.push_back(root + dir.normalized() * (0.002f * k));
  return s;
}

TEST(MergeViews, TwoCopiesOfAStrandGiveOne) {
  Strands3D in{Line({0, 0, 0}, {0, -1, 0}, 30, 0), Line({0.0006f, 0.0005f, 0}, {0, -1, 0}, 30, 1),
               Line({0.02f, 0, 0}, {0, -1, 0}, 30, 1)};
  MergeSummary sum;
  const Strands3D out = MergeViews(in, MergeOptions(), &sum);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(sum.dropped, 1);
  // By default the kept copy is the first (longest-first, stable) as it was.
  EXPECT_NEAR(out[0].points[5].x(), 0.0f, 1e-6);
  EXPECT_NEAR(out[1].points[0].x(), 0.02f, 1e-6);
  // With averaging on it is the mean of the two.
  MergeOptions avg;
  avg.average = true;
  const Strands3D out_avg = MergeViews(in, avg);
  ASSERT_EQ(out_avg.size(), 2u);
  EXPECT_NEAR(out_avg[0].points[5].x(), 0.0003f, 1e-5);
}

TEST(MergeViews, CrossingStrandsAreNotMerged) {
  // Close but at 90 degrees: different hair.
  Strands3D in{Line({0, 0.02f, 0}, {0, -1, 0}, 21, 0), Line({-0.02f, 0, 0.001f}, {1, 0, 0}, 21, 1)};
  const Strands3D out = MergeViews(in, MergeOptions());
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].points.size() + out[1].points.size(), 42u);
}

TEST(MergeViews, AnExtensionBeyondTheOverlapIsKept) {
  // View 0 sees the upper 40 points, view 1 the lower half of those and 20 more.
  Strands3D in{Line({0, 0, 0}, {0, -1, 0}, 40, 0), Line({0, -0.04f, 0}, {0, -1, 0}, 40, 1)};
  MergeSummary sum;
  const Strands3D out = MergeViews(in, MergeOptions(), &sum);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].points.size(), 40u);
  // Only the uncovered extension (its first point lies within 3 mm of the
  // first strand's tip, so it is covered too).
  EXPECT_EQ(out[1].points.size(), 19u);
  EXPECT_NEAR(out[1].points.front().y(), -0.082f, 1e-6);
  EXPECT_EQ(sum.split_pieces, 1);
}

}  // namespace
}  // namespace hairlab
