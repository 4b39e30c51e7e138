#include "core/iai_import.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/persistence.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <Eigen/Eigenvalues>

#include "core/error.h"
#include "core/fs.h"
#include "core/image_io.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

namespace fs = std::filesystem;

fs::path RealRecording() { return testing::SharedDataDir() / "kinect" / "iai_alberttjc"; }

// ---- a synthetic recording, for the bad-input corpus ----

void WriteCameraYaml(const fs::path& path, const cv::Matx33d& k, const cv::Mat& dist) {
  cv::FileStorage fs(path.string(), cv::FileStorage::WRITE);
  fs << "cameraMatrix" << cv::Mat(k);
  fs << "distortionCoefficients" << dist;
  fs << "rotation" << cv::Mat::eye(3, 3, CV_64F);
}

void WriteSyntheticRecording(const fs::path& dir) {
  fs::create_directories(dir);
  WriteCameraYaml(dir / "calib_ir.yaml", {366.9, 0, 243.0, 0, 364.8, 207.7, 0, 0, 1},
                  (cv::Mat_<double>(1, 5) << 0.09, -0.27, 0.0, 0.0, 0.1));
  WriteCameraYaml(dir / "calib_color.yaml", {1059.9, 0, 954.9, 0, 1053.9, 523.7, 0, 0, 1},
                  (cv::Mat_<double>(1, 5) << 0.02, -0.03, 0.0, 0.0, 0.01));
  {
    cv::FileStorage fs((dir / "calib_pose.yaml").string(), cv::FileStorage::WRITE);
    fs << "rotation" << cv::Mat::eye(3, 3, CV_64F);
    fs << "translation" << (cv::Mat_<double>(3, 1) << -0.052, -0.0005, 0.0009);
  }
  {
    cv::FileStorage fs((dir / "calib_depth.yaml").string(), cv::FileStorage::WRITE);
    fs << "depthShift" << -13.35;
  }
  cv::Mat depth(424, 512, CV_16UC1, cv::Scalar(1500));
  depth(cv::Rect(0, 0, 100, 424)).setTo(0);
  WritePng(dir / "0000_sync_depth.png", depth);
  WritePng(dir / "0000_sync_ir.png", cv::Mat(424, 512, CV_16UC1, cv::Scalar(700)));
  WritePng(dir / "0000_sync_color.png", cv::Mat(1080, 1920, CV_8UC1, cv::Scalar(128)));
}

IaiImportOptions One(const fs::path& dir, const std::string& name = "kinect0") {
  IaiImportOptions o;
  o.recordings.push_back({dir, name, "0000"});
  return o;
}

TEST(IaiImport, SyntheticRecordingImports) {
  testing::ScratchDir scratch;
  WriteSyntheticRecording(scratch / "rec");
  const CaptureInfo info = ImportIai(One(scratch / "rec", "back"), scratch / "cap");
  EXPECT_EQ(info.provenance, "real");
  EXPECT_EQ(info.reference_sensor, "back");
  EXPECT_EQ(info.source["mirrored"], false);
  EXPECT_EQ(info.capture_id.substr(0, 4), "iai-");
  const CaptureInfo back = ReadCaptureInfo(scratch / "cap");
  const Sensor& s = back.GetSensor("back");
  EXPECT_EQ(s.depth_camera.fx, 366.9);
  EXPECT_EQ(s.depth_camera.cx, 243.0);
  EXPECT_EQ(s.color_camera.fy, 1053.9);
  EXPECT_EQ(s.depth_offset_mm, -13.35);
  EXPECT_EQ(s.color_from_depth.translation, Eigen::Vector3d(-0.052, -0.0005, 0.0009));
  const SensorFrames f = ReadSensorFrames(scratch / "cap", s);
  EXPECT_EQ(f.depth_mm.at<uint16_t>(10, 10), 0);
  EXPECT_EQ(f.depth_mm.at<uint16_t>(10, 200), 1500);
  EXPECT_EQ(f.color.at<cv::Vec3b>(500, 500), cv::Vec3b(128, 128, 128));
  // The color file is the recording's, byte for byte.
  EXPECT_EQ(ReadFileBytes(scratch / "cap" / "back" / "color.png"),
            ReadFileBytes(scratch / "rec" / "0000_sync_color.png"));
  // An explicit id wins; the derived one follows the content.
  IaiImportOptions o = One(scratch / "rec", "back");
  o.capture_id = "my-id";
  EXPECT_EQ(ImportIai(o, scratch / "cap2").capture_id, "my-id");
  WritePng(scratch / "rec" / "0000_sync_ir.png", cv::Mat(424, 512, CV_16UC1, cv::Scalar(701)));
  EXPECT_NE(ImportIai(One(scratch / "rec", "back"), scratch / "cap3").capture_id, info.capture_id);
}

