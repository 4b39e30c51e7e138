#include "recon/lift.h"

#include <cmath>

#include <gtest/gtest.h>

namespace hairlab {
namespace {

Sensor TestSensor() {
  Sensor s;
  s.name = "test";
  s.depth_camera = CameraModel::KinectV2Depth();
  s.color_camera = CameraModel::KinectV2Color();
  s.color_from_depth.translation = Eigen::Vector3d(-0.052, 0, 0);
  s.world_from_depth = Rigid3::FromAxisAngle(Eigen::Vector3d(0.1, 0.4, 0), Eigen::Vector3d(0.1, 0, 0.2));
  return s;
}

Strands2D OneLine(Eigen::Vector2f a, Eigen::Vector2f b) {
  Strands2D s;
  s.image_width = 1920;
  s.image_height = 1080;
  Strand2D st;
  for (int k = 0; k <= 50; ++k) st.polyline.push_back(a + (b - a) * (k / 50.0f));
  s.strands.push_back(st);
  return s;
}

TEST(Lift, LineOnAPlaneLandsOnIt) {
  const Sensor s = TestSensor();
  SensorFrames f;
  f.depth_mm = cv::Mat(424, 512, CV_16UC1, cv::Scalar(1100));
  SensorCloud cloud = BuildSensorCloud(s, f, PointCloudOptions());
  // A hole in the mapping on the line's path (dropout on dark hair).
  cloud.color_depth(cv::Rect(947, 547, 6, 6)).setTo(0.0f);
  LiftOptions o;
  o.orient_roots_up = false;
  LiftSummary sum;
  const Strands3D out = LiftStrands(s, 0, cloud, OneLine({700, 400}, {1200, 700}), {0, 1, 0}, o, &sum);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_GT(out[0].points.size(), 250u);
  const Rigid3 depth_from_world = s.world_from_depth.Inverse();
  const Rigid3 color_from_world = s.color_from_depth * depth_from_world;
  for (const auto& p : out[0].points) {
    const Eigen::Vector3d pd = depth_from_world * Eigen::Vector3d(p.cast<double>());
    EXPECT_NEAR(pd.z(), 1.1, 2e-4);
    // On the 2D line: the projection satisfies the line equation.
    const Eigen::Vector2d px = s.color_camera.Project(color_from_world * Eigen::Vector3d(p.cast<double>()));
    const double dist = std::abs((px.x() - 700) * 300 - (px.y() - 400) * 500) / std::hypot(500, 300);
    EXPECT_LT(dist, 0.05);
  }
  EXPECT_GT(sum.holes_filled, 0);
}

TEST(Lift, SplitsAtDepthJumpsAndOrientsRootUp) {
  const Sensor s = TestSensor();
  SensorFrames f;
  f.depth_mm = cv::Mat(424, 512, CV_16UC1, cv::Scalar(1000));
  f.depth_mm(cv::Rect(0, 212, 512, 212)).setTo(1100);  // lower half 10 cm farther
  const SensorCloud cloud = BuildSensorCloud(s, f, PointCloudOptions());
  // A vertical line across the step, drawn bottom to top.
  const Eigen::Vector3f up = EstimateUp({s});
  LiftSummary sum;
  const Strands3D out =
      LiftStrands(s, 0, cloud, OneLine({900, 1000}, {900, 100}), up, LiftOptions(), &sum);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(sum.splits, 1);
  for (const auto& st : out) EXPECT_GT(st.points.front().dot(up), st.points.back().dot(up));
}

TEST(Lift, DepthOutliersAreRejected) {
  const Sensor s = TestSensor();
  SensorFrames f;
  f.depth_mm = cv::Mat(424, 512, CV_16UC1, cv::Scalar(1000));
  const SensorCloud cloud0 = BuildSensorCloud(s, f, PointCloudOptions());
  SensorCloud cloud = cloud0;
  // A spike in the mapping along the line (a flying pixel that survived).
  cloud.color_depth(cv::Rect(948, 520, 6, 6)).setTo(1.2f);
  LiftSummary sum;
  LiftOptions o;
  o.orient_roots_up = false;
  const Strands3D out = LiftStrands(s, 0, cloud, OneLine({800, 523}, {1100, 523}), {0, 1, 0}, o, &sum);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_GT(sum.outliers, 0);
  const Rigid3 depth_from_world = s.world_from_depth.Inverse();
  for (const auto& p : out[0].points)
    EXPECT_NEAR((depth_from_world * Eigen::Vector3d(p.cast<double>())).z(), 1.0, 2e-3);
}

}  // namespace
}  // namespace hairlab
