#include "recon/merge_views.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include "core/error.h"
#include "core/hair.h"
#include "core/math.h"
#include "core/options.h"

namespace hairlab {

void MergeOptions::Check() const {
  CheckPositive("distance_m", distance_m);
  CheckRange("angle_deg", angle_deg, 0.0, 90.0);
  CheckRange("drop_covered_share", drop_covered_share, 0.0, 1.0);
  CheckRange("min_run_points", min_run_points, 2, 100000);
  CheckRange("join_end_points", join_end_points, 0, 1000);
}

namespace {

// A uniform hash grid over the accepted points (cell = the merge distance),
// growing as strands are accepted.
class HashGrid {
 public:
  explicit HashGrid(double cell) : inv_(1.0 / cell) {}
  void Add(const Eigen::Vector3f& p, int id) { cells_[Key(Cell(p))].push_back(id); }
  template <class Fn>
  void ForNear(const Eigen::Vector3f& p, Fn&& fn) const {
    const Eigen::Vector3i c = Cell(p);
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          auto it = cells_.find(Key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == cells_.end()) continue;
          for (int id : it->second) fn(id);
        }
  }

 private:
  Eigen::Vector3i Cell(const Eigen::Vector3f& p) const {
    return Eigen::Vector3i(static_cast<int>(std::floor(p.x() * inv_)),
                           static_cast<int>(std::floor(p.y() * inv_)),
                           static_cast<int>(std::floor(p.z() * inv_)));
  }
  static uint64_t Key(const Eigen::Vector3i& c) {
    return (static_cast<uint64_t>(c.x() & 0x1FFFFF) << 42) |
           (static_cast<uint64_t>(c.y() & 0x1FFFFF) << 21) |
           static_cast<uint64_t>(c.z() & 0x1FFFFF);
  }
  double inv_;
  std::unordered_map<uint64_t, std::vector<int>> cells_;
};

double Length(const std::vector<Eigen::Vector3f>& p) {
  double l = 0;
  for (size_t i = 1; i < p.size(); ++i) l += (p[i] - p[i - 1]).norm();
  return l;
}

}  // namespace