TEST(IaiImport, BadRecordingCorpus) {
  testing::ScratchDir scratch;
  const fs::path rec = scratch / "rec";
  const fs::path out = scratch / "cap";
  WriteSyntheticRecording(rec);
  auto import = [&] { ImportIai(One(rec), out); };
  auto restore = [&] { WriteSyntheticRecording(rec); };

  fs::remove(rec / "calib_pose.yaml");
  EXPECT_ERROR_HAS(import(), "calib_pose.yaml: missing");
  restore();
  AtomicWriteFile(rec / "calib_ir.yaml", "");
  EXPECT_ERROR_HAS(import(), "calib_ir.yaml: empty file");
  AtomicWriteFile(rec / "calib_ir.yaml", "%YAML:1.0\n---\ncameraMatrix: [1, 2\n  : : :\n");
  EXPECT_ERROR_HAS(import(), "calib_ir.yaml");
  AtomicWriteFile(rec / "calib_ir.yaml", "%YAML:1.0\n---\nsomething: 3\n");
  EXPECT_ERROR_HAS(import(), "calib_ir.yaml: missing 'cameraMatrix'");
  WriteCameraYaml(rec / "calib_ir.yaml", {366.9, 0, 243.0, 0, NAN, 207.7, 0, 0, 1},
                  (cv::Mat_<double>(1, 5) << 0.09, -0.27, 0.0, 0.0, 0.1));
  EXPECT_ERROR_HAS(import(), "calib_ir.yaml: 'cameraMatrix' element 4 must be finite, got");
  WriteCameraYaml(rec / "calib_ir.yaml", {0, 0, 243.0, 0, 364.8, 207.7, 0, 0, 1},
                  (cv::Mat_<double>(1, 5) << 0.09, -0.27, 0.0, 0.0, 0.1));
  EXPECT_ERROR_HAS(import(), "calib_ir.yaml: camera.fx must be positive, got 0");
  WriteCameraYaml(rec / "calib_ir.yaml", {366.9, 0, 243.0, 0, 364.8, 207.7, 0, 0, 1},
                  (cv::Mat_<double>(1, 8) << 0.09, -0.27, 0.0, 0.0, 0.1, 0.3, 0, 0));
  EXPECT_ERROR_HAS(import(), "rational model");
  WriteCameraYaml(rec / "calib_ir.yaml", {366.9, 0, 243.0, 0, 364.8, 207.7, 0, 0, 1},
                  (cv::Mat_<double>(1, 3) << 0.09, -0.27, 0.0));
  EXPECT_ERROR_HAS(import(), "calib_ir.yaml: 'distortionCoefficients' must be a vector of at least 5");
  restore();
  {
    cv::FileStorage fs((rec / "calib_pose.yaml").string(), cv::FileStorage::WRITE);
    fs << "rotation" << (cv::Mat_<double>(3, 3) << 1, 0, 0, 0, 1, 0, 0, 0, -1);
    fs << "translation" << (cv::Mat_<double>(3, 1) << -0.052, 0, 0);
  }
  EXPECT_ERROR_HAS(import(), "calib_pose.yaml: rotation/translation.rotation must be a rotation");
  {
    cv::FileStorage fs((rec / "calib_pose.yaml").string(), cv::FileStorage::WRITE);
    fs << "rotation" << cv::Mat::eye(3, 3, CV_64F);
    fs << "translation" << (cv::Mat_<double>(3, 1) << -52.0, 0, 0);  // millimetres
  }
  EXPECT_ERROR_HAS(import(), "is not a Kinect v2 IR-to-color baseline");
  restore();
  AtomicWriteFile(rec / "calib_depth.yaml", "%YAML:1.0\n---\ndepthShift: .nan\n");
  EXPECT_ERROR_HAS(import(), "calib_depth.yaml: depthShift must be finite");
  AtomicWriteFile(rec / "calib_depth.yaml", "%YAML:1.0\n---\nshift: 3\n");
  EXPECT_ERROR_HAS(import(), "calib_depth.yaml: missing or non-numeric 'depthShift'");
  restore();
  WritePng(rec / "0000_sync_depth.png", cv::Mat(480, 640, CV_8UC1, cv::Scalar(1)));
  EXPECT_ERROR_HAS(import(), "0000_sync_depth.png: expected 512x424 16-bit grey, got 640x480 8-bit grey");
  const std::string ir = ReadFileBytes(rec / "0000_sync_ir.png");
  AtomicWriteFile(rec / "0000_sync_ir.png", ir.substr(0, ir.size() / 2));
  restore();
  AtomicWriteFile(rec / "0000_sync_ir.png", ir.substr(0, ir.size() / 2));
  EXPECT_ERROR_HAS(import(), "0000_sync_ir.png: truncated PNG");
  restore();
  fs::remove(rec / "0000_sync_color.png");
  EXPECT_ERROR_HAS(import(), "0000_sync_color.png: no such file");
  restore();
  EXPECT_ERROR_HAS(ImportIai(One(scratch / "nope"), out), "no such recording folder");
  IaiImportOptions twice = One(rec, "a");
  twice.recordings.push_back({rec, "a", "0000"});
  EXPECT_ERROR_HAS(ImportIai(twice, out), "sensor name 'a' given twice");
  EXPECT_ERROR_HAS(ImportIai(One(rec, "../evil"), out), "may hold only");
  EXPECT_ERROR_HAS(ImportIai(IaiImportOptions{}, out), "no recordings given");
  // Nothing was left under the output name by any failure.
  EXPECT_FALSE(fs::exists(out));
  EXPECT_NO_THROW(import());
}

