#include "calib/observation.h"

#include <algorithm>
#include <cmath>

namespace hairlab::calib_internal {

void ReprojectionError(const std::vector<Eigen::Vector2d>& predicted,
                       const std::vector<Eigen::Vector2d>& seen, double* rms, double* max) {
  double sum = 0, worst = 0;
  for (size_t i = 0; i < seen.size(); ++i) {
    const double e = (predicted[i] - seen[i]).norm();
    const double ee = std::isfinite(e) ? e : 1e6;
    sum += ee * ee;
    worst = std::max(worst, ee);
  }
  *rms = std::sqrt(sum / std::max<size_t>(1, seen.size()));
  *max = worst;
}

namespace {

// Sum of squared corner residuals and corner count.
struct SquareSum {
  double sq = 0;
  int n = 0;
  void Add(const Observation& o) {
    sq += o.rms_px * o.rms_px * o.corners.size();
    n += static_cast<int>(o.corners.size());
  }
  double Rms() const { return n > 0 ? std::sqrt(sq / n) : 0.0; }
};

}  // namespace

PooledCornerRms PoolCornerRms(const std::vector<Observation>& obs, int num_sensors) {
  SquareSum all;
  std::vector<SquareSum> ir(num_sensors), color(num_sensors);
  PooledCornerRms out;
  out.ir_views.assign(num_sensors, 0);
  out.color_views.assign(num_sensors, 0);
  for (const Observation& o : obs) {
    if (!o.used) continue;
    all.Add(o);
    if (o.cam == kIr) {
      ir[o.sensor].Add(o);
      out.ir_views[o.sensor]++;
    } else {
      color[o.sensor].Add(o);
      out.color_views[o.sensor]++;
    }
    out.used++;
  }
  out.all_px = all.Rms();
  for (int s = 0; s < num_sensors; ++s) {
    out.ir_px.push_back(ir[s].Rms());
    out.color_px.push_back(color[s].Rms());
  }
  return out;
}

}  // namespace hairlab::calib_internal
