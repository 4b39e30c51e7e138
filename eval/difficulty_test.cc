#include "eval/difficulty.h"

#include <cmath>
#include <limits>
#include <numbers>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/rng.h"

namespace hairlab {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// Parallel lines at `deg` (1 px wide, every 4 px across), drawn as a truth
// renderer would: the line's orientation on its pixels, NaN between.
void ParallelLines(double deg, cv::Mat* orientation, cv::Mat* mask) {
  *orientation = cv::Mat(240, 320, CV_32FC1, cv::Scalar(kNaN));
  *mask = cv::Mat(240, 320, CV_8UC1, cv::Scalar(0));
  const double a = deg * kPi / 180;
  const cv::Point2d dir(std::cos(a), -std::sin(a));  // image y down, angle counter-clockwise
  const cv::Point2d across(-dir.y, dir.x);
  for (int k = -120; k <= 120; ++k) {
    const cv::Point2d c = cv::Point2d(160, 120) + 4.0 * k * across;
    cv::line(*mask, c - 400 * dir, c + 400 * dir, cv::Scalar(255), 1, cv::LINE_8);
  }
  orientation->setTo(cv::Scalar(static_cast<float>(a)), *mask);
}

TEST(Incoherence, OfParallelLinesIsUnderHalfADegree) {
  for (const double deg : {0.0, 30.0, 75.0, 120.0, 179.0}) {
    cv::Mat orientation, mask;
    ParallelLines(deg, &orientation, &mask);
    const Incoherence inc = OrientationIncoherence(orientation, mask, 2.0);
    ASSERT_TRUE(inc.median_deg.has_value());
    EXPECT_LT(*inc.median_deg, 0.5) << deg;
    EXPECT_EQ(inc.hair_pixels, cv::countNonZero(mask));
  }
}

TEST(Incoherence, OfRandomOrientationsIsOverTwentyDegrees) {
  cv::Mat orientation(200, 200, CV_32FC1);
  Rng rng(7);
  for (int y = 0; y < orientation.rows; ++y)
    for (int x = 0; x < orientation.cols; ++x)
      orientation.at<float>(y, x) = static_cast<float>(rng.Uniform(0, kPi));
  const Incoherence inc = OrientationIncoherence(orientation, cv::Mat(), 2.0);
  ASSERT_TRUE(inc.median_deg.has_value());
  EXPECT_GT(*inc.median_deg, 20.0);
  EXPECT_EQ(inc.hair_pixels, 200 * 200);
}

TEST(Incoherence, OfTwoCrossingFamiliesGrowsWithTheirAngle) {
  // Alternating columns of two orientations: each pixel's local mean lies
  // halfway, so the median is about half the crossing angle.
  for (const double cross : {4.0, 10.0}) {
    cv::Mat orientation(100, 100, CV_32FC1);
    for (int y = 0; y < 100; ++y)
      for (int x = 0; x < 100; ++x)
        orientation.at<float>(y, x) = static_cast<float>(kPi / 2 + (x % 2) * cross * kPi / 180);
    const Incoherence inc = OrientationIncoherence(orientation, cv::Mat(), 2.0);
    ASSERT_TRUE(inc.median_deg.has_value());
    EXPECT_NEAR(*inc.median_deg, cross / 2, 0.1 * cross);
  }
}

TEST(Incoherence, CountsOnlyMaskedFinitePixelsAndIsNullWithoutHair) {
  cv::Mat orientation(50, 50, CV_32FC1, cv::Scalar(kNaN));
  cv::Mat mask(50, 50, CV_8UC1, cv::Scalar(255));
  EXPECT_FALSE(OrientationIncoherence(orientation, mask).median_deg.has_value());
  orientation(cv::Rect(10, 10, 20, 20)).setTo(cv::Scalar(1.0f));
  mask(cv::Rect(10, 10, 10, 20)).setTo(cv::Scalar(0));
  const Incoherence inc = OrientationIncoherence(orientation, mask);
  EXPECT_EQ(inc.hair_pixels, 10 * 20);
  EXPECT_NEAR(*inc.median_deg, 0.0, 1e-3);
}

TEST(Incoherence, RefusesMismatchedSizesAndBadSigma) {
  cv::Mat orientation(50, 50, CV_32FC1, cv::Scalar(1.0f));
  EXPECT_THROW(OrientationIncoherence(orientation, cv::Mat(40, 50, CV_8UC1)), Error);
  EXPECT_THROW(OrientationIncoherence(orientation, cv::Mat(), 0.0), Error);
  EXPECT_THROW(OrientationIncoherence(cv::Mat(50, 50, CV_8UC1), cv::Mat()), Error);
}

}  // namespace
}  // namespace hairlab
