#include "calib/board_detect.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/iai_import.h"
#include "calib/calibration_synth_testing.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

using calib_testing::BoardFacing;

constexpr double kDeg = M_PI / 180.0;

// The color camera's rays, computed once for all tests.
const calib_testing::RayGrid& ColorGrid(const CameraModel& cam) {
  static const calib_testing::RayGrid grid(cam);
  EXPECT_EQ(grid.camera.fx, cam.fx);
  return grid;
}

double MaxCornerError(const std::vector<Eigen::Vector2d>& a,
                      const std::vector<Eigen::Vector2d>& b) {
  EXPECT_EQ(a.size(), b.size());
  double worst = 0;
  for (size_t i = 0; i < std::min(a.size(), b.size()); ++i)
    worst = std::max(worst, (a[i] - b[i]).norm());
  return worst;
}

TEST(BoardSpec, ParsesIaiNames) {
  const BoardSpec b = ParseBoardSpec("5x7x0.030");
  EXPECT_EQ(b.cols, 5);
  EXPECT_EQ(b.rows, 7);
  EXPECT_DOUBLE_EQ(b.square_m, 0.03);
  const BoardSpec c = ParseBoardSpec("chess7x6x0.108");
  EXPECT_EQ(c.cols, 7);
  EXPECT_EQ(c.rows, 6);
  EXPECT_DOUBLE_EQ(c.square_m, 0.108);
  EXPECT_EQ(ParseBoardSpec(b.Name()).cols, 5);
  for (const char* bad : {"5x7", "5x7x", "ax7x0.03", "5x7x0.03m", "1x7x0.03", "5x7x-0.03", "5x7x2",
                          "circle5x7x0.03", ""}) {
    EXPECT_THROW(ParseBoardSpec(bad), Error) << bad;
  }
}

TEST(BoardSpec, ObjectPointsAreRowMajor) {
  const BoardSpec b = ParseBoardSpec("5x7x0.030");
  const auto p = b.ObjectPoints();
  ASSERT_EQ(p.size(), 35u);
  EXPECT_NEAR((p[1] - Eigen::Vector3d(0.03, 0, 0)).norm(), 0, 1e-12);
  EXPECT_NEAR((p[5] - Eigen::Vector3d(0, 0.03, 0)).norm(), 0, 1e-12);
  EXPECT_NEAR((p[34] - Eigen::Vector3d(0.12, 0.18, 0)).norm(), 0, 1e-12);
}

TEST(ToneMapIr, PercentilesIgnoreHotPixelsAndZeros) {
  cv::Mat ir(100, 100, CV_16UC1, cv::Scalar(100));
  ir(cv::Rect(50, 0, 50, 100)).setTo(1000);
  ir(cv::Rect(0, 0, 3, 3)).setTo(65535);  // 9 saturated pixels (< 0.5 %)
  ir(cv::Rect(0, 90, 100, 10)).setTo(0);  // invalid
  IrToneMapOptions o;
  o.clahe = false;
  o.low_percentile = 1;
  o.high_percentile = 99;
  const cv::Mat m = ToneMapIr(ir, o);
  ASSERT_EQ(m.type(), CV_8UC1);
  EXPECT_EQ(m.at<uint8_t>(50, 25), 0);
  EXPECT_EQ(m.at<uint8_t>(50, 75), 255);
  EXPECT_EQ(m.at<uint8_t>(95, 75), 0);  // invalid stays black
  o.mapping = "gamma";
  EXPECT_EQ(ToneMapIr(ir, o).at<uint8_t>(50, 75), 255);
  EXPECT_THROW(ToneMapIr(cv::Mat(10, 10, CV_8UC1), o), Error);
  o.mapping = "cubic";
  EXPECT_THROW(o.Check(), Error);
}

