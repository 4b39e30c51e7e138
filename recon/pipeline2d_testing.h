// A synthetic Kinect v2 view for the 2D stages' tests: a head-sized sphere
// whose front is at 0.8 m, in front of a wall at 2 m; inside its disc in the
// colour image, the upper part is "hair"
// (fine dark strands along a smooth flow field), the rest smooth "skin".
// Only for tests (recon/*_test.cc).
#pragma once

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/capture.h"
#include "core/sensor.h"
#include "core/sensor_testing.h"

namespace hairlab::testing2d {

struct SyntheticView {
  Sensor sensor;
  SensorFrames frames;
  cv::Mat head_color;  // CV_8UC1 the disc in the color image
  cv::Mat hair_color;  // CV_8UC1 the hair part
};

inline SyntheticView MakeSyntheticView() {
  SyntheticView v;
  v.sensor = KinectV2TestSensor();
  const double head_z = 0.8, wall_z = 2.0, radius = 0.12;
  const Eigen::Vector3d centre_color(0, 0, head_z + radius);  // head centre in the color frame
  const CameraModel& dc = v.sensor.depth_camera;
  const CameraModel& cc = v.sensor.color_camera;
  v.frames.depth_mm = cv::Mat(dc.height, dc.width, CV_16U);
  v.frames.ir = cv::Mat(dc.height, dc.width, CV_16U, cv::Scalar(500));
  const Rigid3 depth_from_color = v.sensor.color_from_depth.Inverse();
  const Eigen::Vector3d centre_depth = depth_from_color * centre_color;
  for (int y = 0; y < dc.height; ++y)
    for (int x = 0; x < dc.width; ++x) {
      const Eigen::Vector3d ray = dc.PixelToRay({double(x), double(y)});
      const Eigen::Vector3d d = ray.normalized();
      const double b = d.dot(centre_depth),
                   disc = b * b - centre_depth.squaredNorm() + radius * radius;
      const double z = disc >= 0 ? (b - std::sqrt(disc)) * d.z() : wall_z;
      v.frames.depth_mm.at<uint16_t>(y, x) = static_cast<uint16_t>(std::lround(z * 1000));
    }
  // Color: wall light grey, skin smooth, hair: dark with bright thin strands
  // along a flow that fans out from the crown.
  v.frames.color = cv::Mat(cc.height, cc.width, CV_8UC3, cv::Scalar(150, 155, 160));
  v.head_color = cv::Mat::zeros(cc.height, cc.width, CV_8U);
  v.hair_color = cv::Mat::zeros(cc.height, cc.width, CV_8U);
  const Eigen::Vector2d c = cc.Project(centre_color);
  // The sphere's silhouette: its angular radius asin(radius / distance).
  const double r_px = radius / std::sqrt(centre_color.squaredNorm() - radius * radius) * cc.fx;
  for (int y = 0; y < cc.height; ++y)
    for (int x = 0; x < cc.width; ++x) {
      const double dx = x - c.x(), dy = y - c.y();
      if (std::hypot(dx, dy) >= r_px) continue;
      v.head_color.at<uchar>(y, x) = 255;
      const bool hair = dy < 0.35 * r_px;
      if (!hair) {
        v.frames.color.at<cv::Vec3b>(y, x) = cv::Vec3b(120, 150, 190);  // skin (BGR)
        continue;
      }
      v.hair_color.at<uchar>(y, x) = 255;
      // Angle around a crown above the disc: strands radiate from it.
      const double ang = std::atan2(x - c.x(), y - (c.y() - 1.6 * r_px));
      const double phase = ang * 1.6 * r_px / 3.0;  // ~6 px spacing near the middle
      const double stripe = 0.5 + 0.5 * std::cos(phase);
      const int g = static_cast<int>(30 + 60 * stripe);
      v.frames.color.at<cv::Vec3b>(y, x) = cv::Vec3b(g / 3, g / 2, g);
    }
  return v;
}

}  // namespace hairlab::testing2d
