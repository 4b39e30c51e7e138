#include "recon/point_cloud.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/sensor_testing.h"

namespace hairlab {
namespace {

Sensor PlaneSensor() {
  Sensor s = KinectV2TestSensor(
      "test", Rigid3::FromAxisAngle(Eigen::Vector3d(0, 0.3, 0), Eigen::Vector3d(0.1, 0.2, 0.3)));
  s.depth_offset_mm = 5.0;
  return s;
}

SensorFrames PlaneFrames(const Sensor& s, int depth_mm) {
  SensorFrames f;
  f.depth_mm = cv::Mat(s.depth_camera.height, s.depth_camera.width, CV_16UC1, cv::Scalar(depth_mm));
  f.color = cv::Mat(s.color_camera.height, s.color_camera.width, CV_8UC3, cv::Scalar(10, 20, 30));
  return f;
}

TEST(PointCloud, PlaneAtOneMetreGivesPlanarPointsAndNormals) {
  const Sensor s = PlaneSensor();
  PointCloudSummary summary;
  const SensorCloud cloud = BuildSensorCloud(s, PlaneFrames(s, 1000), PointCloudOptions(), &summary);
  ASSERT_GT(cloud.points.size(), 200000u);
  const Rigid3 depth_from_world = s.world_from_depth.Inverse();
  const Eigen::Vector3d n_world = s.world_from_depth.rotation * Eigen::Vector3d(0, 0, -1);
  double max_dz = 0, min_dot = 1;
  for (size_t i = 0; i < cloud.points.size(); ++i) {
    const Eigen::Vector3d p = depth_from_world * Eigen::Vector3d(cloud.points[i].cast<double>());
    max_dz = std::max(max_dz, std::abs(p.z() - 1.005));  // offset added
    min_dot = std::min(min_dot, cloud.normals[i].cast<double>().dot(n_world));
  }
  EXPECT_LT(max_dz, 1e-5);
  EXPECT_GT(min_dot, 0.9999);
  // Colors come from the color image (BGR 10, 20, 30 -> RGB).
  EXPECT_NEAR(cloud.colors[cloud.points.size() / 2].x(), 30 / 255.0, 1e-6);
}

TEST(PointCloud, ColorPixelMapsOntoThePlane) {
  const Sensor s = PlaneSensor();
  const SensorCloud cloud = BuildSensorCloud(s, PlaneFrames(s, 1200), PointCloudOptions());
  const Rigid3 depth_from_world = s.world_from_depth.Inverse();
  int mapped = 0;
  for (double x = 500; x <= 1400; x += 150) {
    for (double y = 200; y <= 900; y += 140) {
      Eigen::Vector3d w;
      ASSERT_TRUE(ColorPixelToWorld(s, cloud, Eigen::Vector2d(x, y), 2, &w));
      const Eigen::Vector3d pd = depth_from_world * w;
      EXPECT_NEAR(pd.z(), 1.205, 1e-4);
      // It projects back to the same color pixel.
      const Eigen::Vector2d back = s.color_camera.Project(s.color_from_depth * pd);
      EXPECT_NEAR(back.x(), x, 1e-2);
      EXPECT_NEAR(back.y(), y, 1e-2);
      ++mapped;
    }
  }
  EXPECT_EQ(mapped, 42);
}

TEST(PointCloud, OccludedDepthPixelsAreNotColored) {
  // A near box in front of a far plane, seen from the side by the color
  // camera: far-plane pixels hidden from the color camera by the box fail the
  // z-buffer test.
  const Sensor s = PlaneSensor();
  SensorFrames f = PlaneFrames(s, 2000);
  f.depth_mm(cv::Rect(200, 150, 100, 100)).setTo(cv::Scalar(800));
  const SensorCloud cloud = BuildSensorCloud(s, f, PointCloudOptions());
  int64_t hidden = 0, shown = 0;
  for (size_t i = 0; i < cloud.pixel.size(); ++i) {
    const int x = cloud.pixel[i] % 512, y = cloud.pixel[i] / 512;
    if (y < 160 || y > 240) continue;
    if (x >= 200 && x < 300) {
      shown += cloud.seen_by_color[i];  // the box itself is seen
      EXPECT_TRUE(cloud.seen_by_color[i]);
    } else if (x >= 189 && x < 197) {
      hidden += !cloud.seen_by_color[i];
    } else if (x >= 305 && x < 340) {
      EXPECT_TRUE(cloud.seen_by_color[i]);
    }
  }
  EXPECT_GT(shown, 1000);
  // The color camera sits 52 mm toward +x (color_from_depth = -52 mm): the far
  // plane just left of the box is hidden from it, the right side is seen.
  EXPECT_GT(hidden, 0.9 * 8 * 81);
}

TEST(PointCloud, FlyingPixelsAreRemoved) {
  const Sensor s = PlaneSensor();
  SensorFrames f = PlaneFrames(s, 1000);
  f.depth_mm.at<uint16_t>(100, 100) = 1500;
  PointCloudSummary summary;
  const SensorCloud cloud = BuildSensorCloud(s, f, PointCloudOptions(), &summary);
  EXPECT_TRUE(std::isnan(cloud.points_depth.at<cv::Vec3f>(100, 100)[2]));
  EXPECT_EQ(summary.flying_removed, 1);
}

TEST(PointCloud, WindowPlaneFitRmsSeparatesAPlaneFromMixedDepth) {
  // A plane at 1 m, and a band whose depth pixels alternate 1000 / 1004 mm
  // (a checkerboard, as mixed pixels of hair and what lies behind it): a 5x5
  // window of it holds 13 and 12 points of two planes 4 mm apart, so its
  // best plane's rms is sqrt(13 * 12) / 25 * 4 mm = 2.0 mm. (Far larger
  // steps saturate at the window's lateral spread, sqrt(2) pixels, ~3.9 mm.)
  const Sensor s = PlaneSensor();
  SensorFrames f = PlaneFrames(s, 1000);
  for (int y = 0; y < f.depth_mm.rows; ++y)
    for (int x = 200; x < 240; ++x)
      if ((x + y) % 2) f.depth_mm.at<uint16_t>(y, x) = 1004;
  const SensorCloud cloud = BuildSensorCloud(s, f, PointCloudOptions());
  const cv::Mat rms = WindowPlaneFitRms(cloud.points_depth, 2);
  ASSERT_EQ(rms.type(), CV_64FC1);
  EXPECT_LT(rms.at<double>(212, 100), 1e-5);  // the plane
  EXPECT_NEAR(rms.at<double>(212, 220), 2.0e-3, 0.05e-3);
  // The median over the band alone, and over all (the plane is most).
  cv::Mat band(rms.size(), CV_8UC1, cv::Scalar(0));
  band(cv::Rect(204, 10, 32, 400)).setTo(1);
  EXPECT_NEAR(MedianFitRms(rms, band), 2.0e-3, 0.05e-3);
  EXPECT_LT(MedianFitRms(rms), 1e-5);
  EXPECT_EQ(MedianFitRms(rms, cv::Mat::zeros(rms.size(), CV_8UC1)), 0.0);
}

TEST(PointCloud, IrReflectanceIsRangeCorrected) {
  // IR amplitude falls off as 1 / range^2: a surface at 1 m with amplitude
  // 400 and one at 2 m with 100 have the same reflectance proxy.
  const Sensor s = PlaneSensor();
  SensorFrames f = PlaneFrames(s, 1000);
  f.depth_mm(cv::Rect(256, 0, 256, 424)).setTo(2000);
  f.ir = cv::Mat(f.depth_mm.size(), CV_16UC1, cv::Scalar(400));
  f.ir(cv::Rect(256, 0, 256, 424)).setTo(100);
  const SensorCloud cloud = BuildSensorCloud(s, f, PointCloudOptions());
  ASSERT_FALSE(cloud.ir_reflectance.empty());
  auto at = [&](int y, int x) {
    const cv::Vec3f p = cloud.points_depth.at<cv::Vec3f>(y, x);
    return cloud.ir_reflectance.at<float>(y, x) / (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
  };
  EXPECT_NEAR(at(212, 100), 400.0, 1e-2);
  EXPECT_NEAR(at(212, 400), 100.0, 1e-2);
  // On the optical axis range = depth: 400 * 1^2 against 100 * 2^2 (+ the 5 mm offset).
  const float a = cloud.ir_reflectance.at<float>(212, 200), b = cloud.ir_reflectance.at<float>(212, 320);
  EXPECT_NEAR(a / b, 1.0, 0.03);
  // No IR image: no proxy.
  EXPECT_TRUE(BuildSensorCloud(s, PlaneFrames(s, 1000), PointCloudOptions()).ir_reflectance.empty());
}

TEST(PointCloud, BadOptionsAreRejected) {
  PointCloudOptions o;
  o.max_depth_m = 0.1;
  EXPECT_THROW(o.Check(), Error);
}

}  // namespace
}  // namespace hairlab
