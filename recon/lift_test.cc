#include "recon/lift.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "core/sensor_testing.h"

namespace hairlab {
namespace {

Sensor TestSensor() {
  return KinectV2TestSensor(
      "test", Rigid3::FromAxisAngle(Eigen::Vector3d(0.1, 0.4, 0), Eigen::Vector3d(0.1, 0, 0.2)));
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
  const Strands3D out =
      LiftStrands({.sensor = s, .sensor_index = 0, .cloud = cloud, .strands = OneLine({700, 400}, {1200, 700}), .up = {0, 1, 0}}, o, &sum);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_GT(out[0].points.size(), 250u);
  const Rigid3 depth_from_world = s.world_from_depth.Inverse();
  const Rigid3 color_from_world = s.color_from_depth * depth_from_world;
  for (const auto& p : out[0].points) {
    const Eigen::Vector3d pd = depth_from_world * Eigen::Vector3d(p.cast<double>());
    EXPECT_NEAR(pd.z(), 1.1, 2e-4);
    // On the 2D line: the projection satisfies the line equation.
    const Eigen::Vector2d px =
        s.color_camera.Project(color_from_world * Eigen::Vector3d(p.cast<double>()));
    const double dist =
        std::abs((px.x() - 700) * 300 - (px.y() - 400) * 500) / std::hypot(500, 300);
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
      LiftStrands({.sensor = s, .sensor_index = 0, .cloud = cloud, .strands = OneLine({900, 1000}, {900, 100}), .up = up}, LiftOptions(), &sum);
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
  const Strands3D out =
      LiftStrands({.sensor = s, .sensor_index = 0, .cloud = cloud, .strands = OneLine({800, 523}, {1100, 523}), .up = {0, 1, 0}}, o, &sum);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_GT(sum.outliers, 0);
  const Rigid3 depth_from_world = s.world_from_depth.Inverse();
  for (const auto& p : out[0].points)
    EXPECT_NEAR((depth_from_world * Eigen::Vector3d(p.cast<double>())).z(), 1.0, 2e-3);
}

TEST(Lift, StaircaseTraceGivesSmoothTangents) {
  // A skeleton trace of a shallow line is a pixel staircase (one step down
  // every 6 px); lifted onto a plane its tangents must follow the line.
  const Sensor s = TestSensor();
  SensorFrames f;
  f.depth_mm = cv::Mat(424, 512, CV_16UC1, cv::Scalar(1000));
  const SensorCloud cloud = BuildSensorCloud(s, f, PointCloudOptions());
  Strands2D st;
  st.image_width = 1920;
  st.image_height = 1080;
  Strand2D line;
  for (int x = 0; x <= 300; ++x)
    line.polyline.emplace_back(static_cast<float>(800 + x), static_cast<float>(400 + x / 6));
  st.strands.push_back(line);
  LiftOptions o;
  o.orient_roots_up = false;
  const Strands3D out = LiftStrands({.sensor = s, .sensor_index = 0, .cloud = cloud, .strands = st, .up = {0, 1, 0}}, o);
  ASSERT_EQ(out.size(), 1u);
  const auto& p = out[0].points;
  const Eigen::Vector3f chord = (p.back() - p.front()).normalized();
  double worst = 0;
  // Tangents at 1 mm-ish spacing, as the metrics see them (central
  // differences), away from the ends where the smoothing window shrinks.
  for (size_t k = 8; k + 8 < p.size(); ++k) {
    const Eigen::Vector3f t = (p[k + 1] - p[k - 1]).normalized();
    worst = std::max(worst, std::acos(std::min(1.0f, std::abs(t.dot(chord)))) * 180 / M_PI);
  }
  EXPECT_LT(worst, 4.0);
  o.smooth_xy_px = 0;  // without smoothing the staircase shows
  const Strands3D raw = LiftStrands({.sensor = s, .sensor_index = 0, .cloud = cloud, .strands = st, .up = {0, 1, 0}}, o);
  double worst_raw = 0;
  for (size_t k = 8; k + 8 < raw[0].points.size(); ++k) {
    const Eigen::Vector3f t = (raw[0].points[k + 1] - raw[0].points[k - 1]).normalized();
    worst_raw = std::max(worst_raw, std::acos(std::min(1.0f, std::abs(t.dot(chord)))) * 180 / M_PI);
  }
  EXPECT_GT(worst_raw, 7.0);
}

TEST(Lift, OffHairDepthComponentsAreDropped) {
  // Hair on a plane at 1 m; its lower end hangs in front of a "floor" patch
  // 30 cm farther that the mask covers too (the depth camera sees through
  // sparse tips). The lifted strand must stop at the hair.
  const Sensor s = TestSensor();
  SensorFrames f;
  f.depth_mm = cv::Mat(424, 512, CV_16UC1, cv::Scalar(1000));
  SensorCloud cloud = BuildSensorCloud(s, f, PointCloudOptions());
  cloud.color_depth(cv::Rect(850, 700, 200, 60)).setTo(1.3f);
  cv::Mat mask(1080, 1920, CV_8UC1, cv::Scalar(0));
  mask(cv::Rect(700, 200, 500, 560)).setTo(255);
  int64_t dropped = 0;
  LiftOptions o;
  const cv::Mat hair = HairSurfaceDepth(cloud.color_depth, mask, o, &dropped);
  EXPECT_EQ(dropped, 200 * 60);
  EXPECT_FLOAT_EQ(hair.at<float>(730, 900), 0.0f);
  EXPECT_GT(hair.at<float>(600, 900), 0.9f);
  EXPECT_FLOAT_EQ(hair.at<float>(100, 900), 0.0f);  // off the mask
  o.orient_roots_up = false;
  LiftSummary sum;
  const Strands3D out =
      LiftStrands({.sensor = s, .sensor_index = 0, .cloud = cloud, .strands = OneLine({950, 300}, {950, 750}), .up = {0, 1, 0}, .hair_mask = mask}, o, &sum);
  ASSERT_EQ(out.size(), 1u);
  const Rigid3 depth_from_world = s.world_from_depth.Inverse();
  for (const auto& p : out[0].points)
    EXPECT_NEAR((depth_from_world * Eigen::Vector3d(p.cast<double>())).z(), 1.0, 3e-3);
  // Without the mask the floor part is lifted as a second piece.
  const Strands3D all = LiftStrands({.sensor = s, .sensor_index = 0, .cloud = cloud, .strands = OneLine({950, 300}, {950, 750}), .up = {0, 1, 0}}, o);
  EXPECT_EQ(all.size(), 2u);
}

TEST(Lift, SamplesOnBrightSkinAreDropped) {
  // Hair (IR amplitude 100) on a plane at 1 m with a patch of skin (500)
  // under the hair mask: the depth camera sees the skin past a strand the
  // color camera sees. With the IR test the strand's samples on the patch
  // are dropped and it splits there; without, it runs straight over it.
  const Sensor s = TestSensor();
  SensorFrames f;
  f.depth_mm = cv::Mat(424, 512, CV_16UC1, cv::Scalar(1000));
  f.ir = cv::Mat(424, 512, CV_16UC1, cv::Scalar(100));
  f.ir(cv::Rect(0, 200, 512, 30)).setTo(500);  // a horizontal band of skin
  const SensorCloud cloud = BuildSensorCloud(s, f, PointCloudOptions());
  cv::Mat mask(1080, 1920, CV_8UC1, cv::Scalar(255));
  LiftOptions o;
  o.orient_roots_up = false;
  o.surface_components = false;
  o.max_ir_ratio = 0;
  const Strands2D line = OneLine({950, 150}, {950, 950});
  LiftSummary without;
  EXPECT_EQ(LiftStrands({.sensor = s, .sensor_index = 0, .cloud = cloud, .strands = line, .up = {0, 1, 0}, .hair_mask = mask}, o, &without).size(), 1u);
  EXPECT_EQ(without.bright, 0);
  o.max_ir_ratio = 2.0;
  LiftSummary with;
  const Strands3D out = LiftStrands({.sensor = s, .sensor_index = 0, .cloud = cloud, .strands = line, .up = {0, 1, 0}, .hair_mask = mask}, o, &with);
  EXPECT_EQ(out.size(), 2u);
  EXPECT_GT(with.bright, 20);
  // Twice the hair's proxy (100 times range^2, 1-1.3 m^2 here), below the skin's.
  EXPECT_GT(with.ir_threshold, 2 * 100.0);
  EXPECT_LT(with.ir_threshold, 2 * 100.0 * 1.3);
  // No kept point lies on the skin band (depth rows 200-229).
  const Rigid3 depth_from_world = s.world_from_depth.Inverse();
  for (const Strand3D& st : out)
    for (const auto& p : st.points) {
      const Eigen::Vector2d q =
          s.depth_camera.Project(depth_from_world * Eigen::Vector3d(p.cast<double>()));
      EXPECT_TRUE(q.y() < 199.5 || q.y() > 229.5) << q.y();
    }
}

TEST(Lift, RobustLineFitDropsARunOfMixedDepth) {
  // A plane at 1 m; where the line crosses a block 12 color px wide the
  // depth is 6 mm too far (mixed with what lies behind): a run of 6 samples,
  // too long for the 9-sample median, not a jump. The robust line fit along
  // the strand drops the run; the kept points lie on the plane.
  const Sensor s = TestSensor();
  SensorFrames f;
  f.depth_mm = cv::Mat(424, 512, CV_16UC1, cv::Scalar(1000));
  SensorCloud cloud = BuildSensorCloud(s, f, PointCloudOptions());
  cloud.color_depth(cv::Rect(940, 100, 12, 900)).setTo(0.0f);
  const Rigid3 depth_from_world = s.world_from_depth.Inverse();
  // Color-frame depth of the plane near the block, plus 6 mm.
  const float z0 = SampleColorDepth(cloud.color_depth, Eigen::Vector2d(930, 523));
  cloud.color_depth(cv::Rect(940, 100, 12, 900)).setTo(z0 + 0.006f);
  LiftOptions o;
  o.orient_roots_up = false;
  o.robust_window = 0;
  auto worst = [&](const Strands3D& out) {
    double w = 0;
    for (const Strand3D& st : out)
      for (const auto& p : st.points)
        w = std::max(w, std::abs((depth_from_world * Eigen::Vector3d(p.cast<double>())).z() - 1.0));
    return w;
  };
  const Strands2D line = OneLine({800, 523}, {1100, 523});
  LiftSummary plain;
  EXPECT_GT(worst(LiftStrands({.sensor = s, .sensor_index = 0, .cloud = cloud, .strands = line, .up = {0, 1, 0}}, o, &plain)), 1.0e-3);
  EXPECT_EQ(plain.outliers, 0);  // the median test keeps the run
  o.robust_window = 25;
  o.robust_max_deviation_m = 0.003;
  LiftSummary robust;
  const Strands3D out = LiftStrands({.sensor = s, .sensor_index = 0, .cloud = cloud, .strands = line, .up = {0, 1, 0}}, o, &robust);
  ASSERT_FALSE(out.empty());
  EXPECT_GE(robust.robust_outliers, 5);
  EXPECT_LE(robust.robust_outliers, 8);
  EXPECT_LT(worst(out), 0.5e-3);
}

TEST(Lift, BadOptionsAreRejected) {
  LiftOptions o;
  o.max_ir_ratio = -1;
  EXPECT_THROW(o.Check(), Error);
  o = LiftOptions();
  o.robust_window = -1;
  EXPECT_THROW(o.Check(), Error);
  o = LiftOptions();
  o.fit_rms_scale = -0.5;
  EXPECT_THROW(o.Check(), Error);
}

}  // namespace
}  // namespace hairlab
