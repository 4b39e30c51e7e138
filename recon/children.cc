#include "recon/children.h"

#include <cmath>
#include <memory>
#include <unordered_map>

#include "core/error.h"
#include "core/options.h"
#include "core/parallel.h"
#include "core/rng.h"

namespace hairlab {

void ChildOptions::Check() const {
  CheckRange("count_per_guide", count_per_guide, 0, 10000);
  CheckRange("spread_m", spread_m, 0.0, 1.0);
  CheckRange("clumping", clumping, 0.0, 1.0);
  CheckRange("noise_m", noise_m, 0.0, 0.1);
  CheckRange("volume_tolerance_m", volume_tolerance_m, 0.0, 1.0);
  CheckPositive("voxel_m", voxel_m);
}

namespace {

uint64_t VoxelKey(int x, int y, int z) {
  return (static_cast<uint64_t>(x & 0x1FFFFF) << 42) | (static_cast<uint64_t>(y & 0x1FFFFF) << 21) |
         static_cast<uint64_t>(z & 0x1FFFFF);
}

}  // namespace

struct HairVolume::Impl {
  double inv = 1;
  int reach = 1;  // voxels searched around a query for the tolerance
  struct Cell {
    Eigen::Vector3d color_sum = Eigen::Vector3d::Zero();
    int colored = 0;
  };
  std::unordered_map<uint64_t, Cell> cells;
  Eigen::Vector3i Of(const Eigen::Vector3f& p) const {
    return Eigen::Vector3i(static_cast<int>(std::floor(p.x() * inv)),
                           static_cast<int>(std::floor(p.y() * inv)),
                           static_cast<int>(std::floor(p.z() * inv)));
  }
};

HairVolume::HairVolume(const std::vector<Eigen::Vector3f>& points,
                       const std::vector<Eigen::Vector3f>& colors,
                       const std::vector<uint8_t>& colored, double voxel_m, double tolerance_m)
    : impl_(std::make_shared<Impl>()) {
  impl_->inv = 1.0 / voxel_m;
  impl_->reach = static_cast<int>(std::ceil(tolerance_m / voxel_m));
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3i c = impl_->Of(points[i]);
    Impl::Cell& cell = impl_->cells[VoxelKey(c.x(), c.y(), c.z())];
    if (i < colored.size() && colored[i] && i < colors.size()) {
      cell.color_sum += colors[i].cast<double>();
      ++cell.colored;
    }
  }
}

bool HairVolume::Inside(const Eigen::Vector3f& p) const {
  const Eigen::Vector3i c = impl_->Of(p);
  const int r = impl_->reach;
  for (int dz = -r; dz <= r; ++dz)
    for (int dy = -r; dy <= r; ++dy)
      for (int dx = -r; dx <= r; ++dx)
        if (impl_->cells.count(VoxelKey(c.x() + dx, c.y() + dy, c.z() + dz))) return true;
  return false;
}

bool HairVolume::Color(const Eigen::Vector3f& p, Eigen::Vector3f* rgb) const {
  const Eigen::Vector3i c = impl_->Of(p);
  Eigen::Vector3d s = Eigen::Vector3d::Zero();
  int n = 0;
  for (int reach = 0; reach <= 1 && n == 0; ++reach)
    for (int dz = -reach; dz <= reach; ++dz)
      for (int dy = -reach; dy <= reach; ++dy)
        for (int dx = -reach; dx <= reach; ++dx) {
          auto it = impl_->cells.find(VoxelKey(c.x() + dx, c.y() + dy, c.z() + dz));
          if (it == impl_->cells.end()) continue;
          s += it->second.color_sum;
          n += it->second.colored;
        }
  if (n == 0) return false;
  *rgb = (s / n).cast<float>();
  return true;
}

std::vector<Eigen::Vector3f> ColorStrand(const std::vector<Eigen::Vector3f>& points,
                                         const HairVolume& volume) {
  std::vector<Eigen::Vector3f> colors(points.size(), Eigen::Vector3f(0.5f, 0.5f, 0.5f));
  std::vector<uint8_t> known(points.size(), 0);
  for (size_t k = 0; k < points.size(); ++k) known[k] = volume.Color(points[k], &colors[k]);
  // Unknown points take the nearest known color along the strand.
  int last = -1;
  for (size_t k = 0; k < points.size(); ++k) {
    if (known[k]) last = static_cast<int>(k);
    else if (last >= 0) colors[k] = colors[last];
  }
  // Leading unknown points take the first known color.
  for (size_t k = 0; k < points.size(); ++k) {
    if (!known[k]) continue;
    for (size_t j = 0; j < k; ++j) colors[j] = colors[k];
    break;
  }
  return colors;
}

