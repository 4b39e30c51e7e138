#include "recon/lift.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/math.h"
#include "core/options.h"

namespace hairlab {

HairModel ToHairModel(const Strands3D& strands) {
  HairModel hair;
  for (const Strand3D& s : strands)
    if (s.points.size() >= 2) hair.AddStrand(s.points);
  return hair;
}

void LiftOptions::Check() const {
  CheckRange("sample_step_px", sample_step_px, 0.1, 100.0);
  CheckRange("search_radius_px", search_radius_px, 0, 50);
  CheckRange("median_window", median_window, 1, 101);
  CheckPositive("max_depth_deviation_m", max_depth_deviation_m);
  CheckPositive("max_jump_m", max_jump_m);
  CheckRange("max_gap_samples", max_gap_samples, 1, 100000);
  CheckRange("smooth_xy_px", smooth_xy_px, 0.0, 100.0);
  CheckRange("smooth_window", smooth_window, 1, 101);
  CheckPositive("component_jump_m", component_jump_m);
  CheckRange("min_component_share", min_component_share, 0.0, 1.0);
  HAIRLAB_CHECK(smooth_window % 2 == 1, "smooth_window must be odd, got ", smooth_window);
  CheckRange("max_fit_rms_m", max_fit_rms_m, 0.0, 1.0);
  CheckRange("fit_rms_scale", fit_rms_scale, 0.0, 100.0);
  CheckRange("fit_radius_px", fit_radius_px, 1, 16);
  CheckRange("robust_window", robust_window, 0, 1001);
  CheckPositive("robust_max_deviation_m", robust_max_deviation_m);
  CheckPositive("robust_min_sigma_m", robust_min_sigma_m);
  CheckRange("max_ir_ratio", max_ir_ratio, 0.0, 1000.0);
  CheckRange("min_points", min_points, 2, 100000);
  CheckRange("min_length_m", min_length_m, 0.0, 10.0);
}

Eigen::Vector3f EstimateUp(const std::vector<Sensor>& sensors) {
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  for (const Sensor& s : sensors) up += s.world_from_depth.rotation * Eigen::Vector3d(0, -1, 0);
  if (up.norm() < 1e-9) return Eigen::Vector3f(0, 1, 0);
  return up.normalized().cast<float>();
}

namespace {

// Samples a polyline every `step` (arc length), keeping both ends.
std::vector<Eigen::Vector2d> SamplePolyline(const std::vector<Eigen::Vector2f>& poly, double step) {
  std::vector<Eigen::Vector2d> out;
  if (poly.empty()) return out;
  out.push_back(poly[0].cast<double>());
  double carry = 0;
  for (size_t i = 1; i < poly.size(); ++i) {
    const Eigen::Vector2d a = poly[i - 1].cast<double>(), b = poly[i].cast<double>();
    const double len = (b - a).norm();
    double s = step - carry;
    while (s <= len) {
      out.push_back(a + (b - a) * (s / len));
      s += step;
    }
    carry = len - (s - step);
  }
  if ((out.back() - poly.back().cast<double>()).norm() > 0.25 * step)
    out.push_back(poly.back().cast<double>());
  return out;
}

// Gaussian smoothing of positions along the samples (sigma in samples); the
// window shrinks symmetrically at the ends, so the end points stay put.
std::vector<Eigen::Vector2d> SmoothPositions(const std::vector<Eigen::Vector2d>& p, double sigma) {
  if (sigma <= 0 || p.size() < 3) return p;
  const int half = static_cast<int>(std::ceil(3 * sigma));
  std::vector<double> w(half + 1);
  for (int j = 0; j <= half; ++j) w[j] = std::exp(-0.5 * j * j / (sigma * sigma));
  const int n = static_cast<int>(p.size());
  std::vector<Eigen::Vector2d> out(p.size());
  for (int k = 0; k < n; ++k) {
    const int h = std::min({half, k, n - 1 - k});
    Eigen::Vector2d acc = w[0] * p[k];
    double ws = w[0];
    for (int j = 1; j <= h; ++j) {
      acc += w[j] * (p[k - j] + p[k + j]);
      ws += 2 * w[j];
    }
    out[k] = acc / ws;
  }
  return out;
}

// Local straight-line fit of z over a window of `window` consecutive entries
// (by sample index), shifted inward at the ends so it keeps its size.
std::vector<double> LineFitSmooth(const std::vector<double>& z, const std::vector<size_t>& idx,
                                  int window) {
  const int n = static_cast<int>(idx.size());
  std::vector<double> out(n);
  if (window <= 1 || n < 3) {
    for (int k = 0; k < n; ++k) out[k] = z[idx[k]];
    return out;
  }
  const int w = std::min(window, n);
  for (int k = 0; k < n; ++k) {
    int b = std::clamp(k - w / 2, 0, n - w);
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (int j = b; j < b + w; ++j) {
      const double x = static_cast<double>(idx[j]) - static_cast<double>(idx[k]), y = z[idx[j]];
      sx += x, sy += y, sxx += x * x, sxy += x * y;
    }
    const double det = w * sxx - sx * sx;
    // Value of the fitted line at x = 0 (the sample itself).
    out[k] = det > 1e-12 ? (sy * sxx - sx * sxy) / det : sy / w;
  }
  return out;
}

// Residual of z[idx[k]] from a robust line fit of z over the entries of idx
// within half_window (by sample index) of it, for every k (LiftOptions
// robust_*).
std::vector<double> RobustLineResiduals(const std::vector<double>& z, const std::vector<size_t>& idx,
                                        int half_window, double min_sigma) {
  const int n = static_cast<int>(idx.size());
  std::vector<double> res(n, 0.0);
  std::vector<double> xs, ys, r;
  std::vector<uint8_t> in;
  int b = 0, e = 0;  // window [b, e) in idx
  for (int k = 0; k < n; ++k) {
    const int64_t c = static_cast<int64_t>(idx[k]);
    while (static_cast<int64_t>(idx[b]) < c - half_window) ++b;
    while (e < n && static_cast<int64_t>(idx[e]) <= c + half_window) ++e;
    const int m = e - b;
    xs.resize(m), ys.resize(m), r.resize(m), in.assign(m, 1);
    for (int j = 0; j < m; ++j) xs[j] = static_cast<double>(idx[b + j]) - c, ys[j] = z[idx[b + j]];
    double a0 = ys[k - b], a1 = 0;
    for (int round = 0; round < 3; ++round) {
      double sw = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
      for (int j = 0; j < m; ++j)
        if (in[j]) sw += 1, sx += xs[j], sy += ys[j], sxx += xs[j] * xs[j], sxy += xs[j] * ys[j];
      if (sw < 2) break;
      const double det = sw * sxx - sx * sx;
      if (det > 1e-12) {
        a0 = (sy * sxx - sx * sxy) / det;
        a1 = (sw * sxy - sx * sy) / det;
      } else {
        a0 = sy / sw, a1 = 0;
      }
      std::vector<double> absr;
      for (int j = 0; j < m; ++j) {
        r[j] = ys[j] - (a0 + a1 * xs[j]);
        if (in[j]) absr.push_back(std::abs(r[j]));
      }
      std::nth_element(absr.begin(), absr.begin() + absr.size() / 2, absr.end());
      const double sigma = std::max(min_sigma, 1.4826 * absr[absr.size() / 2]);
      for (int j = 0; j < m; ++j) in[j] = std::abs(r[j]) <= 2.5 * sigma;
    }
    res[k] = z[idx[k]] - a0;  // the line at x = 0 is the sample itself
  }
  return res;
}

}  // namespace

cv::Mat HairSurfaceDepth(const cv::Mat& color_depth, const cv::Mat& hair_mask,
                         const LiftOptions& options, int64_t* dropped) {
  HAIRLAB_CHECK(color_depth.type() == CV_32FC1, "HairSurfaceDepth: color_depth must be CV_32FC1");
  HAIRLAB_CHECK(hair_mask.type() == CV_8UC1 && hair_mask.size() == color_depth.size(),
                "HairSurfaceDepth: hair mask must be CV_8UC1 of the color size ", color_depth.cols,
                "x", color_depth.rows, ", got ", hair_mask.cols, "x", hair_mask.rows);
  cv::Mat out(color_depth.size(), CV_32FC1, cv::Scalar(0));
  // Only the mask's bounding box is labelled (the hair is a small part of the image).
  const cv::Rect box = cv::boundingRect(hair_mask);
  const int w = box.width, h = box.height;
  const cv::Mat cd = color_depth(box), mask = hair_mask(box);
  std::vector<int> label(static_cast<size_t>(w) * h, -1);
  std::vector<int64_t> sizes;
  std::vector<int> stack;
  const float jump = static_cast<float>(options.component_jump_m);
  auto valid = [&](int x, int y) { return mask.at<uint8_t>(y, x) != 0 && cd.at<float>(y, x) > 0; };
  for (int y0 = 0; y0 < h; ++y0)
    for (int x0 = 0; x0 < w; ++x0) {
      if (label[y0 * w + x0] >= 0 || !valid(x0, y0)) continue;
      const int id = static_cast<int>(sizes.size());
      sizes.push_back(0);
      label[y0 * w + x0] = id;
      stack.push_back(y0 * w + x0);
      while (!stack.empty()) {
        const int q = stack.back();
        stack.pop_back();
        ++sizes[id];
        const int x = q % w, y = q / w;
        const float z = cd.at<float>(y, x);
        const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
        for (int k = 0; k < 4; ++k) {
          if (nx[k] < 0 || ny[k] < 0 || nx[k] >= w || ny[k] >= h) continue;
          const int r = ny[k] * w + nx[k];
          if (label[r] >= 0 || !valid(nx[k], ny[k])) continue;
          if (std::abs(cd.at<float>(ny[k], nx[k]) - z) > jump) continue;
          label[r] = id;
          stack.push_back(r);
        }
      }
    }
  const int64_t largest = sizes.empty() ? 0 : *std::max_element(sizes.begin(), sizes.end());
  const double min_size = options.min_component_share * static_cast<double>(largest);
  int64_t drop = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int l = label[y * w + x];
      if (l < 0) continue;
      if (static_cast<double>(sizes[l]) >= min_size)
        out.at<float>(y + box.y, x + box.x) = cd.at<float>(y, x);
      else
        ++drop;
    }
  if (dropped) *dropped = drop;
  return out;
}