// ---- the real capture in ../shared/data ----

TEST(IaiImportReal, ImportsWithTheFilesNumbers) {
  HAIRLAB_REQUIRE_SHARED_DATA();
  testing::ScratchDir scratch;
  const fs::path rec = RealRecording();
  ImportIai(One(rec, "kinect0"), scratch / "cap");
  const CaptureInfo info = ReadCaptureInfo(scratch / "cap");
  const Sensor& s = info.GetSensor("kinect0");
  const SensorFrames f = ReadSensorFrames(scratch / "cap", s);
  ASSERT_EQ(f.depth_mm.cols, 512);
  ASSERT_EQ(f.depth_mm.rows, 424);
  EXPECT_EQ(f.color.cols, 1920);
  EXPECT_EQ(f.color.rows, 1080);

  // Independently, with plain OpenCV: the share of non-zero pixels and the median.
  const cv::Mat raw = cv::imread((rec / "0000_sync_depth.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(raw.type(), CV_16UC1);
  EXPECT_EQ(cv::norm(raw, f.depth_mm, cv::NORM_INF), 0.0);  // unchanged, unflipped
  const double share = cv::countNonZero(raw) / static_cast<double>(raw.total());
  std::vector<uint16_t> valid;
  for (int y = 0; y < raw.rows; ++y)
    for (int x = 0; x < raw.cols; ++x)
      if (raw.at<uint16_t>(y, x) != 0) valid.push_back(raw.at<uint16_t>(y, x));
  std::sort(valid.begin(), valid.end());
  const size_t n = valid.size();
  const double median = n % 2 ? valid[n / 2] : 0.5 * (valid[n / 2 - 1] + valid[n / 2]);
  const DepthStats ds = ComputeDepthStats(f.depth_mm);
  std::printf("real capture frame 0000: valid depth share %.6f (%lld of %lld), median %.1f mm\n",
              ds.valid_share, static_cast<long long>(ds.valid), static_cast<long long>(ds.total),
              ds.median_mm);
  EXPECT_DOUBLE_EQ(ds.valid_share, share);
  EXPECT_DOUBLE_EQ(ds.median_mm, median);
  // The numbers the files hold (measured once, kept as a regression anchor).
  EXPECT_NEAR(ds.valid_share, 0.87, 0.1);

  // The calibration equals the YAML values.
  EXPECT_EQ(s.depth_camera.fx, 3.7841655563165887e+02);
  EXPECT_EQ(s.depth_camera.fy, 3.8319185607185238e+02);
  EXPECT_EQ(s.depth_camera.cx, 2.5366891565288495e+02);
  EXPECT_EQ(s.depth_camera.cy, 1.9005466139352319e+02);
  EXPECT_EQ(s.depth_camera.distortion.k1, 1.0208314569573707e-01);
  EXPECT_EQ(s.depth_camera.distortion.k2, -2.0310303005835004e-01);
  EXPECT_EQ(s.depth_camera.distortion.p1, -1.1251726612173270e-02);
  EXPECT_EQ(s.depth_camera.distortion.p2, 3.6372169693193522e-03);
  EXPECT_EQ(s.depth_camera.distortion.k3, -1.1137810763396604e-01);
  EXPECT_EQ(s.color_camera.fx, 1.0674586432328520e+03);
  EXPECT_EQ(s.color_camera.fy, 1.0699125049102161e+03);
  EXPECT_EQ(s.color_camera.cx, 9.8357081291721704e+02);
  EXPECT_EQ(s.color_camera.cy, 5.3184671199465856e+02);
  EXPECT_EQ(s.color_camera.distortion.k1, 2.5501409985990094e-02);
  EXPECT_EQ(s.color_camera.distortion.k3, -1.3117005680130259e-01);
  EXPECT_EQ(s.color_from_depth.rotation(0, 0), 9.9994077229087008e-01);
  EXPECT_EQ(s.color_from_depth.rotation(1, 2), -5.1282595706733533e-02);
  EXPECT_EQ(s.color_from_depth.rotation(2, 1), 5.1308806845135002e-02);
  EXPECT_EQ(s.color_from_depth.translation.x(), -5.2575448041434783e-02);
  EXPECT_EQ(s.color_from_depth.translation.y(), 3.7233566365695511e-03);
  EXPECT_EQ(s.color_from_depth.translation.z(), -2.8112385927105611e-02);
  EXPECT_EQ(s.depth_offset_mm, 2.5494991387182466e+01);
  // And with OpenCV's own reader of the same file.
  cv::FileStorage yaml((rec / "calib_ir.yaml").string(), cv::FileStorage::READ);
  cv::Mat k;
  yaml["cameraMatrix"] >> k;
  EXPECT_EQ(s.depth_camera.fx, k.at<double>(0, 0));
  EXPECT_EQ(s.depth_camera.cy, k.at<double>(1, 2));
  // The color camera sits about +52 mm along the IR camera's x axis.
  const Eigen::Vector3d color_centre = s.color_from_depth.Inverse().translation;
  EXPECT_NEAR(color_centre.x(), 0.052, 0.005);
}

// The checkerboard's inner corners found in the color image, and the depth
// points that project onto them through color_from_depth: with the
// convention right, these are the board's corners in 3D (coplanar, evenly
// spaced); with the depth mirrored they are not.
struct BoardCheck {
  int corners_found = 0;
  int corners_with_depth = 0;
  double plane_rms_mm = 1e9;
  double spacing_mean_mm = 0;
  double spacing_cv = 1e9;  // std / mean of neighbouring corner distances
  double distance_m = 0;
  // Median distance between the depth-based corners and the corners of the
  // board's pose solved from the color image alone (5x7, 30 mm squares).
  double pnp_error_mm = 1e9;
  double pnp_z_difference_mm = 0;  // mean depth-based z minus PnP z
};

BoardCheck CheckBoard(const Sensor& s, const cv::Mat& depth_mm, const cv::Mat& color,
                      const std::vector<cv::Point2f>& corners, cv::Size pattern) {
  BoardCheck out;
  out.corners_found = static_cast<int>(corners.size());
  const std::vector<Eigen::Vector3f> rays = s.depth_camera.PixelRays();
  // Each corner: the color-frame points of depth pixels projecting within 3 px.
  std::vector<std::vector<Eigen::Vector3d>> near(corners.size());
  for (int y = 0; y < depth_mm.rows; ++y) {
    for (int x = 0; x < depth_mm.cols; ++x) {
      const uint16_t d = depth_mm.at<uint16_t>(y, x);
      if (d == 0) continue;
      const double z = (d + s.depth_offset_mm) * 1e-3;
      const Eigen::Vector3d pd = rays[y * depth_mm.cols + x].cast<double>() * z;
      const Eigen::Vector3d pc = s.color_from_depth * pd;
      const Eigen::Vector2d u = s.color_camera.Project(pc);
      for (size_t i = 0; i < corners.size(); ++i) {
        if (std::hypot(u.x() - corners[i].x, u.y() - corners[i].y) < 3.0) near[i].push_back(pc);
      }
    }
  }
  (void)color;
  std::vector<Eigen::Vector3d> pts(corners.size(), Eigen::Vector3d::Constant(NAN));
  for (size_t i = 0; i < corners.size(); ++i) {
    if (near[i].empty()) continue;
    ++out.corners_with_depth;
    // The point nearest the camera's ray through the corner: median along z.
    std::vector<double> zs;
    for (const auto& p : near[i]) zs.push_back(p.z());
    std::nth_element(zs.begin(), zs.begin() + zs.size() / 2, zs.end());
    const double z = zs[zs.size() / 2];
    const Eigen::Vector3d ray = s.color_camera.PixelToRay({corners[i].x, corners[i].y});
    pts[i] = ray * z;
  }
  if (out.corners_with_depth < static_cast<int>(corners.size())) return out;
  // Plane fit.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= pts.size();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) cov += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  out.plane_rms_mm = 1000 * std::sqrt(es.eigenvalues()(0) / pts.size());
  out.distance_m = mean.norm();
  // Neighbour spacing along rows and columns of the pattern.
  std::vector<double> d;
  for (int r = 0; r < pattern.height; ++r) {
    for (int c = 0; c < pattern.width; ++c) {
      const int i = r * pattern.width + c;
      if (c + 1 < pattern.width) d.push_back((pts[i + 1] - pts[i]).norm());
      if (r + 1 < pattern.height) d.push_back((pts[i + pattern.width] - pts[i]).norm());
    }
  }
  double m = 0, v = 0;
  for (double x : d) m += x;
  m /= d.size();
  for (double x : d) v += (x - m) * (x - m);
  out.spacing_mean_mm = 1000 * m;
  out.spacing_cv = std::sqrt(v / d.size()) / m;

  std::vector<cv::Point3d> board;
  for (int r = 0; r < pattern.height; ++r)
    for (int c = 0; c < pattern.width; ++c) board.emplace_back(0.030 * c, 0.030 * r, 0.0);
  std::vector<cv::Point2d> image(corners.begin(), corners.end());
  cv::Vec3d rvec, tvec;
  cv::solvePnP(board, image, cv::Mat(s.color_camera.K()), s.color_camera.DistCoeffs(), rvec, tvec);
  cv::Matx33d rm;
  cv::Rodrigues(rvec, rm);
  std::vector<double> errors;
  for (size_t i = 0; i < board.size(); ++i) {
    const cv::Vec3d q = rm * cv::Vec3d(board[i].x, board[i].y, board[i].z) + tvec;
    errors.push_back(1000 * (pts[i] - Eigen::Vector3d(q[0], q[1], q[2])).norm());
    out.pnp_z_difference_mm += 1000 * (pts[i].z() - q[2]) / board.size();
  }
  std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
  out.pnp_error_mm = errors[errors.size() / 2];
  return out;
}

TEST(IaiImportReal, PointCloudLiesWhereTheSceneIs) {
  HAIRLAB_REQUIRE_SHARED_DATA();
  testing::ScratchDir scratch;
  ImportIai(One(RealRecording(), "kinect0"), scratch / "cap");
  const CaptureInfo info = ReadCaptureInfo(scratch / "cap");
  const Sensor& s = info.sensors[0];
  const SensorFrames f = ReadSensorFrames(scratch / "cap", s);

  // The centre of the view (the doorway and the chair): depth in the Kinect's range.
  std::vector<double> centre;
  const std::vector<Eigen::Vector3f> rays = s.depth_camera.PixelRays();
  for (int y = 162; y < 262; ++y) {
    for (int x = 206; x < 306; ++x) {
      const uint16_t d = f.depth_mm.at<uint16_t>(y, x);
      if (d == 0) continue;
      const Eigen::Vector3f p = rays[y * 512 + x] * static_cast<float>((d + s.depth_offset_mm) * 1e-3);
      centre.push_back(p.z());
    }
  }
  ASSERT_GT(centre.size(), 5000u);
  std::nth_element(centre.begin(), centre.begin() + centre.size() / 2, centre.end());
  const double centre_median = centre[centre.size() / 2];
  EXPECT_GT(centre_median, 0.5);
  EXPECT_LT(centre_median, 4.5);

  cv::Mat grey;
  cv::cvtColor(f.color, grey, cv::COLOR_BGR2GRAY);
  const cv::Size pattern(5, 7);
  std::vector<cv::Point2f> corners;
  ASSERT_TRUE(cv::findChessboardCorners(grey, pattern, corners,
                                        cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE))
      << "the checkerboard (5x7 inner corners) is not found in the color image";
  cv::cornerSubPix(grey, corners, {11, 11}, {-1, -1},
                   cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 50, 1e-3));
  const BoardCheck ok = CheckBoard(s, f.depth_mm, f.color, corners, pattern);
  cv::Mat mirrored;
  cv::flip(f.depth_mm, mirrored, 1);
  const BoardCheck bad = CheckBoard(s, mirrored, f.color, corners, pattern);
  std::printf("centre median depth %.3f m; board: %d corners, plane rms %.2f mm, spacing %.1f mm "
              "(cv %.3f) at %.3f m, %.1f mm from the color-only PnP pose (z %+.1f mm); with depth mirrored: plane rms "
              "%.1f mm, spacing %.1f mm (cv %.3f), %.1f mm from PnP\n",
              centre_median, ok.corners_found, ok.plane_rms_mm, ok.spacing_mean_mm, ok.spacing_cv,
              ok.distance_m, ok.pnp_error_mm, ok.pnp_z_difference_mm, bad.plane_rms_mm, bad.spacing_mean_mm, bad.spacing_cv,
              bad.pnp_error_mm);
  EXPECT_EQ(ok.corners_with_depth, 35);
  EXPECT_LT(ok.plane_rms_mm, 5.0);
  EXPECT_LT(ok.spacing_cv, 0.1);
  // The board's squares are 30 mm (5x7 inner corners, docs/formats.md's calibrate example).
  EXPECT_NEAR(ok.spacing_mean_mm, 30.0, 1.5);
  // Measured 14.2 mm, almost all along z (-13.4 mm): a 1% error in the printed
  // square size alone moves the PnP pose 15 mm at 1.5 m, so 25 mm is the bound.
  EXPECT_LT(ok.pnp_error_mm, 25.0);
  EXPECT_GT(ok.distance_m, 0.5);
  EXPECT_LT(ok.distance_m, 4.5);
  // The mirrored alternative fails the same test.
  EXPECT_GT(bad.pnp_error_mm, 50.0);
}

TEST(IaiImportReal, TwoRecordingsFormOneCaptureDeterministically) {
  HAIRLAB_REQUIRE_SHARED_DATA();
  testing::ScratchDir scratch;
  IaiImportOptions o;
  o.recordings.push_back({RealRecording(), "back", "0000"});
  o.recordings.push_back({RealRecording(), "left", "0001"});
  const CaptureInfo a = ImportIai(o, scratch / "a");
  const CaptureInfo b = ImportIai(o, scratch / "b");
  EXPECT_EQ(a.capture_id, b.capture_id);
  EXPECT_EQ(a.reference_sensor, "back");
  const CaptureInfo read = ReadCaptureInfo(scratch / "a");
  ASSERT_EQ(read.sensors.size(), 2u);
  for (const char* file : {"capture.json", "back/depth.png", "back/ir.png", "back/color.png",
                           "left/depth.png", "left/ir.png", "left/color.png"}) {
    EXPECT_EQ(ReadFileBytes(scratch / "a" / file), ReadFileBytes(scratch / "b" / file)) << file;
  }
  EXPECT_NE(ReadFileBytes(scratch / "a" / "back" / "depth.png"),
            ReadFileBytes(scratch / "a" / "left" / "depth.png"));
  EXPECT_NE(ImportIai(One(RealRecording(), "back"), scratch / "c").capture_id, a.capture_id);
}

}  // namespace
}  // namespace hairlab