Strands3D MergeViews(const Strands3D& strands, const MergeOptions& options, MergeSummary* summary) {
  MergeSummary local;
  MergeSummary& sum = summary ? *summary : local;
  sum.enabled = options.enabled;
  StageTimer timer(&sum);
  sum.strands_in = static_cast<int64_t>(strands.size());
  if (!options.enabled) {
    sum.strands_out = sum.strands_in;
    return strands;
  }
  std::vector<int> order(strands.size());
  std::iota(order.begin(), order.end(), 0);
  std::vector<double> len(strands.size());
  for (size_t i = 0; i < strands.size(); ++i) len[i] = Length(strands[i].points);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return len[a] > len[b]; });

  Strands3D out;
  // Accepted points: (strand in out, raw point index), with running sums for
  // averaging. A point's index in its strand is raw + shift[strand]: points
  // prepended to a strand (an extension joined at its head) shift the others.
  std::vector<std::pair<int, int>> owner;
  std::vector<int> shift;
  std::vector<Eigen::Vector3d> sums;
  std::vector<int> counts;
  std::vector<Eigen::Vector3f> tangents_of;  // per accepted point
  HashGrid grid(options.distance_m);
  const float d2max = static_cast<float>(options.distance_m * options.distance_m);
  const double cos_max = std::cos(Radians(options.angle_deg));
  std::vector<Eigen::Vector3f> tangents;
  auto index_of = [&](int id) { return owner[id].second + shift[owner[id].first]; };
  auto add_point = [&](int os, int index, const Eigen::Vector3f& p, const Eigen::Vector3f& t) {
    const int id = static_cast<int>(owner.size());
    owner.emplace_back(os, index - shift[os]);
    sums.push_back(p.cast<double>());
    counts.push_back(1);
    tangents_of.push_back(t);
    grid.Add(p, id);
  };
  // Direction a strand leaves by at its tail (or, head = true, at its head).
  auto end_direction = [&](const std::vector<Eigen::Vector3f>& p, bool head) {
    const size_t n = p.size(), k = std::min<size_t>(n - 1, 3);
    const Eigen::Vector3f d =
        head ? Eigen::Vector3f(p[0] - p[k]) : Eigen::Vector3f(p[n - 1] - p[n - 1 - k]);
    return d.norm() > 0 ? Eigen::Vector3f(d.normalized()) : d;
  };
  for (int si : order) {
    const Strand3D& s = strands[si];
    if (s.points.size() < 2) continue;
    StrandTangents(s.points, &tangents);
    const size_t m = s.points.size();
    std::vector<int> match(m, -1);
    int covered = 0;
    for (size_t k = 0; k < m; ++k) {
      float best = d2max;
      grid.ForNear(s.points[k], [&](int id) {
        const auto [os, ok] = owner[id];
        if (options.other_sensors_only && out[os].sensor == s.sensor) return;
        const float d2 = (out[os].points[ok + shift[os]] - s.points[k]).squaredNorm();
        if (d2 > best) return;
        if (std::abs(tangents[k].dot(tangents_of[id])) < cos_max) return;
        best = d2;
        match[k] = id;
      });
      covered += match[k] >= 0;
    }
    if (options.average)
      for (size_t k = 0; k < m; ++k)
        if (match[k] >= 0) {
          sums[match[k]] += s.points[k].cast<double>();
          ++counts[match[k]];
          ++sum.points_averaged;
        }
    auto add_run = [&](size_t b, size_t e) {
      Strand3D piece;
      piece.sensor = s.sensor;
      piece.source_strand = s.source_strand;
      piece.points.assign(s.points.begin() + b, s.points.begin() + e);
      const int os = static_cast<int>(out.size());
      out.push_back(std::move(piece));
      shift.push_back(0);
      for (size_t k = b; k < e; ++k)
        add_point(os, static_cast<int>(k - b), s.points[k], tangents[k]);
    };
    // An uncovered run [b, e) next to a covered point matched at an end of an
    // accepted strand, and going on beyond that end, continues that strand:
    // it is appended to its tail (or prepended to its head) instead of
    // becoming a piece of its own. Returns whether it was joined.
    auto join_run = [&](size_t b, size_t e) {
      if (!options.join_extensions) return false;
      const int slack = options.join_end_points;
      if (b > 0 && match[b - 1] >= 0) {
        const int os = owner[match[b - 1]].first;
        auto& pts = out[os].points;
        const int idx = index_of(match[b - 1]);
        if (idx >= static_cast<int>(pts.size()) - 1 - slack &&
            (s.points[b] - pts.back()).dot(end_direction(pts, false)) > 0) {
          for (size_t k = b; k < e; ++k) {
            pts.push_back(s.points[k]);
            add_point(os, static_cast<int>(pts.size()) - 1, s.points[k], tangents[k]);
          }
          return true;
        }
      }
      if (e < m && match[e] >= 0) {
        const int os = owner[match[e]].first;
        auto& pts = out[os].points;
        const int idx = index_of(match[e]);
        if (idx <= slack && (s.points[e - 1] - pts.front()).dot(end_direction(pts, true)) > 0) {
          const int k_new = static_cast<int>(e - b);
          pts.insert(pts.begin(), s.points.begin() + b, s.points.begin() + e);
          shift[os] += k_new;
          for (size_t k = b; k < e; ++k)
            add_point(os, static_cast<int>(k - b), s.points[k], tangents[k]);
          return true;
        }
      }
      return false;
    };
    if (covered == 0) {
      add_run(0, m);
      continue;
    }
    const bool drop = covered >= options.drop_covered_share * m;
    if (drop) ++sum.dropped;
    size_t k = 0;
    while (k < m) {
      while (k < m && match[k] >= 0) ++k;
      const size_t b = k;
      while (k < m && match[k] < 0) ++k;
      if (k - b < static_cast<size_t>(options.min_run_points)) continue;
      if (join_run(b, k)) {
        ++sum.joined;
      } else if (!drop) {
        add_run(b, k);
        ++sum.split_pieces;
      }
    }
  }
  if (options.average)
    for (size_t id = 0; id < owner.size(); ++id)
      out[owner[id].first].points[index_of(static_cast<int>(id))] =
          (sums[id] / counts[id]).cast<float>();
  sum.strands_out = static_cast<int64_t>(out.size());
  return out;
}

}  // namespace hairlab