Strands3D LiftStrands(const LiftInputs& inputs, const LiftOptions& options, LiftSummary* summary) {
  const Sensor& sensor = inputs.sensor;
  const int sensor_index = inputs.sensor_index;
  const SensorCloud& cloud = inputs.cloud;
  const Strands2D& strands2d = inputs.strands;
  const Eigen::Vector3f& up = inputs.up;
  const cv::Mat& hair_mask = inputs.hair_mask;
  LiftSummary local;
  LiftSummary& sum = summary ? *summary : local;
  sum.enabled = options.enabled;
  StageTimer timer(&sum);
  Strands3D out;
  if (!options.enabled) return out;
  cv::Mat surface;
  if (!hair_mask.empty() && options.surface_components)
    surface = HairSurfaceDepth(cloud.color_depth, hair_mask, options, &sum.off_hair_pixels);
  const cv::Mat& cd = surface.empty() ? cloud.color_depth : surface;
  const Rigid3 world_from_color = sensor.world_from_color();
  const int r = options.search_radius_px;
  // Mixed depth: the window fit of every depth pixel, the threshold from the
  // hair's own (depth pixels that the hair mask's color pixels map to).
  const bool mixed_test = options.fit_rms_scale > 0 || options.max_fit_rms_m > 0;
  cv::Mat fit_rms;
  const Rigid3 depth_from_color = sensor.color_from_depth.Inverse();
  // The depth pixel a color pixel's lifted point falls on; false outside.
  auto depth_pixel = [&](const Eigen::Vector2d& color_px, double z, int* dx, int* dy) {
    const Eigen::Vector3d pd = depth_from_color * sensor.color_camera.Unproject(color_px, z);
    if (pd.z() <= 1e-3) return false;
    const Eigen::Vector2d q = sensor.depth_camera.Project(pd);
    if (!sensor.depth_camera.Contains(q)) return false;
    *dx = static_cast<int>(std::lround(q.x())), *dy = static_cast<int>(std::lround(q.y()));
    return *dx >= 0 && *dy >= 0 && *dx < cloud.points_depth.cols && *dy < cloud.points_depth.rows;
  };
  const bool ir_test = options.max_ir_ratio > 0 && !cloud.ir_reflectance.empty();
  // The hair's depth pixels: those the mapped color pixels of the mask (every
  // mapped pixel without one) fall on, every other color pixel.
  cv::Mat where;
  if ((mixed_test && options.fit_rms_scale > 0) || ir_test) {
    where = cv::Mat(cloud.points_depth.size(), CV_8UC1, cv::Scalar(0));
    for (int y = 0; y < cd.rows; y += 2)
      for (int x = 0; x < cd.cols; x += 2) {
        const float zz = cd.at<float>(y, x);
        if (zz <= 0 || (!hair_mask.empty() && !hair_mask.at<uint8_t>(y, x))) continue;
        const Eigen::Vector3d pd =
            depth_from_color * sensor.color_camera.Unproject(Eigen::Vector2d(x, y), zz);
        if (pd.z() <= 1e-3) continue;
        const Eigen::Vector2d q = sensor.depth_camera.Project(pd);
        const int qx = static_cast<int>(std::lround(q.x())), qy = static_cast<int>(std::lround(q.y()));
        if (qx >= 0 && qy >= 0 && qx < where.cols && qy < where.rows) where.at<uint8_t>(qy, qx) = 1;
      }
  }
  double fit_threshold = options.max_fit_rms_m;
  if (mixed_test) {
    fit_rms = WindowPlaneFitRms(cloud.points_depth, options.fit_radius_px);
    if (options.fit_rms_scale > 0)
      fit_threshold = options.fit_rms_scale * MedianFitRms(fit_rms, where);
  }
  sum.fit_threshold_mm = (mixed_test ? fit_threshold : 0.0) * 1e3;
  double ir_threshold = 0;
  if (ir_test) {
    std::vector<float> v;
    for (int y = 0; y < where.rows; ++y)
      for (int x = 0; x < where.cols; ++x) {
        const float a = cloud.ir_reflectance.at<float>(y, x);
        if (where.at<uint8_t>(y, x) && a > 0) v.push_back(a);
      }
    if (!v.empty()) {
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      ir_threshold = options.max_ir_ratio * v[v.size() / 2];
    }
  }
  sum.ir_threshold = ir_threshold;
  for (size_t si = 0; si < strands2d.strands.size(); ++si) {
    ++sum.strands_in;
    const std::vector<Eigen::Vector2d> px =
        SmoothPositions(SamplePolyline(strands2d.strands[si].polyline, options.sample_step_px),
                        options.smooth_xy_px / options.sample_step_px);
    std::vector<double> z(px.size(), 0.0);
    for (size_t k = 0; k < px.size(); ++k) {
      ++sum.samples;
      double zk = SampleColorDepth(cd, px[k]);
      if (zk <= 0 && r > 0) {
        // Nearest mapped pixel in the window.
        const int cx = static_cast<int>(std::lround(px[k].x())),
                  cy = static_cast<int>(std::lround(px[k].y()));
        int best = r * r + 1;
        for (int dy = -r; dy <= r; ++dy)
          for (int dx = -r; dx <= r; ++dx) {
            const int x = cx + dx, y = cy + dy;
            if (dx * dx + dy * dy >= best || x < 0 || y < 0 || x >= cd.cols || y >= cd.rows)
              continue;
            const float zz = cd.at<float>(y, x);
            if (zz > 0) {
              best = dx * dx + dy * dy;
              zk = zz;
            }
          }
        if (zk > 0) ++sum.holes_filled;
      }
      if (zk <= 0) ++sum.unmapped;
      int dx = 0, dy = 0;
      const bool on_depth = zk > 0 && (mixed_test || ir_threshold > 0) &&
                            depth_pixel(px[k], zk, &dx, &dy);
      if (zk > 0 && mixed_test) {
        const double rms = on_depth ? fit_rms.at<double>(dy, dx) : 0.0;
        if (!(rms <= fit_threshold)) {  // NaN: the window has under 4 points
          ++sum.mixed_depth;
          zk = 0;
        }
      }
      if (zk > 0 && ir_threshold > 0 && on_depth &&
          cloud.ir_reflectance.at<float>(dy, dx) > ir_threshold) {
        ++sum.bright;
        zk = 0;
      }
      z[k] = zk;
    }
    // Outliers against the running median of the mapped neighbours.
    const int hw = options.median_window / 2;
    std::vector<uint8_t> keep(px.size(), 0);
    for (size_t k = 0; k < px.size(); ++k) {
      if (z[k] <= 0) continue;
      std::vector<double> win;
      for (int j = -hw; j <= hw; ++j) {
        const int64_t q = static_cast<int64_t>(k) + j;
        if (q >= 0 && q < static_cast<int64_t>(px.size()) && z[q] > 0) win.push_back(z[q]);
      }
      if (std::abs(z[k] - MedianHigh(win)) <= options.max_depth_deviation_m)
        keep[k] = 1;
      else
        ++sum.outliers;
    }
    if (options.robust_window > 0) {
      std::vector<size_t> kept;
      for (size_t k = 0; k < px.size(); ++k)
        if (keep[k]) kept.push_back(k);
      if (kept.size() >= 3) {
        const std::vector<double> res = RobustLineResiduals(z, kept, options.robust_window / 2,
                                                            options.robust_min_sigma_m);
        for (size_t j = 0; j < kept.size(); ++j)
          if (std::abs(res[j]) > options.robust_max_deviation_m) {
            keep[kept[j]] = 0;
            ++sum.robust_outliers;
          }
      }
    }
    // Split into runs at depth jumps and gaps, smooth depth per run, unproject.
    std::vector<std::vector<size_t>> runs;
    std::vector<size_t> run;
    for (size_t k = 0; k < px.size(); ++k) {
      if (!keep[k]) continue;
      if (!run.empty() && (std::abs(z[k] - z[run.back()]) > options.max_jump_m ||
                           static_cast<int>(k - run.back()) > options.max_gap_samples)) {
        runs.push_back(run);
        run.clear();
        ++sum.splits;
      }
      run.push_back(k);
    }
    if (!run.empty()) runs.push_back(run);
    for (const auto& rr : runs) {
      if (static_cast<int>(rr.size()) < options.min_points) continue;
      Strand3D s;
      s.sensor = sensor_index;
      s.source_strand = static_cast<int>(si);
      const std::vector<double> zs = LineFitSmooth(z, rr, options.smooth_window);
      for (size_t k = 0; k < rr.size(); ++k) {
        const Eigen::Vector3d pc = sensor.color_camera.Unproject(px[rr[k]], zs[k]);
        s.points.push_back((world_from_color * pc).cast<float>());
      }
      double len = 0;
      for (size_t k = 1; k < s.points.size(); ++k) len += (s.points[k] - s.points[k - 1]).norm();
      if (len < options.min_length_m) continue;
      if (options.orient_roots_up && s.points.back().dot(up) > s.points.front().dot(up))
        std::reverse(s.points.begin(), s.points.end());
      out.push_back(std::move(s));
    }
  }
  sum.strands_out = static_cast<int64_t>(out.size());
  return out;
}

}  // namespace hairlab
