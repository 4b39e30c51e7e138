// For eval's unit tests only: a small synthetic capture with known truth,
// written with core's writers (CaptureWriter + truth writers).
//
// Two sensors, "back" (the reference) and "side", both looking along the
// world -z axis from z = 0 at a wall at z = -1 m (so their depth is 1000 mm
// everywhere), image y down = world -y; "side" sits 50 mm to the right. Tiny
// pinhole cameras (depth 80x64, color 160x128, no distortion,
// color_from_depth the identity) keep the files small. The hair is a
// rectangle of the wall, x in [-0.06, 0.06], y in [-0.08, 0.06]; the true
// strands are vertical lines on it 10 mm apart (13 strands of 140 mm, root
// at the top), wisps of 3 neighbouring strands, every point visible to "back"
// and the left half also to "side". Truth orientation: vertical (pi/2) on
// the hair; strand_id: the strand of the nearest line.
#pragma once

#include <cmath>
#include <filesystem>
#include <limits>
#include <numbers>
#include <string>

#include <opencv2/core.hpp>

#include "core/capture.h"
#include "core/hair.h"
#include "core/sensor.h"
#include "core/truth.h"

namespace hairlab::testing {

inline constexpr double kWallZ = -1.0;
inline constexpr double kHairLeft = -0.06, kHairRight = 0.06, kHairBottom = -0.08, kHairTop = 0.06;

inline Sensor TestSensor(const std::string& name, double x) {
  Sensor s;
  s.name = name;
  s.depth_camera.width = 80;
  s.depth_camera.height = 64;
  s.depth_camera.fx = s.depth_camera.fy = 100;
  s.depth_camera.cx = 39.5;
  s.depth_camera.cy = 31.5;
  s.color_camera.width = 160;
  s.color_camera.height = 128;
  s.color_camera.fx = s.color_camera.fy = 200;
  s.color_camera.cx = 79.5;
  s.color_camera.cy = 63.5;
  // Camera x right = world x, camera y down = world -y, camera z = world -z.
  s.world_from_depth.rotation = Eigen::Vector3d(1, -1, -1).asDiagonal();
  s.world_from_depth.translation = Eigen::Vector3d(x, 0, 0);
  return s;
}

inline HairModel TestTruthStrands() {
  HairModel hair;
  for (int i = 0; i <= 12; ++i) {
    const float x = static_cast<float>(kHairLeft + 0.01 * i);
    std::vector<Eigen::Vector3f> pts;
    for (int k = 0; k <= 140; ++k)
      pts.emplace_back(x, static_cast<float>(kHairTop - 1e-3 * k), static_cast<float>(kWallZ));
    hair.AddStrand(pts);
  }
  return hair;
}

// Writes the capture to `dir` and returns its info.
inline CaptureInfo WriteTestCapture(const std::filesystem::path& dir,
                                    const std::string& capture_id = "test-capture") {
  CaptureInfo info;
  info.capture_id = capture_id;
  info.provenance = "synthetic";
  info.reference_sensor = "back";
  info.sensors = {TestSensor("back", 0.0), TestSensor("side", 0.05)};
  CaptureWriter writer(dir);
  TruthStrands truth;
  truth.strands = TestTruthStrands();
  for (int64_t s = 0; s < truth.strands.NumStrands(); ++s) truth.wisp_id.push_back(s / 3);
  WriteTruthStrands(writer.TruthDir(), truth);
  Visibility vis;
  vis.sensors = {"back", "side"};
  for (const auto& p : truth.strands.points) vis.mask.push_back(p.x() < 0 ? 3 : 1);
  WriteVisibility(writer.TruthDir() / "visibility.bin", vis);
  RigPoses rig;
  rig.reference_sensor = "back";
  for (const Sensor& s : info.sensors) {
    SensorFrames f;
    f.depth_mm = cv::Mat(64, 80, CV_16UC1, cv::Scalar(1000));
    f.ir = cv::Mat(64, 80, CV_16UC1, cv::Scalar(500));
    f.color = cv::Mat(128, 160, CV_8UC3, cv::Scalar(40, 40, 40));
    writer.WriteFrames(s.name, f, 90, /*color_as_png=*/true);
    TruthSensorImages t;
    t.depth_m = cv::Mat(64, 80, CV_32FC1, cv::Scalar(1.0f));
    t.hair_mask = cv::Mat(128, 160, CV_8UC1, cv::Scalar(0));
    t.orientation = cv::Mat(128, 160, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
    t.strand_id = cv::Mat(128, 160, CV_32SC1, cv::Scalar(static_cast<int>(kNoStrand)));
    for (int y = 0; y < 128; ++y)
      for (int x = 0; x < 160; ++x) {
        const Eigen::Vector3d ray = s.color_camera.PixelToRay({x, y});
        const Eigen::Vector3d w = s.world_from_color() * Eigen::Vector3d(ray * -kWallZ);
        if (w.x() < kHairLeft || w.x() > kHairRight || w.y() < kHairBottom || w.y() > kHairTop)
          continue;
        t.hair_mask.at<uint8_t>(y, x) = 255;
        t.orientation.at<float>(y, x) = static_cast<float>(std::numbers::pi / 2);
        t.strand_id.at<int32_t>(y, x) =
            static_cast<int32_t>(std::lround((w.x() - kHairLeft) / 0.01));
      }
    WriteTruthSensor(writer.TruthDir(), s.name, t);
    rig.sensors[s.name].world_from_depth = s.world_from_depth;
  }
  WriteRigPoses(writer.TruthDir() / "rig.json", rig);
  writer.Commit(info);
  return info;
}

}  // namespace hairlab::testing
