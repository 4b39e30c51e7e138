#include "core/camera.h"

#include <cmath>
#include <cstdio>
#include <limits>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "core/error.h"

namespace hairlab {
namespace {

// The real iai_kinect2 checkerboard calibrations (kinect_cal_data), as in the
// shared data's calib_ir.yaml / calib_color.yaml: both fold just inside the
// image corners, which Validate() must accept (see camera.cc).
CameraModel IaiIr() {
  CameraModel c;
  c.width = 512;
  c.height = 424;
  c.fx = 3.7841655563165887e+02;
  c.fy = 3.8319185607185238e+02;
  c.cx = 2.5366891565288495e+02;
  c.cy = 1.9005466139352319e+02;
  c.distortion = {1.0208314569573707e-01, -2.0310303005835004e-01, -1.1251726612173270e-02,
                  3.6372169693193522e-03, -1.1137810763396604e-01};
  return c;
}

std::vector<CameraModel> KinectCameras() {
  CameraModel color = CameraModel::KinectV2Color();
  // The factory color model has no distortion; give one a mild one so the
  // color-size round trip exercises Newton too.
  CameraModel color_distorted = color;
  color_distorted.distortion = {0.03, -0.05, 0.001, -0.002, 0.01};
  return {CameraModel::KinectV2Depth(), color, color_distorted};
}

TEST(Camera, KinectDefaults) {
  const CameraModel d = CameraModel::KinectV2Depth();
  EXPECT_EQ(d.width, 512);
  EXPECT_EQ(d.height, 424);
  EXPECT_DOUBLE_EQ(d.fx, 368.10);
  EXPECT_DOUBLE_EQ(d.fy, 368.10);
  EXPECT_DOUBLE_EQ(d.cx, 261.70);
  EXPECT_DOUBLE_EQ(d.cy, 202.52);
  EXPECT_DOUBLE_EQ(d.distortion.k1, 0.0841);
  EXPECT_DOUBLE_EQ(d.distortion.k2, -0.2716);
  EXPECT_DOUBLE_EQ(d.distortion.k3, 0.1019);
  const CameraModel c = CameraModel::KinectV2Color();
  EXPECT_EQ(c.width, 1920);
  EXPECT_EQ(c.height, 1080);
  EXPECT_DOUBLE_EQ(c.fx, 1081.37);
  EXPECT_DOUBLE_EQ(c.cx, 959.5);
  EXPECT_DOUBLE_EQ(c.cy, 539.5);
  EXPECT_TRUE(c.distortion.IsZero());
  EXPECT_NO_THROW(d.Validate("depth"));
  EXPECT_NO_THROW(c.Validate("color"));
}

TEST(Camera, PixelConventionCentreAtIntegers) {
  CameraModel c;
  c.width = 4;
  c.height = 2;
  c.fx = c.fy = 1;
  c.cx = 1.5;  // the centre of a 4-pixel-wide image, pixel centres at 0..3
  c.cy = 0.5;
  EXPECT_TRUE(c.Contains({-0.5, -0.5}));
  EXPECT_FALSE(c.Contains({3.5, 0}));
  EXPECT_FALSE(c.Contains({0, -0.51}));
  const Eigen::Vector2d centre = c.Project({0, 0, 2});
  EXPECT_DOUBLE_EQ(centre.x(), 1.5);
  EXPECT_DOUBLE_EQ(centre.y(), 0.5);
}

// Every 8th pixel of both Kinect cameras: pixel -> ray -> pixel within 1e-4 px.
TEST(Camera, RoundTripWholeImage) {
  for (const CameraModel& cam : KinectCameras()) {
    double worst = 0;
    for (int y = 0; y < cam.height; y += 8) {
      for (int x = 0; x < cam.width; x += 8) {
        const Eigen::Vector2d px(x, y);
        const Eigen::Vector3d p = cam.Unproject(px, 1.7);
        EXPECT_NEAR(p.z(), 1.7, 1e-12);
        worst = std::max(worst, (cam.Project(p) - px).norm());
      }
    }
    // The far corner too (not on the 8-grid).
    const Eigen::Vector2d corner(cam.width - 0.5, cam.height - 0.5);
    worst = std::max(worst, (cam.Project(cam.PixelToRay(corner)) - corner).norm());
    EXPECT_LT(worst, 1e-4) << cam.width << "x" << cam.height;
    EXPECT_LT(worst, 1e-8) << "Newton to 1e-12 should give far better than the requirement";
  }
}

TEST(Camera, DistortUndistortNormalized) {
  const CameraModel cam = CameraModel::KinectV2Depth();
  for (double x = -0.7; x <= 0.7; x += 0.05) {
    for (double y = -0.55; y <= 0.55; y += 0.05) {
      const Eigen::Vector2d n(x, y);
      EXPECT_LT((cam.Undistort(cam.Distort(n)) - n).norm(), 1e-12);
    }
  }
}

TEST(Camera, AgreesWithOpenCvProjectPoints) {
  for (const CameraModel& cam : {CameraModel::KinectV2Depth(), IaiIr()}) {
    std::vector<cv::Point3d> points;
    for (int i = 0; i < 200; ++i) {
      // A deterministic spread over the field of view at 0.5-4.5 m.
      const double z = 0.5 + 4.0 * ((i * 37) % 200) / 199.0;
      const double u = -0.6 + 1.2 * ((i * 53) % 200) / 199.0;
      const double v = -0.5 + 1.0 * ((i * 71) % 200) / 199.0;
      points.emplace_back(u * z, v * z, z);
    }
    std::vector<cv::Point2d> projected;
    const std::vector<double> dist = cam.DistCoeffs();
    cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cv::Mat(cam.K()), dist,
                      projected);
    double worst = 0;
    for (size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector2d ours = cam.Project({points[i].x, points[i].y, points[i].z});
      worst = std::max(worst, std::hypot(ours.x() - projected[i].x, ours.y() - projected[i].y));
    }
    EXPECT_LT(worst, 1e-6);
  }
}

// cv::undistortPointsIter run to tight criteria agrees; plain cv::undistortPoints
// (a fixed 5 fixed-point iterations) does not at the Kinect IR corners.
TEST(Camera, AgreesWithOpenCvUndistortPointsIter) {
  const CameraModel cam = CameraModel::KinectV2Depth();
  std::vector<cv::Point2d> pixels;
  for (int y = 0; y < cam.height; y += 8) {
    for (int x = 0; x < cam.width; x += 8) pixels.emplace_back(x, y);
  }
  const std::vector<cv::Point2d> corners = {
      {-0.5, -0.5}, {cam.width - 0.5, -0.5}, {-0.5, cam.height - 0.5},
      {cam.width - 0.5, cam.height - 0.5}};
  pixels.insert(pixels.end(), corners.begin(), corners.end());
  const std::vector<double> dist = cam.DistCoeffs();
  std::vector<cv::Point2d> tight, plain;
  // C++ spelling of Python's cv.undistortPointsIter: the TermCriteria overload.
  cv::undistortPoints(pixels, tight, cv::Mat(cam.K()), dist, cv::noArray(), cv::noArray(),
                          cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100,
                                           1e-12));
  cv::undistortPoints(pixels, plain, cv::Mat(cam.K()), dist);
  double worst_tight = 0, worst_plain_corner = 0;
  for (size_t i = 0; i < pixels.size(); ++i) {
    const Eigen::Vector3d ray = cam.PixelToRay({pixels[i].x, pixels[i].y});
    // Compare in pixels of the undistorted image (normalized * f).
    const double dt = std::hypot((ray.x() - tight[i].x) * cam.fx, (ray.y() - tight[i].y) * cam.fy);
    worst_tight = std::max(worst_tight, dt);
    if (i >= pixels.size() - corners.size()) {
      const double dp =
          std::hypot((ray.x() - plain[i].x) * cam.fx, (ray.y() - plain[i].y) * cam.fy);
      worst_plain_corner = std::max(worst_plain_corner, dp);
    }
  }
  std::printf("undistort vs cv::undistortPointsIter(1e-12): worst %.3g px; plain "
              "cv::undistortPoints at the IR corners: %.3f px off\n",
              worst_tight, worst_plain_corner);
  EXPECT_LT(worst_tight, 1e-4);
  // Measured: plain cv::undistortPoints is about 0.1 px off at the KinectV2Depth corners.
  EXPECT_GT(worst_plain_corner, 0.05);
  EXPECT_LT(worst_plain_corner, 0.5);
}

