// Test and benchmark utility (not part of hairlab_recon's API): renders a
// checkerboard analytically into color, IR amplitude and depth images through a
// CameraModel, so board detection and rig calibration can be checked against
// exact, known answers without the simulator.
//
// Each pixel averages `supersample`^2 sub-pixel rays (bilinear between the
// camera's exact pixel-centre rays, so distortion is honoured) intersected with
// the board plane; the board is a (cols + 1) x (rows + 1) checker with a white
// margin, in front of a grey wall. Noise is a hash of the pixel (no RNG state),
// so images are identical on every run and thread count.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/camera.h"
#include "core/transform.h"
#include "recon/board_detect.h"

namespace hairlab::calib_testing {

struct SynthBoardLook {
  double margin_squares = 1.5;  // white border beyond the outer squares
  double black = 0.08, white = 0.85, wall = 0.45;  // albedo (color: x 255)
  double wall_z_m = 3.0;        // planar depth of the wall behind the board
  double color_noise = 2.0;     // uniform noise amplitude, 8-bit levels
  double ir_noise = 0.02;       // relative IR amplitude noise
  double ir_white_at_1m = 3000; // IR amplitude of the white squares at 1 m
  bool ir_hot_spot = true;      // a saturated specular blob (breaks linear scaling)
  double depth_noise_mm = 1.0;  // uniform noise amplitude, mm
  double blur_px = 0.6;         // Gaussian optics blur (sigma, pixels) of color and IR; 0 = off
};

inline double HashNoise(uint64_t a, uint64_t b, uint64_t c) {
  uint64_t z = a * 0x9E3779B97F4A7C15ull ^ (b + 0x632BE59BD9B4E019ull) * 0xBF58476D1CE4E5B9ull ^
               (c + 0x94D049BB133111EBull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return (z >> 11) * (1.0 / 9007199254740992.0) * 2.0 - 1.0;  // [-1, 1)
}

// Albedo along a camera ray (z = 1) and the planar depth it hits.
inline double ShadeRay(const Eigen::Vector3d& ray, const Rigid3& camera_from_board,
                       const BoardSpec& board, const SynthBoardLook& look, double* z_out) {
  const Eigen::Vector3d n = camera_from_board.rotation.col(2);
  const double d = n.dot(camera_from_board.translation);
  const double nr = n.dot(ray);
  const double s = board.square_m;
  const double m = look.margin_squares * s;
  if (std::abs(nr) > 1e-12) {
    const double z = d / nr;
    if (z > 0.05 && z < look.wall_z_m) {
      const Eigen::Vector3d b =
          camera_from_board.rotation.transpose() * (ray * z - camera_from_board.translation);
      if (b.x() >= -s - m && b.x() <= board.cols * s + m && b.y() >= -s - m &&
          b.y() <= board.rows * s + m) {
        *z_out = z;
        const int i = static_cast<int>(std::floor(b.x() / s)) + 1;
        const int j = static_cast<int>(std::floor(b.y() / s)) + 1;
        if (i >= 0 && i <= board.cols && j >= 0 && j <= board.rows && (i + j) % 2 == 0)
          return look.black;
        return look.white;
      }
    }
  }
  *z_out = look.wall_z_m;
  return look.wall;
}

// Albedo averaged over supersample^2 sub-pixel rays, and the pixel centre's depth.
inline void RenderAlbedo(const CameraModel& camera, const Rigid3& camera_from_board,
                         const BoardSpec& board, const SynthBoardLook& look, int supersample,
                         cv::Mat* albedo, cv::Mat* z_center) {
  const std::vector<Eigen::Vector3f> rays = camera.PixelRays();
  const int w = camera.width, h = camera.height;
  *albedo = cv::Mat(h, w, CV_64FC1);
  *z_center = cv::Mat(h, w, CV_64FC1);
  auto ray_at = [&](int x, int y) {
    x = std::clamp(x, 0, w - 1);
    y = std::clamp(y, 0, h - 1);
    return rays[static_cast<size_t>(y) * w + x].cast<double>();
  };
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const Eigen::Vector3d r00 = ray_at(x, y);
      double zc = 0;
      const double center = ShadeRay(r00, camera_from_board, board, look, &zc);
      z_center->at<double>(y, x) = zc;
      double sum = 0;
      for (int sy = 0; sy < supersample; ++sy) {
        for (int sx = 0; sx < supersample; ++sx) {
          const double dx = (sx + 0.5) / supersample - 0.5;
          const double dy = (sy + 0.5) / supersample - 0.5;
          // Bilinear between the pixel-centre rays of the neighbours on that side.
          const int nx = dx >= 0 ? x + 1 : x - 1, ny = dy >= 0 ? y + 1 : y - 1;
          const double ax = std::abs(dx), ay = std::abs(dy);
          const Eigen::Vector3d r = (1 - ax) * (1 - ay) * r00 + ax * (1 - ay) * ray_at(nx, y) +
                                    (1 - ax) * ay * ray_at(x, ny) + ax * ay * ray_at(nx, ny);
          double z;
          sum += supersample == 1 ? center : ShadeRay(r / r.z(), camera_from_board, board, look, &z);
        }
      }
      albedo->at<double>(y, x) = sum / (supersample * supersample);
    }
  }
  if (look.blur_px > 0) cv::GaussianBlur(*albedo, *albedo, cv::Size(), look.blur_px);
}

