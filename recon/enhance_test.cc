#include "recon/enhance.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace hairlab {
namespace {

constexpr double kPi = 3.14159265358979323846;

cv::Mat Grating(int w, int h, double theta, double lambda, double noise = 0.0) {
  cv::Mat g(h, w, CV_32F);
  const double nx = -std::sin(theta), ny = std::cos(theta);
  cv::RNG rng(5);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      g.at<float>(y, x) = static_cast<float>(0.5 + 0.3 * std::cos(2 * kPi * (x * nx + y * ny) / lambda) +
                                             noise * rng.gaussian(1.0));
  return g;
}

TEST(Enhance, FindsGratingWavelengthWithinFivePercent) {
  EnhanceOptions o;
  for (double lambda : {6.0, 8.0, 11.0, 14.0}) {
    for (double deg : {0.0, 30.0, 75.0, 120.0}) {
      cv::Mat g = Grating(240, 200, deg * kPi / 180, lambda, 0.05);
      EnhanceResult r = EnhanceRidges({.grey = g}, o);
      EXPECT_NEAR(r.median_wavelength_px, lambda, 0.05 * lambda) << lambda << " px at " << deg;
      EXPECT_GT(r.frequency_blocks, 10);
    }
  }
}

TEST(Enhance, RidgesFollowTheBrightLinesInsideTheMask) {
  const double theta = 50 * kPi / 180, lambda = 8.0;
  cv::Mat g = Grating(200, 200, theta, lambda, 0.1);
  cv::Mat mask = cv::Mat::zeros(200, 200, CV_8U);
  cv::circle(mask, {100, 100}, 70, 255, -1);
  EnhanceOptions o;
  EnhanceResult r = EnhanceRidges({.grey = g, .mask = mask}, o);
  EXPECT_EQ(cv::countNonZero(r.binary & ~mask), 0);
  // Ridge pixels lie where the clean grating is bright.
  cv::Mat clean = Grating(200, 200, theta, lambda);
  int on = 0, bright = 0;
  for (int y = 0; y < 200; ++y)
    for (int x = 0; x < 200; ++x)
      if (r.binary.at<uchar>(y, x)) {
        ++on;
        bright += clean.at<float>(y, x) > 0.5f;
      }
  EXPECT_GT(on, 0.3 * cv::countNonZero(mask));
  EXPECT_GT(bright, 0.95 * on);
  // Orientation of the ridges.
  const double t = r.orientation.at<float>(100, 100);
  EXPECT_NEAR(t, theta, 2 * kPi / 180);
  EXPECT_GT(r.reliability.at<float>(100, 100), 0.8f);
}

TEST(Enhance, HalfScaleStillFindsTheWavelength) {
  EnhanceOptions o;
  o.scale = 0.5;
  cv::Mat g = Grating(300, 240, 0.4, 12.0, 0.05);
  EnhanceResult r = EnhanceRidges({.grey = g}, o);
  EXPECT_NEAR(r.median_wavelength_px, 12.0, 0.6);
}

TEST(Enhance, OptionsAreChecked) {
  EnhanceOptions o;
  o.orientation_source = "sobel";
  EXPECT_THROW(o.Check(), Error);
  o = EnhanceOptions();
  o.max_wavelength_px = 2;
  EXPECT_THROW(o.Check(), Error);
}

}  // namespace
}  // namespace hairlab
