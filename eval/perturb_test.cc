#include "eval/perturb.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"

namespace hairlab {
namespace {

// n strands of `points` points 1 mm apart along y, 10 mm apart along x.
HairModel Lines(int n, int points) {
  HairModel h;
  for (int s = 0; s < n; ++s) {
    std::vector<Eigen::Vector3f> pts;
    for (int k = 0; k < points; ++k) pts.emplace_back(0.01f * s, -0.001f * k, 0.0f);
    h.AddStrand(pts);
  }
  return h;
}

TEST(Perturb, CutStrandsGivesPiecesOfTheAskedLength) {
  const HairModel cut = CutStrands(Lines(2, 101), 30.0);  // 100 mm each: 30 + 30 + 30 + 10
  ASSERT_EQ(cut.NumStrands(), 8);
  EXPECT_EQ(cut.StrandSize(0), 31);
  EXPECT_EQ(cut.StrandSize(3), 11);
  EXPECT_THROW(CutStrands(Lines(1, 3), 0.0), Error);
}

TEST(Perturb, DropStrandsDropsAboutTheShareAndIsSeeded) {
  const HairModel h = Lines(2000, 3);
  const HairModel d = DropStrands(h, 0.25, 7);
  EXPECT_NEAR(d.NumStrands(), 1500, 60);
  EXPECT_EQ(DropStrands(h, 0.25, 7).points, d.points);
  EXPECT_NE(DropStrands(h, 0.25, 8).points, d.points);  // another seed, another draw
}

TEST(Perturb, JitterMovesPointsBySigmaAndKeepsTheCount) {
  const HairModel h = Lines(200, 101);
  const HairModel j = JitterStrands(h, 1.0, 10.0, 3);
  ASSERT_EQ(j.NumPoints(), h.NumPoints());
  double sum = 0;
  for (int64_t i = 0; i < h.NumPoints(); ++i) sum += (j.points[i] - h.points[i]).squaredNorm();
  // Linear interpolation between N(0, 1 mm) knots: per-axis rms between
  // sqrt(2/3) (midway) and 1 (at knots) mm.
  const double rms_per_axis_mm = std::sqrt(sum / (3.0 * h.NumPoints())) * 1e3;
  EXPECT_GT(rms_per_axis_mm, 0.7);
  EXPECT_LT(rms_per_axis_mm, 1.05);
}

TEST(Perturb, VisibleRunsKeepsEachRunOfSeenPoints) {
  const HairModel h = Lines(2, 10);
  std::vector<uint8_t> seen(20, 0);
  for (int k : {1, 2, 3, 6, 7, 9, 12, 13, 14, 15}) seen[k] = 1;  // strand 0: 1-3, 6-7, 9 alone
  const HairModel v = VisibleRuns(h, seen);
  ASSERT_EQ(v.NumStrands(), 3);  // 1-3, 6-7, and strand 1's 2-5; the lone 9 is dropped
  EXPECT_EQ(v.StrandSize(0), 3);
  EXPECT_EQ(v.points[0], h.points[1]);
  EXPECT_EQ(v.StrandSize(1), 2);
  EXPECT_EQ(v.StrandSize(2), 4);
  EXPECT_EQ(v.points[5], h.points[12]);
  EXPECT_EQ(VisibleRuns(h, seen, 1).NumStrands(), 4);
  EXPECT_THROW(VisibleRuns(h, std::vector<uint8_t>(19, 1)), Error);
}

}  // namespace
}  // namespace hairlab