// 8-bit BGR color image.
inline cv::Mat RenderColor(const CameraModel& camera, const Rigid3& camera_from_board,
                           const BoardSpec& board, const SynthBoardLook& look = {},
                           int supersample = 2, uint64_t seed = 1) {
  cv::Mat albedo, z;
  RenderAlbedo(camera, camera_from_board, board, look, supersample, &albedo, &z);
  cv::Mat out(camera.height, camera.width, CV_8UC3);
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x) {
      const double v = 255.0 * albedo.at<double>(y, x) + look.color_noise * HashNoise(seed, x, y);
      const uint8_t g = static_cast<uint8_t>(std::clamp(std::lround(v), 0l, 255l));
      out.at<cv::Vec3b>(y, x) = cv::Vec3b(g, g, g);
    }
  return out;
}

// 16-bit IR amplitude: albedo / z^2, noise, a saturated hot spot.
inline cv::Mat RenderIr(const CameraModel& camera, const Rigid3& camera_from_board,
                        const BoardSpec& board, const SynthBoardLook& look = {},
                        int supersample = 3, uint64_t seed = 2) {
  cv::Mat albedo, z;
  RenderAlbedo(camera, camera_from_board, board, look, supersample, &albedo, &z);
  cv::Mat out(camera.height, camera.width, CV_16UC1);
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x) {
      const double zz = z.at<double>(y, x);
      double a = look.ir_white_at_1m / look.white * albedo.at<double>(y, x) / (zz * zz);
      a *= 1.0 + look.ir_noise * HashNoise(seed, x, y);
      if (look.ir_hot_spot && std::hypot(x - 0.8 * out.cols, y - 0.2 * out.rows) < 6) a = 65535;
      out.at<uint16_t>(y, x) = static_cast<uint16_t>(std::clamp(std::lround(a), 1l, 65535l));
    }
  return out;
}

// 16-bit raw depth (mm) of a sensor whose corrected depth = raw + offset_mm.
inline cv::Mat RenderDepth(const CameraModel& camera, const Rigid3& camera_from_board,
                           const BoardSpec& board, double depth_offset_mm,
                           const SynthBoardLook& look = {}, uint64_t seed = 3) {
  const std::vector<Eigen::Vector3f> rays = camera.PixelRays();
  cv::Mat out(camera.height, camera.width, CV_16UC1);
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x) {
      double z;
      ShadeRay(rays[static_cast<size_t>(y) * out.cols + x].cast<double>(), camera_from_board,
               board, look, &z);
      const double raw = z * 1000.0 - depth_offset_mm + look.depth_noise_mm * HashNoise(seed, x, y);
      out.at<uint16_t>(y, x) = static_cast<uint16_t>(std::clamp(std::lround(raw), 0l, 65535l));
    }
  return out;
}

// camera_from_board of a board whose centre sits at `center` (camera frame),
// facing the camera, turned by `roll_rad` about its normal and tilted by
// `tilt` (axis-angle, radians) after that.
inline Rigid3 BoardFacing(const BoardSpec& board, const Eigen::Vector3d& center, double roll_rad,
                          const Eigen::Vector3d& tilt = Eigen::Vector3d::Zero()) {
  const Eigen::Vector3d half((board.cols - 1) * board.square_m / 2,
                             (board.rows - 1) * board.square_m / 2, 0);
  const Rigid3 rot = Rigid3::FromAxisAngle(tilt, Eigen::Vector3d::Zero()) *
                     Rigid3::FromAxisAngle(Eigen::Vector3d(0, 0, roll_rad), Eigen::Vector3d::Zero());
  Rigid3 out;
  out.rotation = rot.rotation;
  out.translation = center - rot.rotation * half;
  return out;
}

}  // namespace hairlab::calib_testing
