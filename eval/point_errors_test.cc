#include "eval/point_errors.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <vector>

#include "core/error.h"
#include "core/hair_io.h"
#include "core/rng.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

// Straight vertical strands 20 mm apart on a 4 x 4 grid, 100 mm long, a
// point every mm.
HairModel Grid() {
  HairModel hair;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      std::vector<Eigen::Vector3f> pts;
      for (int k = 0; k <= 100; ++k) pts.emplace_back(0.02f * i, -0.001f * k, 0.02f * j);
      hair.AddStrand(pts);
    }
  return hair;
}

TEST(PointErrors, AStrandShiftedSidewaysIsThatFarAndParallel) {
  const HairModel truth = Grid();
  const StrandMetricsTruth prepared(truth, {});
  HairModel pred;
  std::vector<Eigen::Vector3f> pts;
  for (int k = 10; k <= 60; ++k) pts.emplace_back(0.0025f, -0.001f * k, 0.0f);
  pred.AddStrand(pts);
  const PointErrors e = ComputePointErrors(pred, prepared);
  ASSERT_EQ(e.error_mm.size(), pts.size());
  for (size_t i = 0; i < pts.size(); ++i) {
    EXPECT_NEAR(e.error_mm[i], 2.5, 1e-3);
    EXPECT_NEAR(e.angle_deg[i], 0.0, 0.05);
    EXPECT_NEAR(e.directed_angle_deg[i], 0.0, 0.05);
    EXPECT_EQ(e.strand[i], 0);
    EXPECT_EQ(e.true_strand[i], 0);
    // 2.5 mm: beyond 2mm_20deg, within the other three.
    EXPECT_EQ(e.matched[i], 0b1110) << i;
  }
}

TEST(PointErrors, AReversedTiltedStrandHasItsAngleUndirectedAndDirected) {
  const HairModel truth = Grid();
  const StrandMetricsTruth prepared(truth, {});
  // Through the strand at (0.02, *, 0.02), tilted 25 degrees from the
  // vertical in x, stored tip first (pointing up where the truth points down).
  const double a = 25.0 * std::numbers::pi / 180.0;
  HairModel pred;
  std::vector<Eigen::Vector3f> pts;
  for (int k = 4; k >= -4; --k)
    pts.emplace_back(0.02f + static_cast<float>(0.001 * k * std::sin(a)),
                     -0.05f - static_cast<float>(0.001 * k * std::cos(a)), 0.02f);
  pred.AddStrand(pts);
  const PointErrors e = ComputePointErrors(pred, prepared);
  for (size_t i = 0; i < pts.size(); ++i) {
    EXPECT_NEAR(e.angle_deg[i], 25.0, 0.1);
    EXPECT_NEAR(e.directed_angle_deg[i], 155.0, 0.1);
    EXPECT_EQ(e.true_strand[i], 5);  // i = 1, j = 1
  }
  // The middle point lies on the true strand.
  EXPECT_NEAR(e.error_mm[4], 0.0, 5e-3);
}

TEST(PointErrors, DistancesAreTheBruteForceNearestTrueSample) {
  const HairModel truth = Grid();
  const StrandMetricsTruth prepared(truth, {});
  Rng rng(11);
  HairModel pred;
  for (int s = 0; s < 20; ++s) {
    std::vector<Eigen::Vector3f> pts;
    Eigen::Vector3f p(static_cast<float>(rng.Uniform(-0.01, 0.07)),
                      static_cast<float>(rng.Uniform(-0.1, 0.0)),
                      static_cast<float>(rng.Uniform(-0.01, 0.07)));
    for (int k = 0; k < 15; ++k) {
      pts.push_back(p);
      p += Eigen::Vector3f(static_cast<float>(rng.Uniform(-1e-3, 1e-3)), -1e-3f,
                           static_cast<float>(rng.Uniform(-1e-3, 1e-3)));
    }
    pred.AddStrand(pts);
  }
  const PointErrors e = ComputePointErrors(pred, prepared);
  const StrandSamples t = SampleStrands(truth, 1e-3);
  for (int64_t i = 0; i < pred.NumPoints(); ++i) {
    double best = 1e9;
    for (const auto& q : t.points)
      best = std::min(best, (q - pred.points[i]).cast<double>().norm());
    EXPECT_NEAR(e.error_mm[i], best * 1000.0, 1e-3) << i;
    EXPECT_EQ(e.strand[i], i / 15);
  }
}

TEST(PointErrors, WrittenFileReadsBackAndIsAStrandFile) {
  const HairModel truth = Grid();
  const StrandMetricsTruth prepared(truth, {});
  HairModel pred = Grid();
  for (auto& p : pred.points) p.z() += 0.001f;
  HairModel with_empty;
  with_empty.AddStrand(pred.Strand(0));
  with_empty.AddStrand({});  // an empty strand keeps the indices after it
  with_empty.AddStrand(pred.Strand(3));
  const PointErrors e = ComputePointErrors(with_empty, prepared);
  testing::ScratchDir dir;
  const auto file = dir / "errors.ply";
  WritePointErrors(file, e);
  const PointErrors r = ReadPointErrors(file);
  ASSERT_EQ(r.points.NumPoints(), with_empty.NumPoints());
  EXPECT_EQ(r.points.NumStrands(), 2);
  for (int64_t i = 0; i < with_empty.NumPoints(); ++i) {
    EXPECT_EQ(r.points.points[i], with_empty.points[i]);
    EXPECT_EQ(r.error_mm[i], e.error_mm[i]);
    EXPECT_NEAR(r.error_mm[i], 1.0, 1e-3);
    EXPECT_EQ(r.angle_deg[i], e.angle_deg[i]);
    EXPECT_EQ(r.matched[i], 0b1111);
  }
  EXPECT_EQ(r.strand.back(), 2);
  EXPECT_EQ(r.true_strand.back(), 3);
  // Every strand reader opens it.
  const HairModel h = ReadHair(file);
  EXPECT_EQ(h.NumStrands(), 2);
  EXPECT_EQ(h.NumPoints(), with_empty.NumPoints());
}

TEST(PointErrors, ReadingAnotherPlyOrATruncatedOneNamesTheFile) {
  testing::ScratchDir dir;
  const auto strands = dir / "strands.ply";
  WriteHair(strands, Grid());
  EXPECT_ERROR_HAS(ReadPointErrors(strands), "has no property error_mm");
  const StrandMetricsTruth prepared(Grid(), {});
  const auto file = dir / "errors.ply";
  WritePointErrors(file, ComputePointErrors(Grid(), prepared));
  std::string bytes;
  {
    std::ifstream in(file, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  {
    std::ofstream out(dir / "cut.ply", std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 2));
  }
  EXPECT_ERROR_HAS(ReadPointErrors(dir / "cut.ply"), "cut.ply");
  EXPECT_ERROR_HAS(ReadPointErrors(dir / "absent.ply"), "absent.ply: no such file");
}

}  // namespace
}  // namespace hairlab
