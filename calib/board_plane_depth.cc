#include "calib/board_plane_depth.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <utility>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/math.h"

namespace hairlab {
namespace calib_internal {

namespace {

// A depth pixel inside the board: its position, raw depth and the depth of
// the board plane along its ray (mm).
struct BoardDepthPixel {
  int x = 0, y = 0;
  double raw_mm = 0, plane_mm = 0;
};

// The depth pixels inside the quad of the outer inner corners of the board at
// depth_from_board, grown by `extend_squares` squares on every side and then
// shrunk toward its centre by the fraction `shrink`. False when the board is
// behind the camera.
bool BoardDepthPixels(const CameraModel& depth_camera, const cv::Mat& depth_mm,
                      const BoardSpec& board, const Rigid3& depth_from_board, double extend_squares,
                      double shrink, std::vector<BoardDepthPixel>* out) {
  HAIRLAB_CHECK(depth_mm.type() == CV_16UC1 && depth_mm.cols == depth_camera.width &&
                    depth_mm.rows == depth_camera.height,
                "EstimateDepthOffset: expected a ", depth_camera.width, "x", depth_camera.height,
                " CV_16UC1 depth image, got ", depth_mm.cols, "x", depth_mm.rows, " type ",
                depth_mm.type());
  out->clear();
  // The quad of the outer inner corners grown by extend_squares squares on
  // every side, shrunk toward its centre, in the image.
  const double e = extend_squares * board.square_m;
  const double x1 = (board.cols - 1) * board.square_m + e,
               y1 = (board.rows - 1) * board.square_m + e;
  const Eigen::Vector3d quad[4] = {{-e, -e, 0}, {x1, -e, 0}, {x1, y1, 0}, {-e, y1, 0}};
  const Eigen::Vector3d centre = 0.25 * (quad[0] + quad[1] + quad[2] + quad[3]);
  std::vector<cv::Point> poly;
  constexpr int kShift = 4;
  for (int k = 0; k < 4; ++k) {
    // Subdivide the edges so a distorted edge is followed.
    for (int j = 0; j < 8; ++j) {
      const Eigen::Vector3d a = quad[k] + (quad[(k + 1) % 4] - quad[k]) * (j / 8.0);
      const Eigen::Vector3d q = depth_from_board * (centre + (1 - shrink) * (a - centre));
      if (!(q.z() > 0.05)) return false;
      const Eigen::Vector2d px = depth_camera.Project(q);
      if (!px.allFinite()) return false;
      poly.emplace_back(static_cast<int>(std::lround(px.x() * (1 << kShift))),
                        static_cast<int>(std::lround(px.y() * (1 << kShift))));
    }
  }
  cv::Mat mask(depth_mm.size(), CV_8UC1, cv::Scalar(0));
  cv::fillPoly(mask, std::vector<std::vector<cv::Point>>{poly}, cv::Scalar(255), cv::LINE_8,
               kShift);
  const Eigen::Vector3d normal = depth_from_board.rotation.col(2);
  const double dist = normal.dot(depth_from_board.translation);
  for (int y = 0; y < mask.rows; ++y) {
    const uint8_t* m = mask.ptr<uint8_t>(y);
    const uint16_t* d = depth_mm.ptr<uint16_t>(y);
    for (int x = 0; x < mask.cols; ++x) {
      if (m[x] == 0 || d[x] == 0) continue;
      const Eigen::Vector3d ray = depth_camera.PixelToRay(Eigen::Vector2d(x, y));
      const double nr = normal.dot(ray);
      if (std::abs(nr) < 1e-9) continue;
      const double z = dist / nr;
      if (!(z > 0)) continue;
      out->push_back({x, y, static_cast<double>(d[x]), z * 1000.0});
    }
  }
  return true;
}

double MadSigma(const std::vector<double>& v, double centre) {
  std::vector<double> dev;
  dev.reserve(v.size());
  for (double x : v) dev.push_back(std::abs(x - centre));
  return 1.4826 * Median(dev);
}

}  // namespace

PlaneSamples CollectPlaneSamples(const CameraModel& depth_camera, const SensorFrames& frames,
                                 const BoardSpec& board, const Rigid3& depth_from_board,
                                 const CalibrationOptions& options, int view, int sensor) {
  PlaneSamples ps;
  ps.view = view;
  ps.sensor = sensor;
  std::vector<BoardDepthPixel> pixels;
  if (frames.depth_mm.empty() ||
      !BoardDepthPixels(depth_camera, frames.depth_mm, board, depth_from_board,
                        options.depth_roi_extend_squares, options.depth_roi_shrink, &pixels) ||
      pixels.empty())
    return ps;
  std::vector<double> diff;
  for (const BoardDepthPixel& p : pixels) diff.push_back(p.plane_mm - p.raw_mm);
  const double first = Median(diff);
  std::vector<BoardDepthPixel> kept;
  std::vector<double> kept_diff;
  for (size_t i = 0; i < pixels.size(); ++i) {
    if (std::abs(diff[i] - first) <= options.max_plane_distance_mm) {
      kept.push_back(pixels[i]);
      kept_diff.push_back(diff[i]);
    }
  }
  if (static_cast<int>(kept.size()) < options.min_depth_samples) return ps;
  const double centre = Median(kept_diff);
  // Noise per IR-amplitude half (one group without an IR image).
  const bool has_ir = !frames.ir.empty() && frames.ir.type() == CV_16UC1 &&
                      frames.ir.size() == frames.depth_mm.size();
  std::vector<uint8_t> bright(kept.size(), 0);
  if (has_ir) {
    std::vector<double> amp;
    for (const BoardDepthPixel& p : kept) amp.push_back(frames.ir.at<uint16_t>(p.y, p.x));
    const double median_amp = Median(amp);
    for (size_t i = 0; i < kept.size(); ++i) bright[i] = amp[i] > median_amp ? 1 : 0;
  }
  double sigma[2];
  for (int g = 0; g < 2; ++g) {
    std::vector<double> v;
    for (size_t i = 0; i < kept.size(); ++i)
      if (bright[i] == g || !has_ir) v.push_back(kept_diff[i]);
    sigma[g] = v.size() >= 10 ? std::max(0.1, MadSigma(v, centre)) : 0.0;
  }
  if (!has_ir) sigma[1] = sigma[0];
  if (!(sigma[0] > 0) || !(sigma[1] > 0)) return ps;
  ps.sigma_dark_mm = sigma[0];
  ps.sigma_bright_mm = sigma[1];
  // Drop beyond max sigma; fit a + b x + c y to the normalised residuals.
  std::vector<size_t> inl;
  for (size_t i = 0; i < kept.size(); ++i)
    if (std::abs(kept_diff[i] - centre) <= options.depth_plane_max_sigma * sigma[bright[i]])
      inl.push_back(i);
  if (static_cast<int>(inl.size()) < options.min_depth_samples) return ps;
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  double sq = 0;
  for (size_t i : inl) {
    const Eigen::Vector3d a(1.0, kept[i].x, kept[i].y);
    const double u = (kept_diff[i] - centre) / sigma[bright[i]];
    ata += a * a.transpose();
    atb += a * u;
    sq += (kept_diff[i] - centre) * (kept_diff[i] - centre);
  }
  const Eigen::Vector3d coef = ata.ldlt().solve(atb);
  std::map<std::pair<int, int>, std::pair<double, int>> blocks;
  for (size_t i : inl) {
    const double u = (kept_diff[i] - centre) / sigma[bright[i]] -
                     coef.dot(Eigen::Vector3d(1.0, kept[i].x, kept[i].y));
    auto& b = blocks[{kept[i].x / 4, kept[i].y / 4}];
    b.first += u;
    b.second += 1;
  }
  double chi = 0;
  int nb = 0;
  for (const auto& [key, b] : blocks) {
    if (b.second < 12) continue;
    chi += b.first * b.first / b.second;  // n * mean^2: 1 on average for white noise
    ++nb;
  }
  ps.correlation = nb >= 10 ? std::max(1.0, chi / nb) : 1.0;
  ps.sigma_mm = std::sqrt(sq / inl.size());
  const int stride = options.depth_plane_stride;
  const Eigen::Vector3d n0 = depth_from_board.rotation.col(2);
  std::vector<Eigen::Vector3d> a, b;
  std::vector<double> w2;
  for (size_t i : inl) {
    if (kept[i].x % stride != 0 || kept[i].y % stride != 0) continue;
    const Eigen::Vector3d ray = depth_camera.PixelToRay(Eigen::Vector2d(kept[i].x, kept[i].y));
    const double c = n0.dot(ray);
    if (std::abs(c) < 0.05) continue;  // grazing (the pixel's plane depth is ill-defined)
    const double w = 1.0 / (sigma[bright[i]] * c);
    a.push_back(kept[i].raw_mm * ray);
    b.push_back(ray);
    w2.push_back(w * w);
  }
  if (static_cast<int>(a.size()) * stride * stride < options.min_depth_samples) return ps;
  double sw = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    ps.a_mean += w2[i] * a[i];
    ps.b_mean += w2[i] * b[i];
    sw += w2[i];
  }
  ps.a_mean /= sw;
  ps.b_mean /= sw;
  for (size_t i = 0; i < a.size(); ++i) {
    Eigen::Matrix<double, 7, 1> q;
    q << 1.0, -(a[i] - ps.a_mean), -(b[i] - ps.b_mean);
    ps.moments.selfadjointView<Eigen::Lower>().rankUpdate(q, w2[i]);
  }
  const Eigen::Matrix<double, 7, 7> full = ps.moments.selfadjointView<Eigen::Lower>();
  ps.moments = full;
  ps.samples = static_cast<int>(a.size());
  ps.weight = options.depth_plane_weight * stride * stride / ps.correlation;
  return ps;
}

}  // namespace calib_internal

