#include "calib/rig_calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/iai_import.h"
#include "core/options.h"
#include "core/rng.h"
#include "calib/calibration_synth_testing.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

constexpr double kDeg = M_PI / 180.0;

const BoardSpec& Board() {
  static const BoardSpec board = ParseBoardSpec("5x7x0.030");
  return board;
}

// Six board poses seen by three sensors, rendered once for all tests.
const calib_testing::SynthRig& Rig() {
  static const calib_testing::SynthRig rig = calib_testing::MakeSynthRig(Board(), 6);
  return rig;
}

// The defaults (the classic detector alone misses a grazing IR board that
// the sector-based fallback finds, and three views per side sensor need it).
CalibrationOptions TestOptions() { return CalibrationOptions(); }

// The calibration target is 0.1° and 1 mm, met on the simulator's
// calibration_board scene (results in tests/calibration_scene_test.cc).
// These synthetic rigs give each side
// sensor three views, and the bounds are what those meet with some margin
// (measured numbers beside each call), not the goal.
void ExpectMatchesTruth(const CalibrationResult& result, const calib_testing::SynthRig& rig,
                        double max_deg, double max_mm) {
  for (const Sensor& truth : rig.truth) {
    SCOPED_TRACE(truth.name);
    ASSERT_TRUE(result.rig.sensors.count(truth.name));
    const SensorPose& p = result.rig.sensors.at(truth.name);
    const double rot_deg = RotationDistance(p.world_from_depth, truth.world_from_depth) / kDeg;
    const double trans_mm = TranslationDistance(p.world_from_depth, truth.world_from_depth) * 1e3;
    EXPECT_LT(rot_deg, max_deg);
    EXPECT_LT(trans_mm, max_mm);
    EXPECT_NEAR(p.depth_offset_mm, truth.depth_offset_mm, 2.0);  // the acceptance tolerance
    EXPECT_LT(RotationDistance(p.color_from_depth, truth.color_from_depth) / kDeg, max_deg);
    EXPECT_LT(TranslationDistance(p.color_from_depth, truth.color_from_depth) * 1e3, max_mm);
    std::printf(
        "%s: pose error %.4f deg %.3f mm, depth offset %.2f mm (true %.2f), "
        "color_from_depth error %.4f deg %.3f mm\n",
        truth.name.c_str(), rot_deg, trans_mm, p.depth_offset_mm, truth.depth_offset_mm,
        RotationDistance(p.color_from_depth, truth.color_from_depth) / kDeg,
        TranslationDistance(p.color_from_depth, truth.color_from_depth) * 1e3);
  }
}

