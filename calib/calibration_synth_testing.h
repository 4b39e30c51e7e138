// Test and benchmark utility (not part of hairlab_calib's API): renders a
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

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "core/camera.h"
#include "core/capture.h"
#include "core/error.h"
#include "core/transform.h"
#include "calib/board_detect.h"
#include "calib/rig_calibration.h"

namespace hairlab::calib_testing {

struct SynthBoardLook {
  double margin_squares = 1.5;                     // white border beyond the outer squares
  double black = 0.08, white = 0.85, wall = 0.45;  // albedo (color: x 255)
  double wall_z_m = 3.0;                           // planar depth of the wall behind the board
  double color_noise = 2.0;                        // uniform noise amplitude, 8-bit levels
  double ir_noise = 0.02;                          // relative IR amplitude noise
  double ir_white_at_1m = 3000;                    // IR amplitude of the white squares at 1 m
  bool ir_hot_spot = true;      // a saturated specular blob (breaks linear scaling)
  double depth_noise_mm = 1.0;  // uniform noise amplitude, mm
  double blur_px = 0.6;         // Gaussian optics blur (sigma, pixels) of color and IR; 0 = off
  // The pattern shows from behind too (mirrored, as through a translucent
  // print; the simulator's calibration_board renders its board so).
  bool two_sided = false;
};

inline double HashNoise(uint64_t a, uint64_t b, uint64_t c) {
  uint64_t z = a * 0x9E3779B97F4A7C15ull ^ (b + 0x632BE59BD9B4E019ull) * 0xBF58476D1CE4E5B9ull ^
               (c + 0x94D049BB133111EBull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return (z >> 11) * (1.0 / 9007199254740992.0) * 2.0 - 1.0;  // [-1, 1)
}

inline uint64_t MixNoiseSeed(uint64_t seed, uint64_t a, uint64_t b, uint64_t c) {
  return seed * 1000003ull + a * 10007ull + b * 101ull + c;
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
    // The camera sees the board's back (its +z, the front's inward normal,
    // points toward the camera): plain board, no pattern.
    const bool back = nr < 0;
    if (z > 0.05 && z < look.wall_z_m) {
      const Eigen::Vector3d b =
          camera_from_board.rotation.transpose() * (ray * z - camera_from_board.translation);
      if (b.x() >= -s - m && b.x() <= board.cols * s + m && b.y() >= -s - m &&
          b.y() <= board.rows * s + m) {
        *z_out = z;
        if (back && !look.two_sided) return look.wall;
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

// The exact pixel-centre rays of a camera (z = 1), computed once per camera.
struct RayGrid {
  explicit RayGrid(const CameraModel& c) : camera(c), rays(c.PixelRays()) {}
  CameraModel camera;
  std::vector<Eigen::Vector3f> rays;
};

// Pixel box that holds the board's image (with margin), or the whole image.
inline cv::Rect BoardBox(const CameraModel& camera, const Rigid3& camera_from_board,
                         const BoardSpec& board, const SynthBoardLook& look) {
  const double s = board.square_m, m = look.margin_squares * s;
  const double x0 = -s - m, x1 = board.cols * s + m, y0 = -s - m, y1 = board.rows * s + m;
  double minx = 1e30, miny = 1e30, maxx = -1e30, maxy = -1e30;
  for (int i = 0; i <= 8; ++i) {
    for (int j = 0; j <= 8; ++j) {
      if (i != 0 && i != 8 && j != 0 && j != 8) continue;
      const Eigen::Vector3d p =
          camera_from_board * Eigen::Vector3d(x0 + (x1 - x0) * i / 8, y0 + (y1 - y0) * j / 8, 0);
      if (p.z() < 0.05) return cv::Rect(0, 0, camera.width, camera.height);
      const Eigen::Vector2d q = camera.Project(p);
      minx = std::min(minx, q.x());
      maxx = std::max(maxx, q.x());
      miny = std::min(miny, q.y());
      maxy = std::max(maxy, q.y());
    }
  }
  const int pad = 8;
  const cv::Rect box(
      static_cast<int>(std::floor(minx)) - pad, static_cast<int>(std::floor(miny)) - pad,
      static_cast<int>(maxx - minx) + 2 * pad + 2, static_cast<int>(maxy - miny) + 2 * pad + 2);
  return box & cv::Rect(0, 0, camera.width, camera.height);
}

// Albedo averaged over supersample^2 sub-pixel rays inside the board's box
// (the wall elsewhere), and the pixel centres' depth.
inline void RenderAlbedo(const RayGrid& grid, const Rigid3& camera_from_board,
                         const BoardSpec& board, const SynthBoardLook& look, int supersample,
                         cv::Mat* albedo, cv::Mat* z_center) {
  const CameraModel& camera = grid.camera;
  const std::vector<Eigen::Vector3f>& rays = grid.rays;
  const int w = camera.width, h = camera.height;
  *albedo = cv::Mat(h, w, CV_64FC1, cv::Scalar(look.wall));
  *z_center = cv::Mat(h, w, CV_64FC1, cv::Scalar(look.wall_z_m));
  const cv::Rect box = BoardBox(camera, camera_from_board, board, look);
  auto ray_at = [&](int x, int y) {
    x = std::clamp(x, 0, w - 1);
    y = std::clamp(y, 0, h - 1);
    return rays[static_cast<size_t>(y) * w + x].cast<double>();
  };
  for (int y = box.y; y < box.y + box.height; ++y) {
    for (int x = box.x; x < box.x + box.width; ++x) {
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
          sum +=
              supersample == 1 ? center : ShadeRay(r / r.z(), camera_from_board, board, look, &z);
        }
      }
      albedo->at<double>(y, x) = sum / (supersample * supersample);
    }
  }
  if (look.blur_px > 0) cv::GaussianBlur(*albedo, *albedo, cv::Size(), look.blur_px);
}

// 8-bit BGR color image.
inline cv::Mat RenderColor(const RayGrid& grid, const Rigid3& camera_from_board,
                           const BoardSpec& board, const SynthBoardLook& look = {},
                           int supersample = 2, uint64_t seed = 1) {
  const CameraModel& camera = grid.camera;
  cv::Mat albedo, z;
  RenderAlbedo(grid, camera_from_board, board, look, supersample, &albedo, &z);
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
inline cv::Mat RenderIr(const RayGrid& grid, const Rigid3& camera_from_board,
                        const BoardSpec& board, const SynthBoardLook& look = {},
                        int supersample = 3, uint64_t seed = 2) {
  const CameraModel& camera = grid.camera;
  cv::Mat albedo, z;
  RenderAlbedo(grid, camera_from_board, board, look, supersample, &albedo, &z);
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
inline cv::Mat RenderDepth(const RayGrid& grid, const Rigid3& camera_from_board,
                           const BoardSpec& board, double depth_offset_mm,
                           const SynthBoardLook& look = {}, uint64_t seed = 3) {
  const CameraModel& camera = grid.camera;
  const std::vector<Eigen::Vector3f>& rays = grid.rays;
  cv::Mat out(camera.height, camera.width, CV_16UC1);
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x) {
      double z;
      ShadeRay(rays[static_cast<size_t>(y) * out.cols + x].cast<double>(), camera_from_board, board,
               look, &z);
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
  const Rigid3 rot =
      Rigid3::FromAxisAngle(tilt, Eigen::Vector3d::Zero()) *
      Rigid3::FromAxisAngle(Eigen::Vector3d(0, 0, roll_rad), Eigen::Vector3d::Zero());
  Rigid3 out;
  out.rotation = rot.rotation;
  out.translation = center - rot.rotation * half;
  return out;
}

// A synthetic rig seeing a board in `num_views` poses: the simulator's world
// frame (+y up, head at the origin, reference "back" behind it at -z) with
// "left" and "right" 70° to either side, `distance_m` out (0.8 m: the paper's
// rig and the simulator's; `azimuth_deg`: the three sensors' azimuths, 0 =
// behind the head, positive toward +x). The board faces
// azimuths of 15 to 45° in even views, -45 to -15° in odd ones. `recorded` holds
// what a capture would record: exact reference pose, the others' off by ~3°
// and ~5 cm, color_from_depth off by ~0.3° and 2 mm, depth offsets 0.
struct SynthRig {
  CaptureInfo recorded;
  std::vector<Sensor> truth;  // true poses, color_from_depth and depth offsets
  std::vector<Rigid3> world_from_board;
  std::vector<CalibrationView> views;
};

inline SynthRig MakeSynthRig(const BoardSpec& board, int num_views, uint64_t seed = 7,
                             const SynthBoardLook& look = {},
                             const std::array<double, 3>& azimuth_deg = {0.0, 70.0, -70.0},
                             double distance_m = 0.8) {
  SynthRig rig;
  const CameraModel depth_cam = CameraModel::KinectV2Depth();
  const CameraModel color_cam = CameraModel::KinectV2Color();
  const double deg = M_PI / 180.0;
  const char* names[3] = {"back", "left", "right"};
  const double offsets[3] = {-20.0, 15.0, -8.0};
  for (int k = 0; k < 3; ++k) {
    const double a = azimuth_deg[k] * deg;
    const Eigen::Vector3d eye(distance_m * std::sin(a), 0.05 + 0.03 * k, -distance_m * std::cos(a));
    Sensor s;
    s.name = names[k];
    s.depth_camera = depth_cam;
    s.color_camera = color_cam;
    s.world_from_depth =
        Rigid3::CameraLookAt(eye, Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 1, 0)).Inverse();
    s.color_from_depth =
        Rigid3::FromAxisAngle(Eigen::Vector3d(0.002, 0.007, -0.003) * (1 + 0.2 * k),
                              Eigen::Vector3d(-0.052, -0.0005, 0.0009));
    s.depth_offset_mm = offsets[k];
    rig.truth.push_back(s);
    Sensor r = s;
    if (k > 0) {
      r.world_from_depth =
          r.world_from_depth * Rigid3::FromAxisAngle(Eigen::Vector3d(0.03, -0.04, 0.02),
                                                     Eigen::Vector3d(0.03, -0.02, 0.04));
    }
    r.color_from_depth = Rigid3::FromAxisAngle(Eigen::Vector3d(0.004, -0.003, 0.002),
                                               Eigen::Vector3d(0.001, -0.0015, 0.001)) *
                         s.color_from_depth;
    r.depth_offset_mm = 0.0;
    rig.recorded.sensors.push_back(r);
  }
  rig.recorded.capture_id = "synthetic-board";
  rig.recorded.provenance = "synthetic";
  rig.recorded.reference_sensor = "back";
  std::vector<RayGrid> grids;
  grids.emplace_back(depth_cam);
  grids.emplace_back(color_cam);
  const Eigen::Vector3d half((board.cols - 1) * board.square_m / 2,
                             (board.rows - 1) * board.square_m / 2, 0);
  for (int v = 0; v < num_views; ++v) {
    // The board faces a direction between the back and a side sensor.
    const double az = (v % 2 == 0 ? 1 : -1) * (15 + 30 * (0.5 + 0.5 * HashNoise(seed, v, 1))) * deg;
    const double el = 12 * HashNoise(seed, v, 2) * deg;
    const Eigen::Vector3d toward(std::sin(az) * std::cos(el), std::sin(el),
                                 -std::cos(az) * std::cos(el));
    const Eigen::Vector3d z = -toward;
    Eigen::Vector3d y = Eigen::Vector3d(0, -1, 0);
    y = (y - y.dot(z) * z).normalized();
    const Eigen::Vector3d x = y.cross(z);
    Eigen::Matrix3d r;
    r.col(0) = x;
    r.col(1) = y;
    r.col(2) = z;
    const double roll = 15 * HashNoise(seed, v, 3) * deg;
    r = r * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Vector3d centre(0.12 * HashNoise(seed, v, 4), 0.08 * HashNoise(seed, v, 5),
                                 0.12 * HashNoise(seed, v, 6));
    Rigid3 wb;
    wb.rotation = r;
    wb.translation = centre - r * half;
    rig.world_from_board.push_back(wb);
    CalibrationView view;
    view.name = StrCat("view", v);
    for (int k = 0; k < 3; ++k) {
      const Sensor& s = rig.truth[k];
      const Rigid3 depth_from_board = s.world_from_depth.Inverse() * wb;
      SensorFrames f;
      f.ir = RenderIr(grids[0], depth_from_board, board, look, 3, MixNoiseSeed(seed, v, k, 1));
      f.depth_mm = RenderDepth(grids[0], depth_from_board, board, s.depth_offset_mm, look,
                               MixNoiseSeed(seed, v, k, 2));
      f.color = RenderColor(grids[1], s.color_from_depth * depth_from_board, board, look, 2,
                            MixNoiseSeed(seed, v, k, 3));
      view.frames.push_back(f);
    }
    rig.views.push_back(view);
  }
  return rig;
}

}  // namespace hairlab::calib_testing