HairModel GrowChildren(const Strands3D& guides, const HairVolume& volume,
                       const ChildOptions& options, ChildSummary* summary) {
  ChildSummary local;
  ChildSummary& sum = summary ? *summary : local;
  sum.enabled = options.enabled;
  StageTimer timer(&sum);
  HairModel hair;
  std::vector<std::vector<Eigen::Vector3f>> guide_colors(guides.size());
  ParallelFor(0, static_cast<int64_t>(guides.size()),
              [&](int64_t g) { guide_colors[g] = ColorStrand(guides[g].points, volume); });
  for (size_t g = 0; g < guides.size(); ++g)
    if (guides[g].points.size() >= 2) hair.AddStrand(guides[g].points, {}, guide_colors[g]);
  if (!options.enabled || options.count_per_guide == 0) return hair;
  const int per = options.count_per_guide;
  const int64_t total = static_cast<int64_t>(guides.size()) * per;
  std::vector<std::vector<Eigen::Vector3f>> pts(total), cols(total);
  std::vector<int64_t> pulled(total, 0), colored(total, 0);
  ParallelFor(0, total, [&](int64_t c) {
    const int64_t g = c / per;
    const auto& gp = guides[g].points;
    if (gp.size() < 2) return;
    Rng rng(options.seed, {static_cast<uint64_t>(g), static_cast<uint64_t>(c % per)});
    std::vector<Eigen::Vector3f> tangents;
    StrandTangents(gp, &tangents);
    // Root frame, carried along the guide by parallel transport.
    Eigen::Vector3f t0 = tangents[0];
    if (t0.norm() == 0) t0 = Eigen::Vector3f(0, 0, 1);
    Eigen::Vector3f u = t0.unitOrthogonal(), v = t0.cross(u);
    const double radius = options.spread_m * std::sqrt(rng.Uniform());
    const double phi = rng.Uniform(0, 2 * M_PI);
    const double ou = radius * std::cos(phi), ov = radius * std::sin(phi);
    double len = 0;
    std::vector<double> arc(gp.size(), 0);
    for (size_t k = 1; k < gp.size(); ++k) arc[k] = len += (gp[k] - gp[k - 1]).norm();
    std::vector<Eigen::Vector3f>& out = pts[c];
    out.resize(gp.size());
    Eigen::Vector3f t_prev = t0;
    for (size_t k = 0; k < gp.size(); ++k) {
      Eigen::Vector3f t = tangents[k].norm() > 0 ? tangents[k] : t_prev;
      // Parallel transport of (u, v) from t_prev to t.
      const Eigen::Quaternionf q = Eigen::Quaternionf::FromTwoVectors(t_prev, t);
      u = (q * u).normalized();
      v = t.cross(u).normalized();
      u = v.cross(t).normalized();
      t_prev = t;
      const double s = len > 0 ? arc[k] / len : 0.0;
      double scale = 1.0 - options.clumping * s;
      Eigen::Vector3f p;
      for (int tries = 0; tries < 6; ++tries) {
        p = gp[k] + static_cast<float>(scale * ou) * u + static_cast<float>(scale * ov) * v;
        if (options.noise_m > 0)
          p += Eigen::Vector3f(rng.Normal(), rng.Normal(), rng.Normal()) * static_cast<float>(options.noise_m);
        if (scale == 0 || volume.Inside(p)) break;
        scale = tries == 4 ? 0.0 : scale * 0.5;
        ++pulled[c];
      }
      out[k] = p;
    }
    cols[c].resize(gp.size());
    for (size_t k = 0; k < gp.size(); ++k) {
      if (volume.Color(out[k], &cols[c][k])) ++colored[c];
      else cols[c][k] = guide_colors[g][k];
    }
  });
  for (int64_t c = 0; c < total; ++c) {
    if (pts[c].size() < 2) continue;
    hair.AddStrand(pts[c], {}, cols[c]);
    ++sum.children;
    sum.points += static_cast<int64_t>(pts[c].size());
    sum.pulled_in += pulled[c];
    sum.colored_points += colored[c];
  }
  return hair;
}

}  // namespace hairlab