TEST(CalibrateRig, SyntheticRigRecoversPosesAndDepthOffsets) {
  const auto& rig = Rig();
  const CalibrationResult result = CalibrateRig(rig.recorded, rig.views, Board(), TestOptions());
  std::printf("%s", result.summary.FullReport().c_str());
  // Measured: side sensors 0.016°/0.60 mm and 0.004°/0.41 mm (color_from_depth
  // 0.022°/0.43 mm, 0.010°/0.37 mm), the reference's color_from_depth 0.011°/0.25 mm.
  ExpectMatchesTruth(result, rig, 0.05, 1.0);
  EXPECT_LT(result.summary.rms_px, 0.3);
  EXPECT_EQ(result.rig.reference_sensor, "back");
  // The reference's pose is the capture's (it defines the world frame).
  EXPECT_LT(RotationDistance(result.rig.sensors.at("back").world_from_depth,
                             rig.recorded.sensors[0].world_from_depth),
            1e-12);
  ASSERT_EQ(result.summary.sensors.size(), 3u);
  for (const auto& s : result.summary.sensors) {
    EXPECT_GT(s.ir_views, 2) << s.name;
    EXPECT_GT(s.color_views, 2) << s.name;
    EXPECT_TRUE(s.depth_offset_measured) << s.name;
    EXPECT_TRUE(s.color_from_depth_refined) << s.name;
  }
  const Json j = result.summary.ToJson();
  EXPECT_EQ(j["per_view"].size(), 6u * 3u * 2u);

  // The board plane in the depth image as a constraint of the joint solve
  // (CalibrationOptions::depth_plane) against the corners alone, on the same
  // views: without it the depth camera's pose rests on the IR corners (the
  // color corners reach it only through color_from_depth, refined from those
  // same IR corners). Here rather than in a test of its own, which would
  // render Rig() again under ctest (one process per test).
  CalibrationOptions corners_only = TestOptions();
  corners_only.depth_plane = false;
  const CalibrationResult& with = result;
  const CalibrationResult without = CalibrateRig(rig.recorded, rig.views, Board(), corners_only);
  double worst_with_deg = 0, worst_with_mm = 0, worst_without_deg = 0, worst_without_mm = 0;
  for (const Sensor& truth : rig.truth) {
    const SensorPose& a = with.rig.sensors.at(truth.name);
    const SensorPose& b = without.rig.sensors.at(truth.name);
    worst_with_deg =
        std::max(worst_with_deg, RotationDistance(a.color_from_depth, truth.color_from_depth));
    worst_with_mm =
        std::max(worst_with_mm, TranslationDistance(a.world_from_depth, truth.world_from_depth));
    worst_without_deg =
        std::max(worst_without_deg, RotationDistance(b.color_from_depth, truth.color_from_depth));
    worst_without_mm =
        std::max(worst_without_mm, TranslationDistance(b.world_from_depth, truth.world_from_depth));
    EXPECT_NEAR(a.depth_offset_mm, truth.depth_offset_mm, 1.0) << truth.name;  // measured <= 0.41
  }
  worst_with_deg /= kDeg;
  worst_without_deg /= kDeg;
  worst_with_mm *= 1e3;
  worst_without_mm *= 1e3;
  std::printf(
      "worst color_from_depth rotation / pose translation: with the plane %.4f deg / %.3f "
      "mm, corners only %.4f deg / %.3f mm\n",
      worst_with_deg, worst_with_mm, worst_without_deg, worst_without_mm);
  // Measured: with 0.022 deg / 0.60 mm, without 0.116 deg / 2.36 mm.
  EXPECT_LT(worst_with_deg, 0.5 * worst_without_deg);
  EXPECT_LT(worst_with_mm, 0.5 * worst_without_mm);
  for (const auto& s : with.summary.sensors) {
    EXPECT_GT(s.plane_samples, 6 * 1000) << s.name;
    // The synthetic depth noise: uniform +-1 mm, then rounded to whole mm.
    EXPECT_GT(s.plane_sigma_mm, 0.4) << s.name;
    EXPECT_LT(s.plane_sigma_mm, 1.0) << s.name;
    EXPECT_LT(s.plane_correlation, 1.2) << s.name;
  }
}

TEST(CalibrateRig, MissedDetectionsStillCalibrate) {
  calib_testing::SynthRig rig = Rig();
  // The board is missing from some views: images absent, or showing no board.
  const cv::Mat blank_ir(424, 512, CV_16UC1, cv::Scalar(800));
  const cv::Mat blank_color(1080, 1920, CV_8UC3, cv::Scalar(90, 90, 90));
  rig.views[0].frames[1].ir = cv::Mat();
  rig.views[0].frames[1].color = cv::Mat();
  rig.views[3].frames[2].color = blank_color;
  rig.views[3].frames[0].color = blank_color;
  rig.views[5].frames[0].ir = blank_ir;
  const CalibrationResult result = CalibrateRig(rig.recorded, rig.views, Board(), TestOptions());
  // Two to three views left per side sensor: a looser bound (measured: worst
  // 0.023°/0.41 mm, color_from_depth 0.043°/0.73 mm; corners alone gave
  // 0.286°/3.58 mm and 0.243°/3.40 mm).
  ExpectMatchesTruth(result, rig, 0.1, 1.5);
  int missed = 0;
  for (const auto& o : result.summary.observations_report) {
    if ((o.view == "view3" && o.sensor == "right" && o.camera == "color") ||
        (o.view == "view0" && o.sensor == "left")) {
      EXPECT_FALSE(o.detected) << o.view << " " << o.sensor << " " << o.camera;
    }
    missed += o.detected ? 0 : 1;
  }
  EXPECT_GE(missed, 12 + 5);  // 12 never facing the camera, 5 taken away
}