TEST(DetectBoard, ColorCornersSubPixel) {
  const BoardSpec board = ParseBoardSpec("5x7x0.030");
  const CameraModel cam = CameraModel::KinectV2Color();
  const Rigid3 pose = BoardFacing(board, {0.05, -0.03, 1.1}, 5 * kDeg, {0.3, -0.25, 0});
  const cv::Mat image = calib_testing::RenderColor(ColorGrid(cam), pose, board);
  const BoardDetection d = DetectBoard(image, board, BoardDetectOptions());
  ASSERT_TRUE(d.found);
  const auto truth = ProjectBoard(cam, board, pose);
  EXPECT_LT(MaxCornerError(d.corners, truth), 0.3);  // measured 0.21-0.22
  const BoardPose p = EstimateBoardPose(cam, board, d.corners);
  EXPECT_LT(RotationDistance(p.camera_from_board, pose) / kDeg, 0.1);
  EXPECT_LT(TranslationDistance(p.camera_from_board, pose), 1e-3);
  EXPECT_LT(p.rms_px, 0.1);

  EXPECT_EQ(d.detector, "classic");
  EXPECT_LT(d.grid_rms_px, 0.2);

  // The sector-based detector alone, at full size.
  BoardDetectOptions sb;
  sb.sector_based_first = true;
  sb.fallback = false;
  const BoardDetection c = DetectBoard(image, board, sb);
  ASSERT_TRUE(c.found);
  EXPECT_EQ(c.detector, "sb");
  EXPECT_LT(MaxCornerError(c.corners, truth), 0.3);
}

TEST(DetectBoard, IrCornersThroughToneMapping) {
  const BoardSpec board = ParseBoardSpec("5x7x0.030");
  const CameraModel cam = CameraModel::KinectV2Depth();  // with distortion
  const Rigid3 pose = BoardFacing(board, {-0.12, 0.05, 1.0}, -8 * kDeg, {-0.2, 0.35, 0});
  const cv::Mat ir = calib_testing::RenderIr(calib_testing::RayGrid(cam), pose, board);
  const BoardDetection d = DetectBoardIr(ir, board, BoardDetectOptions());
  ASSERT_TRUE(d.found);
  const auto truth = ProjectBoard(cam, board, pose);
  EXPECT_LT(MaxCornerError(d.corners, truth), 0.3);  // measured 0.21-0.22
  const BoardPose p = EstimateBoardPose(cam, board, d.corners);
  EXPECT_LT(RotationDistance(p.camera_from_board, pose) / kDeg, 0.5);
  EXPECT_LT(TranslationDistance(p.camera_from_board, pose), 2e-3);
}

TEST(DetectBoard, CanonicalOrderUndoesA180Turn) {
  const BoardSpec board = ParseBoardSpec("5x7x0.030");
  const CameraModel cam = CameraModel::KinectV2Color();
  for (double roll_deg : {10.0, 170.0, -100.0, 80.0}) {
    const Rigid3 pose = BoardFacing(board, {0, 0, 1.0}, roll_deg * kDeg, {0.2, 0.1, 0});
    const BoardDetection d =
        DetectBoard(calib_testing::RenderColor(ColorGrid(cam), pose, board), board, {});
    ASSERT_TRUE(d.found) << roll_deg;
    const auto truth = ProjectBoard(cam, board, pose);
    // The labels of the physical board turned upside down when it is.
    const bool upside_down = std::abs(roll_deg) > 90;
    EXPECT_LT(MaxCornerError(d.corners, upside_down ? TurnCornerOrder180(truth) : truth), 0.2)
        << roll_deg;
  }
}

TEST(DetectBoard, SquareBoardTurnsToYDown) {
  const BoardSpec board = ParseBoardSpec("6x6x0.030");
  const CameraModel cam = CameraModel::KinectV2Color();
  const Rigid3 pose = BoardFacing(board, {0, 0, 1.0}, 100 * kDeg);
  const BoardDetection d =
      DetectBoard(calib_testing::RenderColor(ColorGrid(cam), pose, board), board, {});
  ASSERT_TRUE(d.found);
  // Board +y (corner 0 -> corner 30) points down the image.
  const Eigen::Vector2d y = d.corners[30] - d.corners[0];
  EXPECT_GT(y.y(), 0.9 * y.norm());
  const Eigen::Vector2d x = d.corners[5] - d.corners[0];
  EXPECT_GT(x.x() * y.y() - x.y() * y.x(), 0);  // right-handed
}

TEST(DetectBoard, MirroredImageKeepsPhysicalLabels) {
  const BoardSpec board = ParseBoardSpec("5x7x0.030");
  const CameraModel cam = CameraModel::KinectV2Color();
  const Rigid3 pose = BoardFacing(board, {0.1, 0, 1.2}, 3 * kDeg, {0.1, 0.4, 0});
  const cv::Mat image = calib_testing::RenderColor(ColorGrid(cam), pose, board);
  cv::Mat flipped;
  cv::flip(image, flipped, 1);
  BoardDetectOptions mirrored;
  mirrored.mirrored = true;
  const BoardDetection d = DetectBoard(flipped, board, mirrored);
  ASSERT_TRUE(d.found);
  std::vector<Eigen::Vector2d> unflipped;
  for (const auto& c : d.corners) unflipped.emplace_back(cam.width - 1 - c.x(), c.y());
  EXPECT_LT(MaxCornerError(unflipped, ProjectBoard(cam, board, pose)), 0.35);  // measured 0.28
}

