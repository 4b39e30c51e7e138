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

TEST(MergeViews, AnExtensionBeyondTheOverlapIsJoinedOntoTheStrand) {
  // View 0 sees the upper 40 points, view 1 the lower half of those and 20 more.
  Strands3D in{Line({0, 0, 0}, {0, -1, 0}, 40, 0), Line({0, -0.04f, 0}, {0, -1, 0}, 40, 1)};
  MergeSummary sum;
  const Strands3D out = MergeViews(in, MergeOptions(), &sum);
  // One strand: the first and the uncovered extension (its first point lies
  // within 3 mm of the first strand's tip, so it is covered too): 40 + 19.
  ASSERT_EQ(out.size(), 1u);
  ASSERT_EQ(out[0].points.size(), 59u);
  EXPECT_NEAR(out[0].points[39].y(), -0.078f, 1e-6);
  EXPECT_NEAR(out[0].points[40].y(), -0.082f, 1e-6);
  EXPECT_NEAR(out[0].points.back().y(), -0.118f, 1e-6);
  EXPECT_EQ(sum.joined, 1);
  EXPECT_EQ(sum.split_pieces, 0);
  // Without joining, the extension is a piece of its own.
  MergeOptions no_join;
  no_join.join_extensions = false;
  MergeSummary sum2;
  const Strands3D pieces = MergeViews(in, no_join, &sum2);
  ASSERT_EQ(pieces.size(), 2u);
  EXPECT_EQ(pieces[1].points.size(), 19u);
  EXPECT_EQ(sum2.split_pieces, 1);
}

TEST(MergeViews, AnExtensionAboveTheHeadIsPrepended) {
  // View 1 sees 20 points above view 0's strand and its upper half.
  Strands3D in{Line({0, 0, 0}, {0, -1, 0}, 40, 0), Line({0, 0.04f, 0}, {0, -1, 0}, 40, 1)};
  MergeSummary sum;
  const Strands3D out = MergeViews(in, MergeOptions(), &sum);
  ASSERT_EQ(out.size(), 1u);
  ASSERT_EQ(out[0].points.size(), 59u);
  // Root first: the prepended points run down to the old head.
  EXPECT_NEAR(out[0].points.front().y(), 0.04f, 1e-6);
  EXPECT_NEAR(out[0].points[18].y(), 0.004f, 1e-6);
  EXPECT_NEAR(out[0].points[19].y(), 0.0f, 1e-6);
  EXPECT_EQ(sum.joined, 1);
}

TEST(MergeViews, NeighbouringStrandsOfOneViewAreKept) {
  // 2 mm apart (inside distance_m) and parallel: two hairs of one view, but
  // one hair seen by two views.
  Strands3D one_view{Line({0, 0, 0}, {0, -1, 0}, 30, 0), Line({0.002f, 0, 0}, {0, -1, 0}, 30, 0)};
  EXPECT_EQ(MergeViews(one_view, MergeOptions()).size(), 2u);
  Strands3D two_views{Line({0, 0, 0}, {0, -1, 0}, 30, 0), Line({0.002f, 0, 0}, {0, -1, 0}, 30, 1)};
  EXPECT_EQ(MergeViews(two_views, MergeOptions()).size(), 1u);
  MergeOptions any;
  any.other_sensors_only = false;
  EXPECT_EQ(MergeViews(one_view, any).size(), 1u);
}

}  // namespace
}  // namespace hairlab