// A board whose pattern shows from behind (the simulator's calibration_board
// renders its board so): "right" stands at -110°, on the far side of the
// boards that face "back" and "left", and sees them from behind, mirrored;
// the handedness rule then labels its corners mirrored, and the solve must
// recognise that to use them (it is the only way "right" connects).
TEST(CalibrateRig, BoardSeenFromBehindIsRelabeledMirrored) {
  calib_testing::SynthBoardLook look;
  look.two_sided = true;
  const calib_testing::SynthRig rig =
      calib_testing::MakeSynthRig(Board(), 6, 7, look, {0.0, 70.0, -110.0});
  const CalibrationResult result = CalibrateRig(rig.recorded, rig.views, Board(), TestOptions());
  std::printf("%s", result.summary.FullReport().c_str());
  // Measured: worst 0.013°/0.54 mm, color_from_depth 0.017°/0.36 mm (corners
  // alone: 0.075°/1.19 mm, 0.083°/1.15 mm).
  ExpectMatchesTruth(result, rig, 0.05, 1.0);
  int right_used = 0;
  for (const auto& o : result.summary.observations_report) {
    if (o.sensor == "right" && o.used) {
      ++right_used;
      EXPECT_TRUE(o.mirrored) << o.view << " " << o.camera;
    }
    if (o.sensor != "right" && o.used) {
      EXPECT_FALSE(o.mirrored) << o.view << " " << o.sensor;
    }
  }
  EXPECT_GE(right_used, 4);
}

// Depth that disagrees with the IR corners (here a ramp across the left
// sensor's depth images, 0.1 mm per pixel in x: its board planes turn by
// ~4°) must not pull the depth camera off its corners: the plane solution is
// detected by the IR corner RMS it raises and the corners' solution kept.
TEST(CalibrateRig, DepthThatDisagreesWithTheCornersIsNotUsed) {
  calib_testing::SynthRig rig = calib_testing::MakeSynthRig(Board(), 2);
  for (auto& v : rig.views) {
    cv::Mat& depth = v.frames[1].depth_mm;
    for (int y = 0; y < depth.rows; ++y)
      for (int x = 0; x < depth.cols; ++x)
        depth.at<uint16_t>(y, x) = static_cast<uint16_t>(depth.at<uint16_t>(y, x) + x / 10);
  }
  const CalibrationResult result = CalibrateRig(rig.recorded, rig.views, Board(), TestOptions());
  EXPECT_FALSE(result.summary.depth_plane_used);
  EXPECT_NE(result.summary.depth_plane_note.find("'left'"), std::string::npos)
      << result.summary.depth_plane_note;
  CalibrationOptions corners_only = TestOptions();
  corners_only.depth_plane = false;
  const CalibrationResult expected = CalibrateRig(rig.recorded, rig.views, Board(), corners_only);
  for (const Sensor& truth : rig.truth) {
    const SensorPose& a = result.rig.sensors.at(truth.name);
    const SensorPose& b = expected.rig.sensors.at(truth.name);
    EXPECT_LT(RotationDistance(a.world_from_depth, b.world_from_depth), 1e-9) << truth.name;
    EXPECT_LT(TranslationDistance(a.world_from_depth, b.world_from_depth), 1e-9) << truth.name;
  }
}

TEST(CalibrateRig, SensorNeverSharingTheBoardIsAnError) {
  calib_testing::SynthRig rig = Rig();
  rig.views.resize(3);
  for (auto& v : rig.views) {
    v.frames[2].ir = cv::Mat();
    v.frames[2].color = cv::Mat();
  }
  try {
    CalibrateRig(rig.recorded, rig.views, Board(), TestOptions());
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("right"), std::string::npos) << e.what();
  }
}

TEST(CalibrateRig, DisabledKeepsTheCapturesCalibration) {
  CalibrationOptions off;
  off.enabled = false;
  const auto& rig = Rig();
  const CalibrationResult result = CalibrateRig(rig.recorded, {}, Board(), off);
  EXPECT_EQ(result.rig.sensors.size(), 3u);
  EXPECT_LT(RotationDistance(result.rig.sensors.at("left").world_from_depth,
                             rig.recorded.sensors[1].world_from_depth),
            1e-12);
  CalibrationOptions bad;
  bad.huber_px = -1;
  EXPECT_THROW(CheckOptions(bad), Error);
  bad = CalibrationOptions();
  bad.detect.ir_upscale = 9;
  EXPECT_THROW(CheckOptions(bad), Error);
}

