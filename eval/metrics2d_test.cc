#include "eval/metrics2d.h"

#include <cmath>
#include <limits>
#include <numbers>

#include <gtest/gtest.h>

#include "core/error.h"
#include "eval/alignment_metrics.h"

namespace hairlab {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// A 100 x 80 truth: hair on columns 20..79; four true strands in vertical
// bands of 15 columns (ids 0..3 from x = 20); orientation varying over the
// whole half-open range [0, pi) along x so that wrap-around is exercised.
TruthSensorImages BandTruth() {
  TruthSensorImages t;
  t.hair_mask = cv::Mat(80, 100, CV_8UC1, cv::Scalar(0));
  t.orientation = cv::Mat(80, 100, CV_32FC1, cv::Scalar(kNaN));
  t.strand_id = cv::Mat(80, 100, CV_32SC1, cv::Scalar(static_cast<int>(kNoStrand)));
  for (int y = 0; y < 80; ++y)
    for (int x = 20; x < 80; ++x) {
      t.hair_mask.at<uint8_t>(y, x) = 255;
      t.orientation.at<float>(y, x) = static_cast<float>(kPi * (x - 20) / 60.0);
      t.strand_id.at<int32_t>(y, x) = (x - 20) / 15;
    }
  return t;
}

cv::Mat Turned(const cv::Mat& orientation, double deg) {
  cv::Mat out = orientation.clone();
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x) {
      float& v = out.at<float>(y, x);
      if (std::isfinite(v)) v = static_cast<float>(std::fmod(v + deg * kPi / 180 + kPi, kPi));
    }
  return out;
}

TEST(Metrics2D, OrientationDifferenceIsUndirected) {
  EXPECT_NEAR(OrientationDifferenceDeg(175 * kPi / 180, 5 * kPi / 180), 10, 1e-9);
  EXPECT_NEAR(OrientationDifferenceDeg(0, kPi), 0, 1e-9);
  EXPECT_NEAR(OrientationDifferenceDeg(0, kPi / 2), 90, 1e-9);
  EXPECT_NEAR(OrientationDifferenceDeg(10 * kPi / 180, -10 * kPi / 180), 20, 1e-9);
}

TEST(Metrics2D, OrientationMapTurnedBy10DegHas10DegError) {
  const TruthSensorImages truth = BandTruth();
  SensorPrediction2D pred;
  pred.orientation = Turned(truth.orientation, 10);
  SensorMetrics2D m = ComputeSensorMetrics2D(pred, truth, {});
  EXPECT_EQ(m.orientation_pixels, 60 * 80);
  EXPECT_NEAR(*m.orientation_mean_deg, 10, 1e-3);
  EXPECT_NEAR(*m.orientation_median_deg, 10, 1e-3);
  pred.orientation = Turned(truth.orientation, -5);
  m = ComputeSensorMetrics2D(pred, truth, {});
  EXPECT_NEAR(*m.orientation_mean_deg, 5, 1e-3);
  EXPECT_NEAR(*m.orientation_share_below_10, 1, 1e-12);
  pred.orientation = Turned(truth.orientation, 15);
  m = ComputeSensorMetrics2D(pred, truth, {});
  EXPECT_NEAR(*m.orientation_share_below_10, 0, 1e-12);
  // Only pixels where both are defined count; none -> null.
  pred.orientation = cv::Mat(80, 100, CV_32FC1, cv::Scalar(kNaN));
  m = ComputeSensorMetrics2D(pred, truth, {});
  EXPECT_FALSE(m.orientation_mean_deg.has_value());
  EXPECT_TRUE(m.ToJson()["orientation_error_deg"]["median"].is_null());
}

TEST(Metrics2D, MaskIouAndStrandPointsOnHair) {
  const TruthSensorImages truth = BandTruth();
  SensorPrediction2D pred;
  pred.mask = cv::Mat(80, 100, CV_8UC1, cv::Scalar(0));
  pred.mask.colRange(50, 100).setTo(255);  // 30 columns shared, 20 extra, 30 missed
  Strands2D s2;
  s2.image_width = 100;
  s2.image_height = 80;
  // A horizontal polyline over x = 0..99 at y = 10: 60 of its 100 pixels on hair.
  s2.strands.push_back({0, {}, {{0, 10}, {99, 10}}});
  pred.strands2d = &s2;
  const SensorMetrics2D m = ComputeSensorMetrics2D(pred, truth, {});
  EXPECT_NEAR(*m.mask_iou, 30.0 / 80.0, 1e-12);
  EXPECT_NEAR(*m.strands2d_on_hair_share, 0.6, 1e-12);
  EXPECT_EQ(*m.connections, 0);
  EXPECT_FALSE(m.connection_correct_share.has_value());  // no connection: undefined
  EXPECT_TRUE(m.ToJson()["connection_correct_share"].is_null());
  EXPECT_FALSE(m.orientation_mean_deg.has_value());  // no orientation map given
}

Segment2D VerticalSegment(int id, float x, float y0, float y1) {
  Segment2D s;
  s.id = id;
  s.polyline = {{x, y0}, {x, y1}};
  for (int k = 0; k < kControlPointsPerSegment; ++k)
    s.control_points[k] = {x, y0 + (y1 - y0) * k / (kControlPointsPerSegment - 1)};
  return s;
}