TEST(DetectBoard, NoBoardIsNotFound) {
  const BoardSpec board = ParseBoardSpec("5x7x0.030");
  const cv::Mat blank(1080, 1920, CV_8UC3, cv::Scalar(120, 120, 120));
  EXPECT_FALSE(DetectBoard(blank, board, {}).found);
  const cv::Mat ir(424, 512, CV_16UC1, cv::Scalar(900));
  EXPECT_FALSE(DetectBoardIr(ir, board, {}).found);
  EXPECT_THROW(DetectBoard(cv::Mat(), board, {}), Error);
}

TEST(DetectBoardReal, IaiColorAndIrPosesAgreeWithCalibPose) {
  HAIRLAB_REQUIRE_SHARED_DATA();
  const auto dir = testing::SharedDataDir() / "kinect" / "iai_alberttjc";
  if (!std::filesystem::exists(dir / "calib_pose.yaml")) GTEST_SKIP() << dir << " is absent";
  const BoardSpec board = ParseBoardSpec("5x7x0.030");
  BoardDetectOptions options;
  options.mirrored = true;  // iai_kinect2 stores flipped images with their calibration
  // The importer's reader: calibration as iai_kinect2 stored it.
  const Sensor iai = ReadIaiCalibration(dir, "kinect0");
  const CameraModel& color_cam = iai.color_camera;
  const CameraModel& ir_cam = iai.depth_camera;
  for (const char* frame : {"0000", "0001"}) {
    const cv::Mat color =
        cv::imread((dir / (std::string(frame) + "_sync_color.png")).string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(color.empty());
    const BoardDetection d = DetectBoard(color, board, options);
    EXPECT_TRUE(d.found) << "color " << frame;
  }
  const cv::Mat color = cv::imread((dir / "0001_sync_color.png").string(), cv::IMREAD_GRAYSCALE);
  const cv::Mat ir = cv::imread((dir / "0001_sync_ir.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(ir.type(), CV_16UC1);
  const BoardDetection dc = DetectBoard(color, board, options);
  const BoardDetection di = DetectBoardIr(ir, board, options);
  ASSERT_TRUE(dc.found);
  ASSERT_TRUE(di.found) << "IR of frame 0001";
  const BoardPose pc = EstimateBoardPose(color_cam, board, dc.corners);
  const BoardPose pi = EstimateBoardPose(ir_cam, board, di.corners);
  EXPECT_LT(pc.rms_px, 1.0);
  EXPECT_LT(pi.rms_px, 0.5);
  // calib_pose.yaml: cv::stereoCalibrate's R, T (a point in the IR camera
  // maps to R p + T in the color camera).
  cv::FileStorage fs((dir / "calib_pose.yaml").string(), cv::FileStorage::READ);
  cv::Mat r, t;
  fs["rotation"] >> r;
  fs["translation"] >> t;
  Rigid3 color_from_ir;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) color_from_ir.rotation(i, j) = r.at<double>(i, j);
    color_from_ir.translation[i] = t.at<double>(i);
  }
  const Rigid3 measured = pc.camera_from_board * pi.camera_from_board.Inverse();
  const double rot_deg = RotationDistance(measured, color_from_ir) / kDeg;
  const double trans_mm = TranslationDistance(measured, color_from_ir) * 1e3;
  std::printf(
      "iai frame 0001: color rms %.3f px, IR rms %.3f px; color_from_ir vs "
      "calib_pose.yaml: %.3f deg, %.2f mm (measured t = %.1f %.1f %.1f mm)\n",
      pc.rms_px, pi.rms_px, rot_deg, trans_mm, measured.translation.x() * 1e3,
      measured.translation.y() * 1e3, measured.translation.z() * 1e3);
  // Found: ~2.6° and ~76 mm in frame 0000, ~4.4° and ~126 mm in frame 0001
  // (mostly along y). The frames come from a hand-held, moving sensor (the
  // color image of 0001 is motion-blurred) and Kinect v2 color and IR are not
  // exposed at the same instant, so one frame pair cannot reproduce
  // calib_pose.yaml; this bounds the gross errors (a wrong labeling, a
  // mirrored convention: flipping the images gives ~10-13° and ~260-345 mm).
  EXPECT_LT(rot_deg, 6.0);
  EXPECT_LT(trans_mm, 200.0);
}

}  // namespace
}  // namespace hairlab