TEST(EstimateDepthOffset, ExactOnAnAnalyticPlane) {
  const CameraModel cam = CameraModel::KinectV2Depth();
  const Rigid3 pose = calib_testing::BoardFacing(Board(), {0.05, 0.02, 1.1}, 0.1, {0.3, -0.2, 0});
  calib_testing::SynthBoardLook look;
  look.depth_noise_mm = 0;
  const cv::Mat depth =
      calib_testing::RenderDepth(calib_testing::RayGrid(cam), pose, Board(), 23.0, look);
  const DepthOffsetEstimate e = EstimateDepthOffset(cam, depth, Board(), pose, {});
  ASSERT_TRUE(e.ok);
  EXPECT_NEAR(e.offset_mm, 23.0, 0.5);  // the depth image rounds to whole mm
  EXPECT_GT(e.samples, 500);
  EXPECT_THROW(EstimateDepthOffset(cam, cv::Mat(10, 10, CV_16UC1), Board(), pose, {}), Error);
}

// The depth-noise model behind the board-plane weights, on a hand-made depth
// image of an analytic board plane: Gaussian noise of 3 mm where the IR shows
// a white square and 6 mm where it shows a black one is measured as such,
// with a correlation factor of 1; the same noise smoothed by a 3x3 box gives
// 5.4 (its 4x4 block means, over a 6x6 support with weights (1,2,3,3,2,1)^2,
// have a variance 16 * 28^2 / 144^2 * 9 = 5.44 times that of 16 independent
// pixels of the same pixel variance).
TEST(MeasureBoardDepthNoise, SeparatesDarkAndBrightSquaresAndMeasuresCorrelation) {
  const CameraModel cam = CameraModel::KinectV2Depth();
  const Rigid3 pose = calib_testing::BoardFacing(Board(), {0.02, -0.01, 0.7}, 0.1, {0.3, -0.2, 0});
  const calib_testing::RayGrid grid(cam);
  calib_testing::SynthBoardLook look;
  look.ir_noise = 0;
  look.ir_hot_spot = false;
  const cv::Mat ir = calib_testing::RenderIr(grid, pose, Board(), look);
  const Eigen::Vector3d n = pose.rotation.col(2);
  const double d = n.dot(pose.translation);
  cv::Mat white(cam.height, cam.width, CV_64FC1), plane_mm(cam.height, cam.width, CV_64FC1);
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      Rng rng(11, {static_cast<uint64_t>(y), static_cast<uint64_t>(x)});
      white.at<double>(y, x) = rng.Normal();
      plane_mm.at<double>(y, x) = 1000.0 * d / n.dot(cam.PixelToRay(Eigen::Vector2d(x, y)));
    }
  }
  // Amplitude of a white square at 0.7 m: 3000 / 0.49 ~ 6100, a black one ~580.
  auto depth_with = [&](const cv::Mat& noise, double bright_sigma, double dark_sigma) {
    cv::Mat depth(cam.height, cam.width, CV_16UC1);
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x) {
        const double sigma = ir.at<uint16_t>(y, x) > 2500 ? bright_sigma : dark_sigma;
        depth.at<uint16_t>(y, x) = static_cast<uint16_t>(
            std::lround(plane_mm.at<double>(y, x) - 20.0 + sigma * noise.at<double>(y, x)));
      }
    return depth;
  };
  CalibrationOptions options;
  const BoardDepthNoise split =
      MeasureBoardDepthNoise(cam, depth_with(white, 3.0, 6.0), ir, Board(), pose, options);
  ASSERT_TRUE(split.ok);
  EXPECT_GT(split.samples, 3000);
  EXPECT_NEAR(split.sigma_bright_mm, 3.0, 0.3);
  EXPECT_NEAR(split.sigma_dark_mm, 6.0, 0.6);
  EXPECT_LT(split.correlation, 1.15);
  // Without an IR image: one sigma for all.
  const BoardDepthNoise one =
      MeasureBoardDepthNoise(cam, depth_with(white, 4.0, 4.0), cv::Mat(), Board(), pose, options);
  ASSERT_TRUE(one.ok);
  EXPECT_NEAR(one.sigma_bright_mm, 4.0, 0.3);
  EXPECT_EQ(one.sigma_bright_mm, one.sigma_dark_mm);
  EXPECT_LT(one.correlation, 1.15);
  // Smoothed: 3x3 box of 12 mm white noise (pixel sigma 4 mm).
  cv::Mat smooth;
  cv::blur(white, smooth, cv::Size(3, 3), cv::Point(-1, -1), cv::BORDER_REFLECT);
  const BoardDepthNoise corr =
      MeasureBoardDepthNoise(cam, depth_with(smooth, 12.0, 12.0), ir, Board(), pose, options);
  ASSERT_TRUE(corr.ok);
  EXPECT_NEAR(corr.sigma_bright_mm, 4.0, 0.4);
  EXPECT_NEAR(corr.correlation, 5.44, 0.8);
  std::printf(
      "depth noise: split %.2f / %.2f mm (corr %.2f), one %.2f mm (corr %.2f), smoothed "
      "%.2f mm corr %.2f\n",
      split.sigma_bright_mm, split.sigma_dark_mm, split.correlation, one.sigma_bright_mm,
      one.correlation, corr.sigma_bright_mm, corr.correlation);
}

