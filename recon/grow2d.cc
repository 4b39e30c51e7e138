#include "recon/grow2d.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <unordered_map>

#include "core/error.h"

namespace hairlab {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Link {
  int segment;
  bool reversed;  // walked tail to head
};

// The end of a chain: its point and outward unit direction.
struct End {
  Eigen::Vector2f point;
  Eigen::Vector2f dir;
};

// Point and outward direction of a segment's head (at_back false) or tail,
// from its spline control points: the end control point, and the direction
// from the control point `tangent_length` (arc length along the control
// polygon) inside it. The spline smooths the pixel staircase, which would
// tilt a two-pixel tangent by up to ~7 deg.
End SegmentEnd(const Segment2D& seg, bool at_back, double tangent_length) {
  const auto& cp = seg.control_points;
  const int n = kControlPointsPerSegment;
  auto at = [&](int i) -> const Eigen::Vector2f& { return at_back ? cp[n - 1 - i] : cp[i]; };
  End e{at(0), Eigen::Vector2f(0, 0)};
  double s = 0;
  Eigen::Vector2f inner = at(0);
  for (int i = 1; i < n; ++i) {
    s += (at(i) - at(i - 1)).norm();
    inner = at(i);
    if (s >= tangent_length) break;
  }
  const Eigen::Vector2f d = e.point - inner;
  if (d.norm() > 1e-6f) e.dir = d.normalized();
  return e;
}

// Distance from p to the piece [a, a + len * dir].
double PointToPiece(const Eigen::Vector2f& p, const End& e, double len) {
  const Eigen::Vector2f v = p - e.point;
  const double t = std::clamp(static_cast<double>(v.dot(e.dir)), 0.0, len);
  return (v - static_cast<float>(t) * e.dir).norm();
}

double Angle(const Eigen::Vector2f& a, const Eigen::Vector2f& b) {
  const double c = std::clamp(static_cast<double>(a.dot(b)) / (a.norm() * b.norm() + 1e-12), -1.0, 1.0);
  return std::acos(c);
}

// Undirected angle (rad, [0, pi/2]) between direction d and the field at p;
// -1 where the field is undefined or absent.
double FieldDeviation(const cv::Mat& orientation, const Eigen::Vector2f& p,
                      const Eigen::Vector2f& d) {
  if (orientation.empty() || d.norm() < 1e-6f) return -1;
  const int x = static_cast<int>(std::lround(p.x())), y = static_cast<int>(std::lround(p.y()));
  if (x < 0 || y < 0 || x >= orientation.cols || y >= orientation.rows) return -1;
  const float th = orientation.at<float>(y, x);
  if (!std::isfinite(th)) return -1;
  const double c = std::abs(d.x() * std::cos(th) + d.y() * std::sin(th)) / d.norm();
  return std::acos(std::clamp(c, 0.0, 1.0));
}

// Distance of p from the line through e along its direction.
double Lateral(const Eigen::Vector2f& p, const End& e) {
  const Eigen::Vector2f v = p - e.point;
  return std::abs(v.x() * e.dir.y() - v.y() * e.dir.x());
}

}  // namespace

void Grow2DOptions::Check() const {
  CheckRange("grow_step_px", grow_step_px, 0.0, 1000.0);
  CheckRange("connect_distance_px", connect_distance_px, 0.0, 1000.0);
  CheckRange("iterations", iterations, 0, 1000);
  CheckRange("tangent_length_px", tangent_length_px, 1.0, 1000.0);
  CheckRange("max_turn_deg", max_turn_deg, 0.0, 180.0);
  CheckRange("max_gap_angle_deg", max_gap_angle_deg, 0.0, 180.0);
  CheckRange("gap_angle_min_px", gap_angle_min_px, 0.0, 1000.0);
  CheckRange("max_lateral_px", max_lateral_px, 0.0, 1000.0);
  CheckRange("max_end_field_deg", max_end_field_deg, 0.0, 90.0);
  CheckRange("max_gap_field_deg", max_gap_field_deg, 0.0, 90.0);
}

std::vector<Strand2D> GrowAndConnect(std::vector<Segment2D>* segments, const cv::Mat& mask,
                                     const Grow2DOptions& options,
                                     const SegmentOptions& segment_options, StageSummary* summary) {
  return GrowAndConnect(segments, mask, cv::Mat(), options, segment_options, summary);
}

