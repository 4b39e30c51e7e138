// Pinhole camera with Brown–Conrady distortion (k1 k2 p1 p2 k3, OpenCV's order
// and model), for the Kinect v2 depth (IR) and color cameras.
//
// Pixel convention, stated once for all of hairlab: x right, y down, and pixel
// centres at integer coordinates, so pixel (0, 0) covers [-0.5, 0.5]^2 and the
// image spans [-0.5, width - 0.5] (OpenCV's convention). Images are indexed
// image.at<T>(y, x).
//
// "Normalized" coordinates are (X/Z, Y/Z) in the camera frame before
// distortion; "distorted normalized" after it; pixels = K * distorted.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/json_io.h"

namespace hairlab {

struct Distortion {
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;
  bool IsZero() const { return k1 == 0 && k2 == 0 && p1 == 0 && p2 == 0 && k3 == 0; }
};

struct CameraModel {
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  Distortion distortion;

  // Kinect v2 factory defaults (docs/references.md, libfreenect2 GitHub thread 41).
  static CameraModel KinectV2Depth();
  static CameraModel KinectV2Color();

  Eigen::Vector2d Distort(const Eigen::Vector2d& normalized) const;
  // Inverse of Distort by Newton iteration to 1e-12 (a cv::undistortPoints
  // with 5 fixed iterations is ~0.1 px off at the Kinect IR corners), on the
  // branch where the radial map increases from the centre: beyond a fold
  // (fitted calibrations fold in their corners) a second, outer preimage
  // exists that Newton can reach; it is refused, and a target beyond the fold
  // undistorts to the fold point in its direction.
  Eigen::Vector2d Undistort(const Eigen::Vector2d& distorted) const;
  // Whether the radial map r -> r (1 + k1 r^2 + k2 r^4 + k3 r^6) increases on
  // [0, r] for this undistorted radius: the points Undistort may return.
  bool RadialMapIncreasesTo(double r) const;

  // Camera-frame point to pixel (through the distortion). z must be > 0.
  Eigen::Vector2d Project(const Eigen::Vector3d& point_camera) const;
  // Pixel to the camera-frame ray with z = 1 (through the undistortion).
  Eigen::Vector3d PixelToRay(const Eigen::Vector2d& pixel) const;
  // Pixel and planar depth z (metres) to the camera-frame point.
  Eigen::Vector3d Unproject(const Eigen::Vector2d& pixel, double z) const {
    return PixelToRay(pixel) * z;
  }
  // Rays (z = 1) of every pixel centre, row-major: index y * width + x.
  // Cached by callers that unproject whole images.
  std::vector<Eigen::Vector3f> PixelRays() const;

  // Whether a pixel lies inside the image [-0.5, size - 0.5).
  bool Contains(const Eigen::Vector2d& pixel) const {
    return pixel.x() >= -0.5 && pixel.y() >= -0.5 && pixel.x() < width - 0.5 &&
           pixel.y() < height - 0.5;
  }

  cv::Matx33d K() const { return {fx, 0, cx, 0, fy, cy, 0, 0, 1}; }
  // {k1, k2, p1, p2, k3}, OpenCV's order.
  std::vector<double> DistCoeffs() const;

  // Throws Error (naming `where`) on a non-positive size or focal length, a
  // principal point far outside the image, non-finite values, or a distortion
  // that folds over inside the image (the model is not invertible there).
  void Validate(const std::string& where) const;
};

// JSON: {"width", "height", "fx", "fy", "cx", "cy", "distortion": {"k1","k2","p1","p2","k3"}}.
Json CameraToJson(const CameraModel& camera);
CameraModel CameraFromJson(const Json& j, const std::string& where);

}  // namespace hairlab
