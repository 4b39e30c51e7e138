#include "recon/hair_mask.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "recon/pipeline2d_testing.h"

namespace hairlab {
namespace {

double IoU(const cv::Mat& a, const cv::Mat& b) {
  const double i = cv::countNonZero(a & b), u = cv::countNonZero(a | b);
  return u > 0 ? i / u : 1.0;
}

TEST(HairMask, DepthForegroundProjectsTheNearLayer) {
  const testing2d::SyntheticView v = testing2d::MakeSyntheticView();
  MaskOptions o;
  const cv::Mat fg = DepthForegroundInColor(v.sensor, v.frames.depth_mm, o);
  // The near layer is the head disc (hair + face), not the wall.
  EXPECT_GT(IoU(fg, v.head_color), 0.85);
}

TEST(HairMask, ComputedMaskFindsTheTexturedHair) {
  const testing2d::SyntheticView v = testing2d::MakeSyntheticView();
  MaskOptions o;
  StageSummary sum;
  const cv::Mat m = ComputeHairMask(v.sensor, v.frames, o, &sum);
  EXPECT_GT(IoU(m, v.hair_color), 0.85) << sum.BriefReport();
}

TEST(HairMask, CaptureMaskIsUsedWhenAskedAndDisabledMeansEverything) {
  testing2d::SyntheticView v = testing2d::MakeSyntheticView();
  v.frames.mask = cv::Mat::zeros(v.frames.color.size(), CV_8U);
  cv::rectangle(v.frames.mask, {100, 100}, {300, 400}, 255, -1);
  MaskOptions o;
  EXPECT_EQ(cv::countNonZero(ComputeHairMask(v.sensor, v.frames, o)), 201 * 301);
  o.use_capture_mask = false;
  EXPECT_NE(cv::countNonZero(ComputeHairMask(v.sensor, v.frames, o)), 201 * 301);
  o.enabled = false;
  EXPECT_EQ(cv::countNonZero(ComputeHairMask(v.sensor, v.frames, o)), 1920 * 1080);
  MaskOptions bad;
  bad.max_depth_m = 0.1;
  EXPECT_THROW(bad.Check(), Error);
}

}  // namespace
}  // namespace hairlab