std::vector<Strand2D> GrowAndConnect(std::vector<Segment2D>* segments, const cv::Mat& mask,
                                     const cv::Mat& orientation, const Grow2DOptions& options,
                                     const SegmentOptions& segment_options, StageSummary* summary) {
  options.Check();
  HAIRLAB_CHECK(orientation.empty() || orientation.type() == CV_32FC1,
                "grow2d: the orientation field must be CV_32FC1");
  segment_options.Check();
  StageSummary local;
  StageSummary* sum = summary ? summary : &local;
  sum->name = "grow2d";
  sum->enabled = options.enabled;
  StageTimer timer(sum);
  std::vector<Segment2D>& segs = *segments;
  const int n = static_cast<int>(segs.size());
  std::vector<std::deque<Link>> chains(n);
  std::vector<int> chain_of(n);
  for (int i = 0; i < n; ++i) {
    chains[i].push_back({i, false});
    chain_of[i] = i;
  }
  // End `side` (0 = front, 1 = back) of chain c.
  auto chain_end = [&](int c, int side) {
    const Link& l = side == 0 ? chains[c].front() : chains[c].back();
    // Front of the chain is the segment's head unless reversed; back likewise.
    const bool at_back = (side == 0) == l.reversed;
    return SegmentEnd(segs[l.segment], at_back, options.tangent_length_px);
  };
  int connections = 0;
  const double max_turn = options.max_turn_deg * kPi / 180;
  const double max_gap = options.max_gap_angle_deg * kPi / 180;
  for (int round = 1; options.enabled && round <= options.iterations; ++round) {
    const double reach = round * options.grow_step_px;  // Step 1
    // Ends of live chains, hashed into a grid.
    struct E {
      int chain, side;
      End end;
    };
    std::vector<E> ends;
    for (int c = 0; c < n; ++c) {
      if (chains[c].empty()) continue;
      ends.push_back({c, 0, chain_end(c, 0)});
      ends.push_back({c, 1, chain_end(c, 1)});
    }
    const double radius = reach + options.connect_distance_px + 1e-3;
    const double cell = std::max(1.0, radius);
    auto key = [&](const Eigen::Vector2f& p) {
      const int64_t gx = static_cast<int64_t>(std::floor(p.x() / cell));
      const int64_t gy = static_cast<int64_t>(std::floor(p.y() / cell));
      return std::make_pair(gx, gy);
    };
    std::unordered_map<int64_t, std::vector<int>> grid;
    auto hash = [](int64_t gx, int64_t gy) { return gx * 1000003 + gy; };
    for (int i = 0; i < static_cast<int>(ends.size()); ++i) {
      const auto [gx, gy] = key(ends[i].end.point);
      grid[hash(gx, gy)].push_back(i);
    }
    // Step 2: mutual reach of every nearby pair of ends of different chains.
    struct Pair {
      double d;
      int a, b;
    };
    std::vector<Pair> pairs;
    for (int i = 0; i < static_cast<int>(ends.size()); ++i) {
      const auto [gx, gy] = key(ends[i].end.point);
      for (int64_t ox = -1; ox <= 1; ++ox)
        for (int64_t oy = -1; oy <= 1; ++oy) {
          auto it = grid.find(hash(gx + ox, gy + oy));
          if (it == grid.end()) continue;
          for (int j : it->second) {
            if (j <= i || ends[j].chain == ends[i].chain) continue;
            const End& a = ends[i].end;
            const End& b = ends[j].end;
            if ((a.point - b.point).norm() > radius) continue;
            const double d = std::max(PointToPiece(b.point, a, reach), PointToPiece(a.point, b, reach));
            if (d >= options.connect_distance_px) continue;  // Step 4
            if (options.require_facing && a.dir.dot(b.dir) > 0) continue;
            if (options.max_gap_angle_deg > 0) {
              const Eigen::Vector2f gap = b.point - a.point;
              if (gap.norm() >= options.gap_angle_min_px &&
                  (Angle(a.dir, gap) > max_gap || Angle(-b.dir, gap) > max_gap))
                continue;
            }
            if (options.check_direction) {
              // Ends must face each other, and the gap must continue both.
              if (Angle(a.dir, -b.dir) > max_turn) continue;
              const Eigen::Vector2f gap = b.point - a.point;
              if (gap.norm() > 1.5f && (Angle(a.dir, gap) > max_turn || Angle(-b.dir, gap) > max_turn))
                continue;
            }
            if (options.max_lateral_px > 0 &&
                std::max(Lateral(b.point, a), Lateral(a.point, b)) >= options.max_lateral_px)
              continue;
            if (options.max_end_field_deg > 0) {
              const double lim = options.max_end_field_deg * kPi / 180;
              if (FieldDeviation(orientation, a.point, a.dir) > lim ||
                  FieldDeviation(orientation, b.point, b.dir) > lim)
                continue;
            }
            if (options.max_gap_field_deg > 0) {
              const Eigen::Vector2f gap = b.point - a.point;
              if (gap.norm() >= options.gap_angle_min_px &&
                  FieldDeviation(orientation, 0.5f * (a.point + b.point), gap) >
                      options.max_gap_field_deg * kPi / 180)
                continue;
            }
            pairs.push_back({d, i, j});
          }
        }
    }
    // Step 3: closest pairs first, each end once.
    std::sort(pairs.begin(), pairs.end(), [](const Pair& x, const Pair& y) {
      return x.d != y.d ? x.d < y.d : (x.a != y.a ? x.a < y.a : x.b < y.b);
    });
    std::vector<char> used(ends.size(), 0);
    for (const Pair& p : pairs) {
      if (used[p.a] || used[p.b]) continue;
      int ca = ends[p.a].chain, cb = ends[p.b].chain;
      // Chains merge during the round: follow to the live chain; skip cycles.
      while (chains[ca].empty()) ca = chain_of[ca];
      while (chains[cb].empty()) cb = chain_of[cb];
      if (ca == cb) continue;
      used[p.a] = used[p.b] = 1;
      // Orient A so the joined end is its back, B so it is its front.
      auto reverse_chain = [&](int c) {
        std::reverse(chains[c].begin(), chains[c].end());
        for (auto& l : chains[c]) l.reversed = !l.reversed;
      };
      // Which side of the live chain the end is on now: compare the end point.
      auto side_of = [&](int c, const End& e) {
        const End f = chain_end(c, 0);
        return (f.point - e.point).squaredNorm() < 1e-6f ? 0 : 1;
      };
      if (side_of(ca, ends[p.a].end) == 0) reverse_chain(ca);
      if (side_of(cb, ends[p.b].end) == 1) reverse_chain(cb);
      for (const auto& l : chains[cb]) chains[ca].push_back(l);
      chains[cb].clear();
      chain_of[cb] = ca;
      ++connections;
    }
  }
  // Orient every chain with the head rule and flip segments to agree with it.
  const Eigen::Vector2f crown = CrownPoint(mask, segment_options);
  std::vector<Strand2D> strands;
  int flipped = 0;
  for (int c = 0; c < n; ++c) {
    if (chains[c].empty()) continue;
    const End f = chain_end(c, 0), b = chain_end(c, 1);
    if (HeadIsLast({f.point, b.point}, crown, segment_options)) {
      std::reverse(chains[c].begin(), chains[c].end());
      for (auto& l : chains[c]) l.reversed = !l.reversed;
    }
    Strand2D s;
    s.id = static_cast<int>(strands.size());
    for (const auto& l : chains[c]) {
      Segment2D& seg = segs[l.segment];
      if (l.reversed) {
        std::reverse(seg.polyline.begin(), seg.polyline.end());
        std::reverse(seg.control_points.begin(), seg.control_points.end());
        ++flipped;
      }
      s.segment_ids.push_back(seg.id);
      s.polyline.insert(s.polyline.end(), seg.polyline.begin(), seg.polyline.end());
    }
    strands.push_back(std::move(s));
  }
  sum->Count("segments", n);
  sum->Count("strands", static_cast<double>(strands.size()));
  sum->Count("connections", connections);
  sum->Count("segments_flipped", flipped);
  return strands;
}

}  // namespace hairlab