TEST(Metrics2D, ConnectionsWithinOneWispAreCorrectAcrossWispsNot) {
  const TruthSensorImages truth = BandTruth();
  // Strands 0 and 1 form wisp 7, strands 2 and 3 wisp 9.
  const std::vector<int32_t> wisp = {7, 7, 9, 9};
  Strands2D s2;
  s2.image_width = 100;
  s2.image_height = 80;
  s2.segments = {VerticalSegment(0, 25, 0, 30),    // strand 0
                 VerticalSegment(1, 40, 30, 60),   // strand 1: same wisp as 0
                 VerticalSegment(2, 55, 0, 30),    // strand 2
                 VerticalSegment(3, 70, 30, 60),   // strand 3
                 VerticalSegment(4, 5, 30, 60)};   // off hair: no strand id
  // 0-1 same wisp (correct); 1-2 across (incorrect); 2-3 same (correct); 3-4 no id (incorrect).
  s2.strands.push_back({0, {0, 1, 2, 3, 4}, {{25, 0}, {70, 60}}});
  // A segment that crosses bands 2 and 3 (more pixels in 3) joined to one in band 3.
  Segment2D slanted;
  slanted.id = 5;
  slanted.polyline = {{62, 0}, {79, 20}};  // x 62..64 in band 2, 65..79 in band 3
  s2.segments.push_back(slanted);
  s2.strands.push_back({1, {5, 3}, {{62, 0}, {70, 60}}});
  SensorPrediction2D pred;
  pred.strands2d = &s2;
  const SensorMetrics2D m = ComputeSensorMetrics2D(pred, truth, wisp);
  EXPECT_EQ(*m.connections, 5);
  EXPECT_NEAR(*m.connection_correct_share, 3.0 / 5.0, 1e-12);
}

TEST(Metrics2D, WispsByRootGrid) {
  HairModel hair;
  hair.AddStrand(std::vector<Eigen::Vector3f>{{0.001f, 0.001f, 0.001f}, {0, -0.1f, 0}});
  hair.AddStrand(std::vector<Eigen::Vector3f>{{0.008f, 0.002f, 0.003f}, {0, -0.1f, 0}});
  hair.AddStrand(std::vector<Eigen::Vector3f>{{0.012f, 0.001f, 0.001f}, {0, -0.1f, 0}});
  EXPECT_EQ(WispsByRootGrid(hair, 10.0), (std::vector<int32_t>{0, 0, 1}));
}

TEST(Metrics2D, RasterizedPolylineVisitsEveryPixelOnce) {
  const std::vector<Eigen::Vector2f> line = {{0, 0}, {9, 0}, {9, 4}, {9, 0}};
  const auto px = RasterizePolyline(line, 100, 100);
  EXPECT_EQ(px.size(), 14u);  // 10 along x, 4 more down; the way back adds none
}

Rigid3 Pose(double rx, double ry, double rz, double tx, double ty, double tz) {
  return Rigid3::FromAxisAngle({rx, ry, rz}, {tx, ty, tz});
}

TEST(AlignmentMetrics, ErrorsAreRelativeToTheReference) {
  RigPoses truth;
  truth.reference_sensor = "back";
  truth.sensors["back"].world_from_depth = Pose(0, 0.1, 0, 0, 0, -1);
  truth.sensors["left"].world_from_depth = Pose(0, 1.2, 0, -0.8, 0, -0.3);
  truth.sensors["right"].world_from_depth = Pose(0, -1.2, 0, 0.8, 0, -0.3);
  // The same rig in another world frame: no error.
  const Rigid3 other = Pose(0.3, -0.2, 0.5, 1, 2, 3);
  RigPoses est = truth;
  for (auto& [name, pose] : est.sensors) pose.world_from_depth = other * pose.world_from_depth;
  auto errors = ComputeAlignmentErrors(est, truth, "back", "test");
  ASSERT_EQ(errors.size(), 2u);
  for (const auto& e : errors) {
    EXPECT_NEAR(e.rotation_error_deg, 0, 1e-6) << e.sensor;
    EXPECT_NEAR(e.translation_error_mm, 0, 1e-6) << e.sensor;
  }
  // "left" off by 1 degree about its own z axis and 5 mm along its x.
  const double one_deg = kPi / 180;
  est.sensors["left"].world_from_depth =
      est.sensors["left"].world_from_depth * Pose(0, 0, one_deg, 0.005, 0, 0);
  errors = ComputeAlignmentErrors(est, truth, "back", "test");
  EXPECT_EQ(errors[0].sensor, "left");
  EXPECT_NEAR(errors[0].rotation_error_deg, 1, 1e-6);
  EXPECT_NEAR(errors[0].translation_error_mm, 5, 1e-6);
  EXPECT_NEAR(errors[1].rotation_error_deg, 0, 1e-6);
  const Json j = AlignmentErrorsToJson(errors);
  EXPECT_FALSE(j.contains("back"));
  EXPECT_NEAR(j["left"]["translation_error_mm"].get<double>(), 5, 1e-6);
  est.sensors.erase("right");
  EXPECT_THROW(ComputeAlignmentErrors(est, truth, "back", "test"), Error);
}

}  // namespace
}  // namespace hairlab
