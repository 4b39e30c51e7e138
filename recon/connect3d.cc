#include "recon/connect3d.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <numeric>

#include <Eigen/Eigenvalues>

#include "core/error.h"
#include "core/math.h"
#include "core/options.h"
#include "core/kd_tree.h"

namespace hairlab {

void Connect3DOptions::Check() const {
  CheckPositive("short_distance_m", short_distance_m);
  CheckRange("short_max_tangent_angle_deg", short_max_tangent_angle_deg, 0.0, 180.0);
  CheckRange("missed_angle_deg", missed_angle_deg, 0.0, 180.0);
  CheckRange("delete_points", delete_points, 0, 100);
  CheckRange("a", a, 0.0, 1e9);
  CheckRange("b", b, 0.0, 1e9);
  CheckRange("g", g, 0.0, 1e9);
  CheckRange("cone_angle_deg", cone_angle_deg, 0.0, 180.0);
  CheckRange("angle_test_deg", angle_test_deg, 0.0, 180.0);
  CheckPositive("long_max_distance_m", long_max_distance_m);
  CheckRange("bridge_step_m", bridge_step_m, 0.0, 1.0);
  CheckRange("end_points", end_points, 2, 1000);
  CheckPositive("eps_slope", eps_slope);
  CheckPositive("eps_distance", eps_distance);
  CheckPositive("eps_curvature", eps_curvature);
  CheckRange("support_radius_m", support_radius_m, 0.0, 0.1);
  CheckRange("support_step_m", support_step_m, 1e-4, 0.1);
  CheckRange("support_max_angle_deg", support_max_angle_deg, 0.0, 90.0);
  CheckRange("support_max_contradiction", support_max_contradiction, 0.0, 1.0);
  CheckRange("bridge_snap_radius_m", bridge_snap_radius_m, 0.0, 0.1);
  CheckRange("bridge_snap_step_m", bridge_snap_step_m, 1e-4, 0.1);
  CheckRange("bridge_snap_smooth", bridge_snap_smooth, 0, 100);
}

namespace {

double Angle(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  const double na = a.norm(), nb = b.norm();
  if (na == 0 || nb == 0) return M_PI;
  return std::acos(std::clamp(static_cast<double>(a.dot(b)) / (na * nb), -1.0, 1.0));
}

// Slope and curvature over points pts[0..k) taken from the end inward;
// `forward` is the root-to-tip sense of pts order.
StrandEnd EndOf(const std::vector<Eigen::Vector3f>& pts, bool head, int end_points) {
  StrandEnd e;
  const int n = static_cast<int>(pts.size());
  const int k = std::min(end_points, n);
  auto at = [&](int i) -> const Eigen::Vector3f& { return head ? pts[i] : pts[n - 1 - i]; };
  e.point = at(0);
  Eigen::Vector3f chord = at(k - 1) - at(0);  // inward from the end
  if (chord.norm() == 0 && n > 1) chord = at(1) - at(0);
  const float len = chord.norm();
  const Eigen::Vector3f inward = len > 0 ? Eigen::Vector3f(chord / len) : Eigen::Vector3f(0, 0, 0);
  // Root-to-tip: inward at the head, outward at the tail.
  e.tangent = head ? inward : Eigen::Vector3f(-inward);
  double turn = 0, arc = 0;
  int count = 0;
  for (int i = 1; i + 1 < k; ++i) {
    const Eigen::Vector3f u = at(i) - at(i - 1), v = at(i + 1) - at(i);
    if (u.norm() == 0 || v.norm() == 0) continue;
    turn += Angle(u, v);
    arc += 0.5 * (u.norm() + v.norm());
    ++count;
  }
  e.curvature = (count > 0 && arc > 0) ? turn / arc : 0.0;
  return e;
}

}  // namespace

StrandEnd HeadEnd(const std::vector<Eigen::Vector3f>& s, int end_points) {
  return EndOf(s, true, end_points);
}
StrandEnd TailEnd(const std::vector<Eigen::Vector3f>& s, int end_points) {
  return EndOf(s, false, end_points);
}

ShortCase ClassifyShort(const StrandEnd& target_tail, const StrandEnd& reference_head,
                        const Connect3DOptions& options) {
  const Eigen::Vector3f gap = reference_head.point - target_tail.point;
  if (gap.dot(target_tail.tangent) < 0) return ShortCase::kOverlapped;
  if (gap.norm() > 0 && Degrees(Angle(gap, target_tail.tangent)) > options.missed_angle_deg)
    return ShortCase::kMissed;
  return ShortCase::kRegular;
}

bool InCone(const StrandEnd& reference_head, const Eigen::Vector3f& target_tail,
            const Connect3DOptions& options) {
  const Eigen::Vector3f ab = target_tail - reference_head.point;
  const double d = ab.norm();
  if (d == 0 || d > options.long_max_distance_m) return false;
  const Eigen::Vector3f v = -reference_head.tangent;  // toward the missing root part
  const double q = Degrees(Angle(ab, v));
  return q <= 0.5 * options.cone_angle_deg && q < options.angle_test_deg;
}

double ConnectionWeight(const StrandEnd& reference_head, const StrandEnd& target_tail,
                        const Connect3DOptions& options) {
  const double ds = Angle(reference_head.tangent, target_tail.tangent);
  const double d_mm = (target_tail.point - reference_head.point).norm() * 1e3;
  const double dk = std::abs(reference_head.curvature - target_tail.curvature);
  return options.a / (ds + options.eps_slope) + options.b / (d_mm + options.eps_distance) +
         options.g / (dk + options.eps_curvature);
}

namespace {

struct Link {
  int target = -1;        // the strand whose tail joins
  int reference = -1;     // the strand whose head joins
  double score = 0;       // higher first
  int delete_tail = 0;    // points removed from the target's tail
  int delete_head = 0;    // points removed from the reference's head
  ShortCase kind = ShortCase::kRegular;
  bool is_long = false;
};

int Find(std::vector<int>& parent, int x) {
  while (parent[x] != x) x = parent[x] = parent[parent[x]];
  return x;
}

// Moves each bridge sample onto the plane of the strand points within
// bridge_snap_radius_m (along the plane's normal, so it is not drawn sideways
// into a denser wisp), the offsets averaged along the bridge over
// bridge_snap_smooth samples each side (Connect3DOptions::bridge_snap_*).
void SnapBridge(const CloudKdTree& index, const std::vector<Eigen::Vector3f>& points,
                const Connect3DOptions& options, std::vector<Eigen::Vector3f>* bridge) {
  std::vector<int> near;
  std::vector<Eigen::Vector3f> offset(bridge->size(), Eigen::Vector3f::Zero());
  for (size_t k = 0; k < bridge->size(); ++k) {
    index.Radius((*bridge)[k], static_cast<float>(options.bridge_snap_radius_m), &near);
    if (near.size() < 6) continue;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int j : near) mean += points[j].cast<double>();
    mean /= static_cast<double>(near.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (int j : near) {
      const Eigen::Vector3d d = points[j].cast<double>() - mean;
      cov += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    const Eigen::Vector3d normal = eig.eigenvectors().col(0);
    offset[k] = (normal * normal.dot(mean - (*bridge)[k].cast<double>())).cast<float>();
  }
  const int half = options.bridge_snap_smooth;
  for (size_t k = 0; k < bridge->size(); ++k) {
    Eigen::Vector3f acc = Eigen::Vector3f::Zero();
    float w = 0;
    for (int j = -half; j <= half; ++j) {
      const long m = static_cast<long>(k) + j;
      if (m < 0 || m >= static_cast<long>(bridge->size())) continue;
      const float wj = static_cast<float>(half + 1 - std::abs(j));
      acc += wj * offset[m];
      w += wj;
    }
    (*bridge)[k] += acc / w;
  }
}

}  // namespace

std::vector<Eigen::Vector3f> HermiteBridge(const Eigen::Vector3f& from, const Eigen::Vector3f& from_tangent,
                                           const Eigen::Vector3f& to, const Eigen::Vector3f& to_tangent,
                                           double step) {
  std::vector<Eigen::Vector3f> out;
  const float len = (to - from).norm();
  if (!(step > 0) || len <= step) return out;
  const int n = static_cast<int>(std::ceil(len / step));
  const Eigen::Vector3f m0 = from_tangent * len, m1 = to_tangent * len;
  for (int k = 1; k < n; ++k) {
    const float t = static_cast<float>(k) / n, t2 = t * t, t3 = t2 * t;
    out.push_back((2 * t3 - 3 * t2 + 1) * from + (t3 - 2 * t2 + t) * m0 + (-2 * t3 + 3 * t2) * to +
                  (t3 - t2) * m1);
  }
  return out;
}

Strands3D Connect3D(const Strands3D& strands, const Connect3DOptions& options,
                    Connect3DSummary* summary) {
  Connect3DSummary local;
  Connect3DSummary& sum = summary ? *summary : local;
  sum.enabled = options.enabled;
  StageTimer timer(&sum);
  sum.strands_in = static_cast<int64_t>(strands.size());
  if (!options.enabled || strands.size() < 2) {
    sum.strands_out = sum.strands_in;
    return strands;
  }
  const int n = static_cast<int>(strands.size());
  std::vector<StrandEnd> heads(n), tails(n);
  std::vector<Eigen::Vector3f> tail_points(n);
  for (int i = 0; i < n; ++i) {
    heads[i] = HeadEnd(strands[i].points, options.end_points);
    tails[i] = TailEnd(strands[i].points, options.end_points);
    tail_points[i] = tails[i].point;
  }
  CloudKdTree tail_index(&tail_points);
  std::vector<int> next(n, -1), prev(n, -1), parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  std::vector<int> del_tail(n, 0), del_head(n, 0);
  std::vector<uint8_t> long_next(n, 0);  // the link to next[i] is a long connection
  // The support check's index: every strand point with its unit tangent
  // (central difference) and its strand.
  std::vector<Eigen::Vector3f> all_points, all_tangents;
  std::vector<int> point_strand;
  std::unique_ptr<CloudKdTree> point_index;
  const bool support = options.long_enabled && options.support_radius_m > 0;
  const bool snap = options.long_enabled && options.bridge_snap_radius_m > 0;
  if (support || snap) {
    for (int i = 0; i < n; ++i) {
      const auto& p = strands[i].points;
      const int m = static_cast<int>(p.size());
      for (int k = 0; k < m; ++k) {
        const Eigen::Vector3f d = p[std::min(k + 1, m - 1)] - p[std::max(k - 1, 0)];
        const float len = d.norm();
        if (len == 0) continue;
        all_points.push_back(p[k]);
        all_tangents.push_back(d / len);
        point_strand.push_back(i);
      }
    }
    point_index = std::make_unique<CloudKdTree>(&all_points);
  }
  const float support_r2 = static_cast<float>(options.support_radius_m * options.support_radius_m);
  const float support_cos = static_cast<float>(std::cos(Radians(options.support_max_angle_deg)));
  std::vector<uint32_t> near_idx;
  std::vector<float> near_d2;
  // Whether the observed hair along the chord from `t`'s tail to `r`'s head
  // runs its way (Connect3DOptions::support_*).
  auto supported = [&](int t, int r) {
    const Eigen::Vector3f a = tails[t].point, b = heads[r].point;
    const float len = (b - a).norm();
    if (len <= 2 * options.support_radius_m) return true;
    const Eigen::Vector3f dir = (b - a) / len;
    const double share = options.support_max_contradiction;
    int observed = 0, contradicting = 0;
    std::vector<float> at;
    for (float u = static_cast<float>(options.support_radius_m);
         u <= len - options.support_radius_m; u += static_cast<float>(options.support_step_m))
      at.push_back(u);
    for (size_t i = 0; i < at.size(); ++i) {
      // Decided whatever the remaining samples show: stop (the same answer).
      const int remaining = static_cast<int>(at.size() - i);
      if (contradicting >= 2 && contradicting > share * (observed + remaining)) return false;
      if (contradicting + remaining <= share * (observed + remaining) && observed >= 2) return true;
      const Eigen::Vector3f q = a + at[i] * dir;
      // The nearest point within the radius settles most samples: none (not
      // observed) or one of another strand that agrees; else the 8 nearest.
      float d2 = 0;
      const int nearest = point_index->NearestWithin(q, support_r2 * (1 + 1e-6f), &d2);
      if (nearest < 0 || d2 > support_r2) continue;
      const int ns = point_strand[nearest];
      if (ns != t && ns != r && std::abs(all_tangents[nearest].dot(dir)) >= support_cos) {
        ++observed;
        continue;
      }
      point_index->Nearest(q, 8, &near_idx, &near_d2);
      bool seen = false, agrees = false;
      for (size_t j = 0; j < near_idx.size() && near_d2[j] <= support_r2; ++j) {
        const int s = point_strand[near_idx[j]];
        if (s == t || s == r) continue;
        seen = true;
        if (std::abs(all_tangents[near_idx[j]].dot(dir)) >= support_cos) {
          agrees = true;
          break;
        }
      }
      observed += seen;
      contradicting += seen && !agrees;
    }
    return observed < 2 || contradicting <= share * observed;
  };
  auto accept = [&](std::vector<Link>& links) {
    std::sort(links.begin(), links.end(), [](const Link& x, const Link& y) {
      return x.score != y.score ? x.score > y.score
                                : (x.reference != y.reference ? x.reference < y.reference
                                                              : x.target < y.target);
    });
    for (const Link& l : links) {
      if (prev[l.reference] >= 0 || next[l.target] >= 0) continue;
      if (Find(parent, l.reference) == Find(parent, l.target)) continue;  // no cycles
      // Each strand must keep two points after deletions.
      const int left_t = static_cast<int>(strands[l.target].points.size()) - del_head[l.target] - l.delete_tail;
      const int left_r = static_cast<int>(strands[l.reference].points.size()) - del_tail[l.reference] - l.delete_head;
      if (left_t < 2 || left_r < 2) continue;
      if (l.is_long && support && !supported(l.target, l.reference)) {
        ++sum.long_refused;
        continue;
      }
      next[l.target] = l.reference;
      prev[l.reference] = l.target;
      long_next[l.target] = l.is_long;
      parent[Find(parent, l.reference)] = Find(parent, l.target);
      del_tail[l.target] = l.delete_tail;
      del_head[l.reference] = l.delete_head;
      if (l.is_long) ++sum.long_connections;
      else if (l.kind == ShortCase::kOverlapped) ++sum.overlapped;
      else if (l.kind == ShortCase::kMissed) ++sum.missed;
      else ++sum.regular;
    }
  };
  std::vector<int> found;
  if (options.short_enabled) {
    std::vector<Link> links;
    const double cos_t = std::cos(Radians(options.short_max_tangent_angle_deg));
    for (int r = 0; r < n; ++r) {
      tail_index.Radius(heads[r].point, static_cast<float>(options.short_distance_m), &found);
      int best = -1;
      double best_d = 1e30;
      for (int t : found) {
        if (t == r || tails[t].tangent.dot(heads[r].tangent) < cos_t) continue;
        const double d = (tails[t].point - heads[r].point).norm();
        if (d < best_d || (d == best_d && t < best)) {
          best_d = d;
          best = t;
        }
      }
      if (best < 0) continue;
      Link l;
      l.target = best;
      l.reference = r;
      l.score = -best_d;
      l.kind = ClassifyShort(tails[best], heads[r], options);
      if (l.kind == ShortCase::kOverlapped) l.delete_tail = l.delete_head = options.delete_points;
      else if (l.kind == ShortCase::kMissed) l.delete_tail = options.delete_points;
      links.push_back(l);
    }
    accept(links);
  }
  if (options.long_enabled) {
    std::vector<Link> links;
    for (int r = 0; r < n; ++r) {
      if (prev[r] >= 0) continue;
      tail_index.Radius(heads[r].point, static_cast<float>(options.long_max_distance_m), &found);
      for (int t : found) {
        if (t == r || next[t] >= 0 || !InCone(heads[r], tails[t].point, options)) continue;
        Link l;
        l.target = t;
        l.reference = r;
        l.score = ConnectionWeight(heads[r], tails[t], options);
        l.is_long = true;
        links.push_back(l);
      }
    }
    accept(links);
  }
  // Walk the chains from their first strand.
  Strands3D out;
  for (int i = 0; i < n; ++i) {
    if (prev[i] >= 0) continue;
    Strand3D s;
    s.sensor = strands[i].sensor;
    s.source_strand = strands[i].source_strand;
    for (int c = i; c >= 0; c = next[c]) {
      const auto& p = strands[c].points;
      const int b = del_head[c], e = static_cast<int>(p.size()) - del_tail[c];
      for (int k = b; k < e; ++k) s.points.push_back(p[k]);
      if (next[c] >= 0 && long_next[c] && (options.bridge_step_m > 0 || snap)) {
        const int r = next[c];
        std::vector<Eigen::Vector3f> bridge;
        if (options.bridge_step_m > 0) {
          bridge = HermiteBridge(tails[c].point, tails[c].tangent, heads[r].point,
                                 heads[r].tangent, snap ? options.bridge_snap_step_m
                                                        : options.bridge_step_m);
        } else {
          const Eigen::Vector3f a = tails[c].point, b = heads[r].point;
          const int steps = static_cast<int>(std::ceil((b - a).norm() / options.bridge_snap_step_m));
          for (int k = 1; k < steps; ++k) bridge.push_back(a + (b - a) * (static_cast<float>(k) / steps));
        }
        if (snap) SnapBridge(*point_index, all_points, options, &bridge);
        for (const Eigen::Vector3f& q : bridge) s.points.push_back(q);
      }
    }
    out.push_back(std::move(s));
  }
  sum.strands_out = static_cast<int64_t>(out.size());
  return out;
}

}  // namespace hairlab
