#include "recon/pipeline2d.h"

#include <cmath>
#include <iostream>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "core/iai_import.h"
#include "core/image_io.h"
#include "recon/pipeline2d_testing.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(Pipeline2D, SyntheticViewEndToEnd) {
  const testing2d::SyntheticView v = testing2d::MakeSyntheticView();
  Options2D o;
  o.orientation.continuous = true;
  View2D view = RunPipeline2D({.sensor = v.sensor, .frames = v.frames}, o);
  std::vector<std::string> lines;
  AppendReports(view.summary, &lines);
  ASSERT_EQ(lines.size(), 8u);  // head, mask ... grow2d, streamlines
  EXPECT_TRUE(view.head.found) << view.head.reason;
  for (const auto& l : lines) std::cout << l << "\n";
  EXPECT_EQ(view.summary.grow2d.strands, static_cast<int64_t>(view.strands.strands.size()));
  EXPECT_EQ(view.streamlines.strands.size(),
            static_cast<size_t>(view.summary.streamlines.pieces + view.summary.streamlines.lines));
  const double iou = double(cv::countNonZero(view.mask & v.hair_color)) /
                     cv::countNonZero(view.mask | v.hair_color);
  EXPECT_GT(iou, 0.85);
  // Orientation: strands radiate from the crown above the disc.
  const Eigen::Vector2d c = v.sensor.color_camera.Project({0, 0, 0.8});
  const double r_px = 0.12 / 0.8 * v.sensor.color_camera.fx;
  std::vector<double> err;
  for (int y = 0; y < view.mask.rows; y += 3)
    for (int x = 0; x < view.mask.cols; x += 3) {
      if (!view.mask.at<uchar>(y, x) || !v.hair_color.at<uchar>(y, x)) continue;
      const double t = std::atan2(y - (c.y() - 1.6 * r_px), x - c.x());
      double d = std::fmod(std::abs(view.orientation.at<float>(y, x) - t), kPi);
      err.push_back(std::min(d, kPi - d));
    }
  ASSERT_FALSE(err.empty());
  std::nth_element(err.begin(), err.begin() + err.size() / 2, err.end());
  EXPECT_LT(err[err.size() / 2] * 180 / kPi, 5.0);
  EXPECT_GT(view.strands.segments.size(), 20u);  // the hair is a third of a 139 px disc
  EXPECT_GT(view.strands.NumConnections(), 0);
  EXPECT_LT(view.strands.strands.size(), view.strands.segments.size());
  // Segments stay on the hair, heads nearer the crown than tails.
  int head_up = 0;
  for (const auto& s : view.strands.segments) {
    for (const auto& p : s.polyline) EXPECT_TRUE(v.hair_color.at<uchar>(int(p.y()), int(p.x())));
    head_up += s.control_points[0].y() <= s.control_points[9].y();
  }
  EXPECT_GT(head_up, 0.9 * view.strands.segments.size());

  hairlab::testing::ScratchDir dir;
  WriteView2D(view, v.frames, dir.path() / "test", /*figures=*/true, /*metrics_only=*/false);
  for (const char* f : {"orientation.exr", "confidence.exr", "mask.png", "strands2d.json",
                        "figures/fig2_gabor_response.png", "figures/fig3_enhanced.png",
                        "figures/fig4_segments.png", "figures/fig5_strands.png"})
    EXPECT_TRUE(std::filesystem::exists(dir.path() / "test" / f)) << f;
  const Strands2D back = ReadStrands2D(dir.path() / "test" / "strands2d.json");
  EXPECT_EQ(back.segments.size(), view.strands.segments.size());
  EXPECT_EQ(back.NumConnections(), view.strands.NumConnections());
  const cv::Mat o2 = ReadExr(dir.path() / "test" / "orientation.exr");
  EXPECT_TRUE(std::isnan(o2.at<float>(0, 0)));
}

TEST(Pipeline2D, OptionsHaveTheFixedPaths) {
  Options2D o;
  SetOption(&o, "orientation.num_orientations=36");
  SetOption(&o, "orientation.continuous=true");
  SetOption(&o, "mask.use_capture_mask=false");
  SetOption(&o, "enhance.enabled=false");
  SetOption(&o, "grow2d.enabled=false");
  EXPECT_EQ(o.orientation.num_orientations, 36);
  EXPECT_TRUE(o.orientation.continuous);
  EXPECT_FALSE(o.mask.use_capture_mask);
  SetOption(&o, "orientation.num_orientations=0");
  EXPECT_THROW(CheckOptions(o), Error);
  EXPECT_THROW(SetOption(&o, "grow2d.bogus=1"), Error);
  Options2D p;
  p.orientation.num_orientations = 500;
  EXPECT_THROW(CheckOptions(p), Error);
}

TEST(Pipeline2D, RealRoomCaptureIsNotCalledHair) {
  HAIRLAB_REQUIRE_SHARED_DATA();
  const auto rec = hairlab::testing::SharedDataDir() / "kinect" / "iai_alberttjc";
  if (!std::filesystem::exists(rec)) GTEST_SKIP() << rec << " is absent";
  hairlab::testing::ScratchDir dir;
  IaiImportOptions io;
  io.recordings.push_back({rec, "kinect0", "0000"});
  const CaptureInfo info = ImportIai(io, dir.path() / "cap");
  const Sensor& sensor = info.sensors.at(0);
  const SensorFrames frames = ReadSensorFrames(dir.path() / "cap", sensor);
  Options2D o;
  View2D view = RunPipeline2D({.sensor = sensor, .frames = frames}, o);
  const double share = cv::countNonZero(view.mask) / double(view.mask.total());
  std::cout << "real capture: mask pixels " << cv::countNonZero(view.mask) << " (share " << share
            << "), segments " << view.strands.segments.size() << ", strands "
            << view.strands.strands.size() << ", " << view.summary.Seconds() << " s\n";
  std::vector<std::string> lines;
  AppendReports(view.summary, &lines, "  ");
  for (const auto& l : lines) std::cout << l << "\n";
  ::testing::Test::RecordProperty("mask_share", std::to_string(share));
  ::testing::Test::RecordProperty("segments", static_cast<int>(view.strands.segments.size()));
  // A room with nobody in view: no head, so no hair at all (the issue's
  // bound is 1 % of the image).
  EXPECT_FALSE(view.head.found) << view.head.reason;
  EXPECT_LE(share, 0.01);
  EXPECT_EQ(view.summary.mask.no_head, 1);
  EXPECT_TRUE(view.strands.segments.empty());
}

}  // namespace
}  // namespace hairlab