// iai_kinect2's frame 0001 (../shared/data/kinect/iai_alberttjc): the depth
// offset on the board plane from the IR corners, against calib_depth.yaml's
// depthShift (25.49 mm). iai_kinect2 stores images and calibration mirrored;
// used as stored (the offset does not depend on the mirroring).
TEST(CalibrateRigReal, IaiDepthOffsetAgainstDepthShift) {
  HAIRLAB_REQUIRE_SHARED_DATA();
  const auto dir = testing::SharedDataDir() / "kinect" / "iai_alberttjc";
  if (!std::filesystem::exists(dir / "calib_depth.yaml")) GTEST_SKIP() << dir << " is absent";
  cv::FileStorage fs((dir / "calib_depth.yaml").string(), cv::FileStorage::READ);
  const double depth_shift = static_cast<double>(fs["depthShift"]);
  const CameraModel ir_cam = ReadIaiCalibration(dir, "kinect0").depth_camera;
  const cv::Mat ir = cv::imread((dir / "0001_sync_ir.png").string(), cv::IMREAD_UNCHANGED);
  const cv::Mat depth = cv::imread((dir / "0001_sync_depth.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(depth.type(), CV_16UC1);
  BoardDetectOptions detect;
  detect.mirrored = true;
  const BoardDetection d = DetectBoardIr(ir, Board(), detect);
  ASSERT_TRUE(d.found);
  const BoardPose pose = EstimateBoardPose(ir_cam, Board(), d.corners);
  const DepthOffsetEstimate e =
      EstimateDepthOffset(ir_cam, depth, Board(), pose.camera_from_board, {});
  ASSERT_TRUE(e.ok);
  // The board pose from the color camera (4x the IR's resolution) through
  // calib_pose.yaml's color_from_ir.
  const CameraModel color_cam = ReadIaiCalibration(dir, "kinect0").color_camera;
  const cv::Mat color = cv::imread((dir / "0001_sync_color.png").string(), cv::IMREAD_GRAYSCALE);
  const BoardDetection dc = DetectBoard(color, Board(), detect);
  ASSERT_TRUE(dc.found);
  cv::FileStorage pose_fs((dir / "calib_pose.yaml").string(), cv::FileStorage::READ);
  cv::Mat r, t;
  pose_fs["rotation"] >> r;
  pose_fs["translation"] >> t;
  Rigid3 color_from_ir;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) color_from_ir.rotation(i, j) = r.at<double>(i, j);
    color_from_ir.translation[i] = t.at<double>(i);
  }
  const Rigid3 ir_from_board =
      color_from_ir.Inverse() * EstimateBoardPose(color_cam, Board(), dc.corners).camera_from_board;
  const DepthOffsetEstimate ec = EstimateDepthOffset(ir_cam, depth, Board(), ir_from_board, {});
  ASSERT_TRUE(ec.ok);
  std::printf(
      "iai frame 0001: depth offset from the IR pose %.2f mm (MAD %.2f mm, %d samples), "
      "from the color pose %.2f mm (MAD %.2f mm); calib_depth.yaml depthShift %.2f mm\n",
      e.offset_mm, e.mad_mm, e.samples, ec.offset_mm, ec.mad_mm, depth_shift);
  // Found: 58.4 mm from the IR pose (MAD 6.0 mm: the single-frame IR plane is
  // off in distance and tilt), 30.0 mm from the color pose (MAD 3.5 mm),
  // against iai_kinect2's 25.5 mm averaged over its whole session. The sign
  // agrees (raw Kinect depth reads short); one moving frame is not a calibration.
  EXPECT_GT(e.offset_mm, 0.0);
  EXPECT_NEAR(ec.offset_mm, depth_shift, 10.0);
  EXPECT_NEAR(e.offset_mm, depth_shift, 40.0);
}

}  // namespace
}  // namespace hairlab
