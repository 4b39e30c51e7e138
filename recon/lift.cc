#include "recon/lift.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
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
  CheckRange("smooth_window", smooth_window, 1, 101);
  HAIRLAB_CHECK(smooth_window % 2 == 1, "smooth_window must be odd, got ", smooth_window);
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

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace

Strands3D LiftStrands(const Sensor& sensor, int sensor_index, const SensorCloud& cloud,
                      const Strands2D& strands2d, const Eigen::Vector3f& up,
                      const LiftOptions& options, LiftSummary* summary) {
  LiftSummary local;
  LiftSummary& sum = summary ? *summary : local;
  sum.stage.enabled = options.enabled;
  StageTimer timer(&sum.stage);
  Strands3D out;
  if (!options.enabled) return out;
  const cv::Mat& cd = cloud.color_depth;
  const Rigid3 world_from_color = sensor.world_from_color();
  const int r = options.search_radius_px;
  for (size_t si = 0; si < strands2d.strands.size(); ++si) {
    ++sum.strands_in;
    const std::vector<Eigen::Vector2d> px = SamplePolyline(strands2d.strands[si].polyline,
                                                           options.sample_step_px);
    std::vector<double> z(px.size(), 0.0);
    for (size_t k = 0; k < px.size(); ++k) {
      ++sum.samples;
      double zk = SampleColorDepth(cd, px[k]);
      if (zk <= 0 && r > 0) {
        // Nearest mapped pixel in the window.
        const int cx = static_cast<int>(std::lround(px[k].x())), cy = static_cast<int>(std::lround(px[k].y()));
        int best = r * r + 1;
        for (int dy = -r; dy <= r; ++dy)
          for (int dx = -r; dx <= r; ++dx) {
            const int x = cx + dx, y = cy + dy;
            if (dx * dx + dy * dy >= best || x < 0 || y < 0 || x >= cd.cols || y >= cd.rows) continue;
            const float zz = cd.at<float>(y, x);
            if (zz > 0) {
              best = dx * dx + dy * dy;
              zk = zz;
            }
          }
        if (zk > 0) ++sum.holes_filled;
      }
      if (zk <= 0) ++sum.unmapped;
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
      if (std::abs(z[k] - Median(win)) <= options.max_depth_deviation_m) keep[k] = 1;
      else ++sum.outliers;
    }
    // Split into runs at depth jumps and gaps, smooth depth per run, unproject.
    std::vector<std::vector<size_t>> runs;
    std::vector<size_t> run;
    for (size_t k = 0; k < px.size(); ++k) {
      if (!keep[k]) continue;
      if (!run.empty() && std::abs(z[k] - z[run.back()]) > options.max_jump_m) {
        runs.push_back(run);
        run.clear();
        ++sum.splits;
      }
      run.push_back(k);
    }
    if (!run.empty()) runs.push_back(run);
    const int sw = options.smooth_window / 2;
    for (const auto& rr : runs) {
      if (static_cast<int>(rr.size()) < options.min_points) continue;
      Strand3D s;
      s.sensor = sensor_index;
      s.source_strand = static_cast<int>(si);
      for (size_t k = 0; k < rr.size(); ++k) {
        // Shrinking symmetric window at the ends keeps the ends unbiased.
        const int h = std::min<int>({sw, static_cast<int>(k), static_cast<int>(rr.size() - 1 - k)});
        double zs = 0;
        for (int j = -h; j <= h; ++j) zs += z[rr[k + j]];
        zs /= (2 * h + 1);
        const Eigen::Vector3d pc = sensor.color_camera.Unproject(px[rr[k]], zs);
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
  sum.stage.Count("strands_in", sum.strands_in);
  sum.stage.Count("strands_out", sum.strands_out);
  sum.stage.Count("samples", sum.samples);
  sum.stage.Count("holes_filled", sum.holes_filled);
  sum.stage.Count("unmapped", sum.unmapped);
  sum.stage.Count("outliers", sum.outliers);
  sum.stage.Count("splits", sum.splits);
  return out;
}

}  // namespace hairlab