TEST(Camera, PixelRaysMatchPixelToRay) {
  const CameraModel cam = CameraModel::KinectV2Depth();
  const std::vector<Eigen::Vector3f> rays = cam.PixelRays();
  ASSERT_EQ(rays.size(), 512u * 424u);
  for (int y = 0; y < cam.height; y += 37) {
    for (int x = 0; x < cam.width; x += 41) {
      const Eigen::Vector3d r = cam.PixelToRay({x, y});
      EXPECT_LT((rays[y * cam.width + x].cast<double>() - r).norm(), 1e-6);
    }
  }
}

TEST(Camera, ProjectBehindCameraIsNotInImage) {
  const CameraModel cam = CameraModel::KinectV2Depth();
  EXPECT_FALSE(cam.Contains(cam.Project({0, 0, -1})));
  EXPECT_FALSE(cam.Contains(cam.Project({0, 0, 0})));
}

void ExpectInvalid(const CameraModel& c, const std::string& needle) {
  try {
    c.Validate("cam");
    ADD_FAILURE() << "expected an error containing '" << needle << "'";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(Camera, ValidateRejectsBadModels) {
  CameraModel c = CameraModel::KinectV2Depth();
  c.fx = 0;
  ExpectInvalid(c, "cam.fx must be positive, got 0");
  c = CameraModel::KinectV2Depth();
  c.fy = -3;
  ExpectInvalid(c, "cam.fy must be positive");
  c = CameraModel::KinectV2Depth();
  c.width = 0;
  ExpectInvalid(c, "cam.width");
  c = CameraModel::KinectV2Depth();
  c.height = -424;
  ExpectInvalid(c, "cam.height");
  c = CameraModel::KinectV2Depth();
  c.cx = std::nan("");
  ExpectInvalid(c, "cam.cx must be finite");
  c = CameraModel::KinectV2Depth();
  c.distortion.k2 = INFINITY;
  ExpectInvalid(c, "cam.distortion.k2 must be finite");
  c = CameraModel::KinectV2Depth();
  c.cx = 5000;
  ExpectInvalid(c, "cam.cx must lie within the image");
  // A strong barrel term folds at normalized radius 1/sqrt(3) = 0.577 < the edge.
  c = CameraModel::KinectV2Depth();
  c.distortion = {-1.0, 0, 0, 0, 0};
  ExpectInvalid(c, "folds inside the image");
  c.distortion = {0.0841, -0.2716, 0, 0, -1.5};
  ExpectInvalid(c, "folds inside the image");
}

TEST(Camera, ValidateAcceptsRealCalibrationThatFoldsInTheCorners) {
  const CameraModel c = IaiIr();
  EXPECT_NO_THROW(c.Validate("iai ir"));
  // The model folds before the corner: the corner pixel has no exact inverse,
  // and Undistort returns the fold point, finite and inside the image's cone.
  const Eigen::Vector3d ray = c.PixelToRay({-0.5, -0.5});
  EXPECT_TRUE(ray.allFinite());
  EXPECT_LT(ray.x(), 0);
  EXPECT_LT(ray.y(), 0);
  // Where it is invertible (well inside), the round trip holds.
  for (int y = 40; y < 400; y += 8) {
    for (int x = 40; x < 480; x += 8) {
      const Eigen::Vector2d px(x, y);
      EXPECT_LT((c.Project(c.PixelToRay(px)) - px).norm(), 1e-4);
    }
  }
}

// The simulator's colour camera (calib_color.yaml's distortion on the factory
// intrinsics) folds before its left and right edges' corners, where a second,
// outer preimage of each pixel exists. Every ray stays on the inner branch:
// each ray's direction agrees in sign with its pixel's offset from the centre,
// and along each column the rays' y rises with the pixel row (within a few
// pixels' worth where the corner pixels beyond the fold meet those just
// inside it, where the inverse is ill-conditioned).
TEST(Camera, UndistortNeverReturnsTheOuterPreimageBeyondAFold) {
  CameraModel c = CameraModel::KinectV2Color();
  c.distortion = {0.0255, 0.0388, 0.00092, 0.00198, -0.1312};
  EXPECT_NO_THROW(c.Validate("color"));
  for (int x : {0, 1, 40, 200, 960, 1720, 1919}) {
    double last_y = -std::numeric_limits<double>::infinity();
    for (int y = 0; y < c.height; ++y) {
      const Eigen::Vector3d ray = c.PixelToRay({double(x), double(y)});
      ASSERT_TRUE(ray.allFinite()) << x << " " << y;
      ASSERT_GE(ray.y(), last_y - 5 / c.fy) << "pixel (" << x << ", " << y << ")";
      last_y = ray.y();
      if (y < c.cy) {
        ASSERT_LT(ray.y(), 0) << "pixel (" << x << ", " << y << ")";
      }
      if (x < c.cx) {
        ASSERT_LT(ray.x(), 0) << "pixel (" << x << ", " << y << ")";
      }
      // Inside the fold, or at it (a corner beyond the fold undistorts to it).
      ASSERT_TRUE(c.RadialMapIncreasesTo(Eigen::Vector2d(ray.x(), ray.y()).norm() * (1 - 1e-9)));
    }
  }
}

TEST(Camera, RadialMapIncreasesToItsFoldAndNotBeyond) {
  CameraModel c;
  c.distortion = {-1.0, 0, 0, 0, 0};  // slope 1 - 3 r^2: folds at 1/sqrt(3)
  EXPECT_TRUE(c.RadialMapIncreasesTo(0.5));
  EXPECT_FALSE(c.RadialMapIncreasesTo(0.6));
  EXPECT_FALSE(c.RadialMapIncreasesTo(3.0));
  // k1 = -1, k2 = 0.4: slope (1 - s)(1 - 2 s) in s = r^2, negative on r in
  // (0.71, 1) and positive again beyond: the far radius is not reached from
  // the centre.
  c.distortion = {-1.0, 0.4, 0, 0, 0};
  EXPECT_TRUE(c.RadialMapIncreasesTo(0.6));
  EXPECT_FALSE(c.RadialMapIncreasesTo(0.8));
  EXPECT_FALSE(c.RadialMapIncreasesTo(1.2));
  c.distortion = {};
  EXPECT_TRUE(c.RadialMapIncreasesTo(100.0));
}

TEST(Camera, JsonRoundTripAndErrors) {
  const CameraModel c = IaiIr();
  const CameraModel back = CameraFromJson(CameraToJson(c), "cam");
  EXPECT_EQ(back.width, c.width);
  EXPECT_EQ(back.height, c.height);
  EXPECT_EQ(back.fx, c.fx);
  EXPECT_EQ(back.cy, c.cy);
  EXPECT_EQ(back.distortion.p1, c.distortion.p1);
  EXPECT_EQ(back.distortion.k3, c.distortion.k3);

  Json j = CameraToJson(c);
  j["fx"] = 0;
  try {
    CameraFromJson(j, "capture.json: sensors[1].depth_camera");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "capture.json: sensors[1].depth_camera.fx must be positive, got 0");
  }
  j = CameraToJson(c);
  j["distortion"]["k1"] = nullptr;  // what a NaN becomes in JSON
  EXPECT_THROW(CameraFromJson(j, "cam"), Error);
  j = CameraToJson(c);
  j["focal"] = 3;
  EXPECT_THROW(CameraFromJson(j, "cam"), Error);
  j = CameraToJson(c);
  j.erase("cy");
  EXPECT_THROW(CameraFromJson(j, "cam"), Error);
  j = CameraToJson(c);
  j["width"] = 512.5;
  EXPECT_THROW(CameraFromJson(j, "cam"), Error);
}

}  // namespace
}  // namespace hairlab