using calib_internal::BoardDepthPixel;
using calib_internal::BoardDepthPixels;
using calib_internal::PlaneSamples;

DepthOffsetEstimate EstimateDepthOffset(const CameraModel& depth_camera, const cv::Mat& depth_mm,
                                        const BoardSpec& board, const Rigid3& depth_from_board,
                                        const CalibrationOptions& options) {
  DepthOffsetEstimate out;
  std::vector<BoardDepthPixel> pixels;
  if (!BoardDepthPixels(depth_camera, depth_mm, board, depth_from_board,
                        options.depth_roi_extend_squares, options.depth_roi_shrink, &pixels))
    return out;
  std::vector<double> diff;
  diff.reserve(pixels.size());
  for (const BoardDepthPixel& p : pixels) diff.push_back(p.plane_mm - p.raw_mm);
  if (diff.empty()) return out;
  const double first = Median(diff);
  std::vector<double> kept;
  for (double v : diff)
    if (std::abs(v - first) <= options.max_plane_distance_mm) kept.push_back(v);
  out.samples = static_cast<int>(kept.size());
  if (out.samples < options.min_depth_samples) return out;
  out.offset_mm = Median(kept);
  std::vector<double> dev;
  for (double v : kept) dev.push_back(std::abs(v - out.offset_mm));
  out.mad_mm = Median(dev);
  out.ok = true;
  return out;
}

BoardDepthNoise MeasureBoardDepthNoise(const CameraModel& depth_camera, const cv::Mat& depth_mm,
                                       const cv::Mat& ir, const BoardSpec& board,
                                       const Rigid3& depth_from_board,
                                       const CalibrationOptions& options) {
  SensorFrames frames;
  frames.depth_mm = depth_mm;
  frames.ir = ir;
  const PlaneSamples ps =
      calib_internal::CollectPlaneSamples(depth_camera, frames, board, depth_from_board,
                                          options, 0, 0);
  BoardDepthNoise out;
  out.ok = ps.samples > 0;
  out.samples = ps.samples;
  out.sigma_dark_mm = ps.sigma_dark_mm;
  out.sigma_bright_mm = ps.sigma_bright_mm;
  out.correlation = ps.correlation;
  return out;
}

}  // namespace hairlab
