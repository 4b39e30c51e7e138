#include "eval/sensor_stats.h"

#include <cmath>
#include <filesystem>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace hairlab {
namespace {

TEST(SensorStats, CountsInvalidDiscontinuityAndFlyingPixelsByTheirDefinitions) {
  // Left half 1000 mm, right half 1500 mm, one column between at 1250 mm
  // (flying), a 10 x 10 hole.
  cv::Mat d(40, 40, CV_16UC1, cv::Scalar(1000));
  d.colRange(21, 40).setTo(1500);
  d.col(20).setTo(1250);
  d(cv::Rect(2, 2, 10, 10)).setTo(0);
  const DepthRealismStats s = MeasureDepthRealism(d);
  EXPECT_EQ(s.pixels, 1600);
  EXPECT_EQ(s.invalid, 100);
  EXPECT_DOUBLE_EQ(s.invalid_share, 100.0 / 1600);
  // Columns 19 (range 250), 20 (range 500) and 21 (range 250) are discontinuities;
  // only column 20 lies more than 30 mm from both extremes.
  EXPECT_EQ(s.discontinuity, 3 * 40);
  EXPECT_EQ(s.flying, 40);
  EXPECT_NEAR(s.flying_share, 1.0 / 3, 1e-12);
  // Per jump: columns 19 and 21 span 250 mm, column 20 500 mm (bins are
  // (lo, hi], so 500 falls in (300, 500]).
  ASSERT_EQ(s.flying_by_jump.size(), 6u);
  EXPECT_EQ(s.flying_by_jump[1].lo_mm, 200);
  EXPECT_EQ(s.flying_by_jump[1].discontinuity, 2 * 40);
  EXPECT_EQ(s.flying_by_jump[1].flying, 0);
  EXPECT_EQ(s.flying_by_jump[2].discontinuity, 40);
  EXPECT_EQ(s.flying_by_jump[2].flying, 40);
  EXPECT_DOUBLE_EQ(s.flying_by_jump[2].share, 1.0);
  int64_t sum = 0;
  for (const FlyingBin& b : s.flying_by_jump) sum += b.discontinuity;
  EXPECT_EQ(sum, s.discontinuity);
  EXPECT_EQ(FormatFlyingByJump(s),
            "flying by jump mm: 200-300 0.00 (80) 300-500 1.00 (40)  steps > 500 mm: 0, invalid "
            "0.00 near 0.00 far 0.00 between 0.00");
}

TEST(SensorStats, AJumpBeyondTwoMetresFallsInTheOpenLastBin) {
  cv::Mat d(20, 20, CV_16UC1, cv::Scalar(800));
  d.colRange(10, 20).setTo(4000);
  const DepthRealismStats s = MeasureDepthRealism(d);
  EXPECT_EQ(s.flying_by_jump.back().discontinuity, 2 * 20);
  EXPECT_EQ(s.flying_by_jump.back().flying, 0);
  // The pixels beside the step are step pixels that read their own side.
  EXPECT_EQ(s.step_pixels, 2 * 18);  // rows 1-18: columns 9 and 10
  EXPECT_DOUBLE_EQ(s.step_near, 0.5);
  EXPECT_DOUBLE_EQ(s.step_far, 0.5);
}

TEST(SensorStats, StepPixelsAreSortedIntoInvalidNearFarAndBetween) {
  // 1000 mm left of column 10, 2000 mm from column 11 on; column 10 holds,
  // from row 1, 0 (invalid), 1020 (near), 1990 (far) and 1500 (between).
  cv::Mat d(6, 20, CV_16UC1, cv::Scalar(1000));
  d.colRange(11, 20).setTo(2000);
  const uint16_t middle[] = {1500, 0, 1020, 1990, 1500, 1500};
  for (int y = 0; y < 6; ++y) d.at<uint16_t>(y, 10) = middle[y];
  const DepthRealismStats s = MeasureDepthRealism(d);
  // Row 1: column 10 (invalid). Row 2: column 10 (near) and column 11, whose
  // neighbours 1020 and 2000 differ by 980 (far). Row 3: column 10 (far) and
  // column 9 (near). Row 4: column 10 (between); its neighbours 9 and 11 see
  // 500 mm, not more. No vertical pair differs by more than 500 mm.
  EXPECT_EQ(s.step_pixels, 6);
  EXPECT_DOUBLE_EQ(s.step_invalid, 1.0 / 6);
  EXPECT_DOUBLE_EQ(s.step_near, 2.0 / 6);
  EXPECT_DOUBLE_EQ(s.step_far, 2.0 / 6);
  EXPECT_DOUBLE_EQ(s.step_between, 1.0 / 6);
}

TEST(SensorStats, PlaneSigmaIsTheResidualSpreadOfTiltedNoisyPlanesPerBin) {
  std::mt19937 gen(3);
  std::normal_distribution<double> noise(0, 2.0);
  cv::Mat d(423, 513, CV_16UC1);
  for (int y = 0; y < d.rows; ++y)
    for (int x = 0; x < d.cols; ++x) {
      const double base = x < 256 ? 1200 : 2200;  // two planes, two bins
      d.at<uint16_t>(y, x) = static_cast<uint16_t>(std::lround(base + 0.8 * x + 0.3 * y + noise(gen)));
    }
  const DepthRealismStats s = MeasureDepthRealism(d);
  const PlaneSigmaBin* near = s.Bin(1300);
  const PlaneSigmaBin* far = s.Bin(2400);
  ASSERT_NE(near, nullptr);
  ASSERT_NE(far, nullptr);
  EXPECT_GT(near->blocks, 100);
  EXPECT_GT(far->blocks, 100);
  // Rounding to whole mm adds 1/12 mm^2 of variance.
  const double expected = std::sqrt(4.0 + 1.0 / 12);
  EXPECT_NEAR(near->median_sigma_mm, expected, 0.15);
  EXPECT_NEAR(far->median_sigma_mm, expected, 0.15);
  EXPECT_EQ(s.Bin(3000)->blocks, 0);
  EXPECT_EQ(s.Bin(100), nullptr);
}

TEST(SensorStats, BlocksWithAHoleOrAStepAreNotPlanes) {
  cv::Mat d(9, 18, CV_16UC1, cv::Scalar(1000));
  d.at<uint16_t>(4, 4) = 0;      // first block: a hole
  d.colRange(13, 18).setTo(1060);  // second block: a 60 mm step
  const DepthRealismStats s = MeasureDepthRealism(d);
  EXPECT_EQ(s.Bin(1000)->blocks, 0);
}

TEST(SensorStats, StepRiseOfALinearRampIsEightTenthsOfItsWidth) {
  std::vector<double> p;
  for (int i = 0; i < 100; ++i) p.push_back(i < 40 ? 20 : i >= 60 ? 220 : 20 + 10.0 * (i - 40));
  EXPECT_NEAR(StepRise(p, 0.1), 0.8 * 20 * 0.1, 1e-9);
  std::reverse(p.begin(), p.end());  // falling: the same rise
  EXPECT_NEAR(StepRise(p, 0.1), 1.6, 1e-9);
  EXPECT_LT(StepRise(std::vector<double>(100, 50.0), 0.1), 0);  // no step
}

TEST(SensorStats, EdgeRiseOfABlurredBoardIsTheGaussiansTenToNinetyWidth) {
  // A 6 x 5 inner-corner board of 60 px squares, blurred with sigma 1 px: the
  // 10-90 % width of a Gaussian-blurred step is 2.563 sigma.
  const int sq = 60, cols = 6, rows = 5;
  cv::Mat img(480, 640, CV_8UC1, cv::Scalar(230));
  const int x0 = 110, y0 = 60;
  for (int r = 0; r < rows + 1; ++r)
    for (int c = 0; c < cols + 1; ++c)
      if ((r + c) % 2 == 0) img(cv::Rect(x0 + c * sq, y0 + r * sq, sq, sq)).setTo(25);
  cv::Mat big, blurred;
  // Blur at 8x resolution, then area-average down: a sampled, not aliased, step.
  cv::resize(img, big, {}, 8, 8, cv::INTER_NEAREST);
  cv::GaussianBlur(big, big, cv::Size(0, 0), 8.0);
  cv::resize(big, blurred, img.size(), 0, 0, cv::INTER_AREA);
  const EdgeRiseStats e = MeasureEdgeRise(blurred, cols, rows);
  ASSERT_TRUE(e.found);
  EXPECT_EQ(e.edges, (cols - 1) * rows + cols * (rows - 1));
  EXPECT_NEAR(e.square_px, sq, 0.5);
  // The box of one pixel adds 1/12 px^2 to the Gaussian's variance.
  EXPECT_NEAR(e.median_rise_px, 2.563 * std::sqrt(1.0 + 1.0 / 12), 0.15);
  EXPECT_FALSE(MeasureEdgeRise(cv::Mat(100, 100, CV_8UC1, cv::Scalar(9)), cols, rows).found);
}

TEST(SensorStats, NearFrontalViewsHaveSquaresNearTheLargest) {
  std::vector<EdgeRiseStats> v(4);
  v[0] = {true, 10, 1.3, 50};
  v[1] = {true, 10, 1.3, 46};
  v[2] = {true, 10, 1.3, 40};
  v[3] = {false, 0, 0, 90};
  EXPECT_EQ(NearFrontal(v), (std::vector<int>{0, 1}));
}

// The real Kinect v2 frame (../shared/data/kinect): the statistics are those
// a real sensor gives (the numbers the simulator is matched against).
TEST(SensorStats, TheRealFrameHasFlyingPixelsDropoutAndMillimetrePlaneNoise) {
  const std::filesystem::path dir =
      std::filesystem::path(HAIRLAB_SOURCE_DIR) / "../shared/data/kinect/iai_alberttjc";
  if (!std::filesystem::exists(dir / "0000_sync_depth.png"))
    GTEST_SKIP() << "no real Kinect frame at " << dir.string();
  const cv::Mat d = cv::imread((dir / "0000_sync_depth.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(d.type(), CV_16UC1);
  const DepthRealismStats s = MeasureDepthRealism(d);
  EXPECT_NEAR(s.invalid_share, 0.052, 0.01);
  EXPECT_NEAR(s.flying_share, 0.43, 0.05);
  // Most of the room's discontinuities are 100-200 mm steps, half of their
  // pixels flying; across jumps of a metre or more about a tenth are.
  EXPECT_GT(s.flying_by_jump[0].discontinuity, s.discontinuity / 2);
  EXPECT_NEAR(s.flying_by_jump[0].share, 0.54, 0.05);
  EXPECT_NEAR(s.flying_by_jump[4].share, 0.08, 0.04);
  EXPECT_NEAR(s.flying_by_jump[5].share, 0.10, 0.04);
  // Across steps of over half a metre most pixels are dropped.
  EXPECT_GT(s.step_pixels, 500);
  EXPECT_NEAR(s.step_invalid, 0.71, 0.05);
  EXPECT_LT(s.step_between, 0.1);
  for (double z : {1250.0, 1750.0, 2250.0}) {
    ASSERT_GE(s.Bin(z)->blocks, 10) << z;
    EXPECT_GT(s.Bin(z)->median_sigma_mm, 1.0) << z;
    EXPECT_LT(s.Bin(z)->median_sigma_mm, 3.0) << z;
  }
}

}  // namespace
}  // namespace hairlab
