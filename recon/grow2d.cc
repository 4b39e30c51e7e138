#include "recon/grow2d.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <unordered_map>

#include "core/error.h"
#include "core/math.h"

namespace hairlab {
namespace {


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

// Cues of one segment for the join rules and JoinCandidate.
struct SegmentCues {
  double length = 0;
  double field_dev = -1;   // median deviation from the field along it, deg
  double depth_jump = -1;  // largest step of the median depth along it, mm
  float depth_mm[2] = {-1, -1};  // median depth near the head (0), tail (1)
  Eigen::Vector3f colour[2] = {Eigen::Vector3f::Zero(), Eigen::Vector3f::Zero()};
  bool has_colour = false;
  double bright = -1;      // mean grey along it (0-255)
  double confidence = -1;  // mean orientation confidence along it
};

// Per-segment cues from the images (each unknown where its image is empty).
// `end_depth_px`, `end_colour_px`: arc length at each end over which depth and
// colour are taken; `depth_window`: points on each side of a depth step.
SegmentCues ComputeSegmentCues(const Segment2D& seg, const JoinImages& im, double end_depth_px,
                               double end_colour_px, int depth_window, bool ends_only) {
  SegmentCues c;
  const auto& l = seg.polyline;
  const int n = static_cast<int>(l.size());
  std::vector<double> arc(n, 0);
  for (int i = 1; i < n; ++i) arc[i] = arc[i - 1] + (l[i] - l[i - 1]).norm();
  c.length = n ? arc[n - 1] : 0;
  auto pix = [&](const cv::Mat& m, int i, int* x, int* y) {
    *x = static_cast<int>(std::lround(l[i].x()));
    *y = static_cast<int>(std::lround(l[i].y()));
    return *x >= 0 && *y >= 0 && *x < m.cols && *y < m.rows;
  };
  if (!im.orientation.empty() && n > 6 && !ends_only) {
    std::vector<float> dev;
    for (int i = 3; i + 3 < n; ++i) {
      int x, y;
      if (!pix(im.orientation, i, &x, &y)) continue;
      const double d = FieldDeviation(im.orientation, l[i], l[i + 3] - l[i - 3]);
      if (d >= 0) dev.push_back(static_cast<float>(Degrees(d)));
    }
    if (!dev.empty()) c.field_dev = MedianHigh(dev);
  }
  if (!im.depth_m.empty()) {
    std::vector<float> z(n, 0);
    for (int i = 0; i < n; ++i) {
      int x, y;
      if (pix(im.depth_m, i, &x, &y)) z[i] = 1000 * im.depth_m.at<float>(y, x);
    }
    for (int side = 0; side < 2; ++side) {
      std::vector<float> v;
      for (int i = 0; i < n; ++i) {
        const double from_end = side == 0 ? arc[i] : c.length - arc[i];
        if (from_end <= end_depth_px && z[i] > 0) v.push_back(z[i]);
      }
      c.depth_mm[side] = v.empty() ? -1.0f : MedianHigh(v);
    }
    const int w = depth_window;
    for (int i = w; !ends_only && i + w <= n; ++i) {
      std::vector<float> a, b;
      for (int k = i - w; k < i; ++k)
        if (z[k] > 0) a.push_back(z[k]);
      for (int k = i; k < i + w; ++k)
        if (z[k] > 0) b.push_back(z[k]);
      if (static_cast<int>(a.size()) * 2 < w || static_cast<int>(b.size()) * 2 < w) continue;
      c.depth_jump = std::max(c.depth_jump, static_cast<double>(std::abs(MedianHigh(a) - MedianHigh(b))));
    }
  }
  if (ends_only) return c;
  // The mean of value(m, x, y) over the polyline's pixels in `m` where it is
  // finite; `fallback` where there is none.
  auto mean_along = [&](const cv::Mat& m, double fallback, auto value) {
    double sum = 0;
    int cnt = 0;
    for (int i = 0; i < n; ++i) {
      int x, y;
      if (!pix(m, i, &x, &y)) continue;
      const double v = value(m, x, y);
      if (!std::isfinite(v)) continue;
      sum += v;
      ++cnt;
    }
    return cnt ? sum / cnt : fallback;
  };
  if (!im.color.empty())
    c.bright = mean_along(im.color, c.bright, [](const cv::Mat& m, int x, int y) {
      const cv::Vec3b v = m.at<cv::Vec3b>(y, x);
      return (v[0] + v[1] + v[2]) / 3.0;
    });
  if (!im.confidence.empty())
    c.confidence = mean_along(im.confidence, c.confidence, [](const cv::Mat& m, int x, int y) {
      return static_cast<double>(m.at<float>(y, x));
    });
  if (!im.color.empty() && n > 0) {
    c.has_colour = true;
    for (int side = 0; side < 2; ++side) {
      Eigen::Vector3f sum = Eigen::Vector3f::Zero();
      int cnt = 0;
      for (int i = 0; i < n; ++i) {
        const double from_end = side == 0 ? arc[i] : c.length - arc[i];
        int x, y;
        if (from_end > end_colour_px || !pix(im.color, i, &x, &y)) continue;
        const cv::Vec3b v = im.color.at<cv::Vec3b>(y, x);
        sum += Eigen::Vector3f(v[0], v[1], v[2]);
        ++cnt;
      }
      if (cnt) c.colour[side] = sum / static_cast<float>(cnt);
      else c.has_colour = false;
    }
  }
  return c;
}

// The chains of segments being joined; each starts as its one segment, and
// a joined chain leaves its place empty and points at the chain it joined.
class Chains {
 public:
  Chains(std::vector<Segment2D>* segments, double tangent_length)
      : segs_(*segments), tangent_length_(tangent_length), links_(segs_.size()),
        joined_to_(segs_.size()) {
    for (int i = 0; i < size(); ++i) {
      links_[i].push_back({i, false});
      joined_to_[i] = i;
    }
  }
  int size() const { return static_cast<int>(links_.size()); }
  bool Live(int c) const { return !links_[c].empty(); }
  const std::deque<Link>& Links(int c) const { return links_[c]; }
  // The live chain that chain c is now part of.
  int Find(int c) const {
    while (links_[c].empty()) c = joined_to_[c];
    return c;
  }
  // End `side` (0 = front, 1 = back) of chain c. The front of a chain is its
  // first segment's head unless that segment is walked reversed.
  End EndOf(int c, int side) const {
    const auto [segment, at_tail] = EndSegment(c, side);
    return SegmentEnd(segs_[segment], at_tail, tangent_length_);
  }
  // The segment at `side` of chain c, and whether its tail is the chain's end.
  std::pair<int, bool> EndSegment(int c, int side) const {
    const Link& l = side == 0 ? links_[c].front() : links_[c].back();
    return {l.segment, (side == 0) == l.reversed};
  }
  void Reverse(int c) {
    std::reverse(links_[c].begin(), links_[c].end());
    for (auto& l : links_[c]) l.reversed = !l.reversed;
  }
  // Appends live chain b to live chain a, joining a's end at `ea` to b's end
  // at `eb` (each found by its point, as the chains may have turned since).
  void Join(int a, const End& ea, int b, const End& eb) {
    if (SideOf(a, ea) == 0) Reverse(a);
    if (SideOf(b, eb) == 1) Reverse(b);
    for (const auto& l : links_[b]) links_[a].push_back(l);
    links_[b].clear();
    joined_to_[b] = a;
  }

 private:
  int SideOf(int c, const End& e) const {
    return (EndOf(c, 0).point - e.point).squaredNorm() < 1e-6f ? 0 : 1;
  }

  const std::vector<Segment2D>& segs_;
  double tangent_length_;
  std::vector<std::deque<Link>> links_;
  std::vector<int> joined_to_;
};

// A live chain's end in one round.
struct ChainEnd {
  int chain, side;
  End end;
};

// A pair of ends that passed every rule: their reach and their candidate
// record (-1 when none is kept).
struct JoinPair {
  double d;
  int a, b;
  int candidate;
};

// Every cue of a considered join, for the candidate record.
JoinCandidate DescribeJoin(int round, double reach_px, const End& a, const End& b,
                           std::pair<int, bool> end_a, std::pair<int, bool> end_b,
                           const std::vector<Segment2D>& segs,
                           const std::vector<SegmentCues>& cues, const cv::Mat& orientation) {
  JoinCandidate jc;
  jc.round = round;
  const auto [sa, ta] = end_a;
  const auto [sb, tb] = end_b;
  jc.segment_a = segs[sa].id;
  jc.segment_b = segs[sb].id;
  jc.a_at_tail = ta;
  jc.b_at_tail = tb;
  jc.reach_px = reach_px;
  const Eigen::Vector2f g = b.point - a.point;
  jc.gap_px = g.norm();
  jc.lateral_px = std::max(Lateral(b.point, a), Lateral(a.point, b));
  jc.turn_deg = Degrees(Angle(a.dir, -b.dir));
  if (jc.gap_px >= 2) {
    const double f = FieldDeviation(orientation, 0.5f * (a.point + b.point), g);
    jc.gap_field_deg = f < 0 ? -1 : Degrees(f);
  }
  const double fa = FieldDeviation(orientation, a.point, a.dir);
  const double fb = FieldDeviation(orientation, b.point, b.dir);
  if (fa >= 0 && fb >= 0) jc.end_field_deg = Degrees(std::max(fa, fb));
  const SegmentCues& ca = cues[sa];
  const SegmentCues& cb = cues[sb];
  if (ca.depth_mm[ta] > 0 && cb.depth_mm[tb] > 0)
    jc.depth_step_mm = std::abs(ca.depth_mm[ta] - cb.depth_mm[tb]);
  if (ca.has_colour && cb.has_colour) jc.colour_step = (ca.colour[ta] - cb.colour[tb]).norm();
  jc.length_a = ca.length;
  jc.length_b = cb.length;
  jc.field_dev_a = ca.field_dev;
  jc.field_dev_b = cb.field_dev;
  jc.depth_jump_a = ca.depth_jump;
  jc.depth_jump_b = cb.depth_jump;
  jc.bright_a = ca.bright;
  jc.bright_b = cb.bright;
  jc.conf_a = ca.confidence;
  jc.conf_b = cb.confidence;
  return jc;
}

// The join rules past the reach (Step 4's distance is checked before):
// facing ends, the gap's angle, the turn, the lateral offset, the field at
// the ends and across the gap, and the depth step. `za`, `zb`: the ends'
// depths (mm, <= 0 unknown).
bool PassesJoinRules(const End& a, const End& b, float za, float zb, const cv::Mat& orientation,
                     const Grow2DOptions& options) {
  const double max_turn = Radians(options.max_turn_deg);
  const double max_gap = Radians(options.max_gap_angle_deg);
  const Eigen::Vector2f gap = b.point - a.point;
  if (options.require_facing && a.dir.dot(b.dir) > 0) return false;
  if (options.max_gap_angle_deg > 0 && gap.norm() >= options.gap_angle_min_px &&
      (Angle(a.dir, gap) > max_gap || Angle(-b.dir, gap) > max_gap))
    return false;
  if (options.check_direction) {
    // Ends must face each other, and the gap must continue both.
    if (Angle(a.dir, -b.dir) > max_turn) return false;
    if (gap.norm() > 1.5f && (Angle(a.dir, gap) > max_turn || Angle(-b.dir, gap) > max_turn))
      return false;
  }
  if (options.max_lateral_px > 0 &&
      std::max(Lateral(b.point, a), Lateral(a.point, b)) >= options.max_lateral_px)
    return false;
  if (options.max_end_field_deg > 0) {
    const double lim = Radians(options.max_end_field_deg);
    if (FieldDeviation(orientation, a.point, a.dir) > lim ||
        FieldDeviation(orientation, b.point, b.dir) > lim)
      return false;
  }
  if (options.max_gap_field_deg > 0 && gap.norm() >= options.gap_angle_min_px &&
      FieldDeviation(orientation, 0.5f * (a.point + b.point), gap) >
          Radians(options.max_gap_field_deg))
    return false;
  if (options.max_depth_step_mm > 0 && za > 0 && zb > 0 &&
      std::abs(za - zb) >= options.max_depth_step_mm)
    return false;
  return true;
}

// Steps 1, 2 and 4 of one round: every pair of ends of different chains
// within mutual reach (grown `reach` px) and the connect distance that
// passes the join rules; each considered pair is recorded in `candidates`
// when given.
std::vector<JoinPair> JoinablePairs(int round, double reach, const std::vector<ChainEnd>& ends,
                                    const Chains& chains, const std::vector<Segment2D>& segs,
                                    const std::vector<SegmentCues>& cues,
                                    const cv::Mat& orientation, const Grow2DOptions& options,
                                    std::vector<JoinCandidate>* candidates) {
  // Ends hashed into a grid of cells of the search radius.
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
  std::vector<JoinPair> pairs;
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
          const auto end_a = chains.EndSegment(ends[i].chain, ends[i].side);
          const auto end_b = chains.EndSegment(ends[j].chain, ends[j].side);
          if (candidates)
            candidates->push_back(DescribeJoin(round, d, a, b, end_a, end_b, segs, cues, orientation));
          float za = -1, zb = -1;
          if (options.max_depth_step_mm > 0) {
            za = cues[end_a.first].depth_mm[end_a.second];
            zb = cues[end_b.first].depth_mm[end_b.second];
          }
          if (!PassesJoinRules(a, b, za, zb, orientation, options)) continue;
          if (candidates) candidates->back().passed = true;
          pairs.push_back({d, i, j, candidates ? static_cast<int>(candidates->size()) - 1 : -1});
        }
      }
  }
  return pairs;
}

// Step 3: joins the closest pairs first, each end once, skipping pairs whose
// chains have already become one this round. Returns the joins made.
int JoinClosestPairs(std::vector<JoinPair> pairs, const std::vector<ChainEnd>& ends,
                     Chains* chains, std::vector<JoinCandidate>* candidates) {
  std::sort(pairs.begin(), pairs.end(), [](const JoinPair& x, const JoinPair& y) {
    return x.d != y.d ? x.d < y.d : (x.a != y.a ? x.a < y.a : x.b < y.b);
  });
  std::vector<char> used(ends.size(), 0);
  int joins = 0;
  for (const JoinPair& p : pairs) {
    if (used[p.a] || used[p.b]) continue;
    const int ca = chains->Find(ends[p.a].chain), cb = chains->Find(ends[p.b].chain);
    if (ca == cb) continue;
    used[p.a] = used[p.b] = 1;
    chains->Join(ca, ends[p.a].end, cb, ends[p.b].end);
    ++joins;
    if (p.candidate >= 0) (*candidates)[p.candidate].accepted = true;
  }
  return joins;
}

// Orients every chain with the head rule (its root end nearer the crown),
// flips its segments to agree, and concatenates them into a strand.
std::vector<Strand2D> ChainsToStrands(Chains* chains, std::vector<Segment2D>* segments,
                                      const Eigen::Vector2f& crown,
                                      const SegmentOptions& segment_options, int64_t* flipped) {
  std::vector<Strand2D> strands;
  for (int c = 0; c < chains->size(); ++c) {
    if (!chains->Live(c)) continue;
    if (HeadIsLast({chains->EndOf(c, 0).point, chains->EndOf(c, 1).point}, crown, segment_options))
      chains->Reverse(c);
    Strand2D s;
    s.id = static_cast<int>(strands.size());
    for (const auto& l : chains->Links(c)) {
      Segment2D& seg = (*segments)[l.segment];
      if (l.reversed) {
        std::reverse(seg.polyline.begin(), seg.polyline.end());
        std::reverse(seg.control_points.begin(), seg.control_points.end());
        ++*flipped;
      }
      s.segment_ids.push_back(seg.id);
      s.polyline.insert(s.polyline.end(), seg.polyline.begin(), seg.polyline.end());
    }
    strands.push_back(std::move(s));
  }
  return strands;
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
  CheckRange("max_depth_step_mm", max_depth_step_mm, 0.0, 10000.0);
  CheckRange("depth_end_px", depth_end_px, 1.0, 1000.0);
}

std::vector<Strand2D> GrowAndConnect(std::vector<Segment2D>* segments, const GrowInputs& inputs,
                                     const Grow2DOptions& options,
                                     const SegmentOptions& segment_options, Grow2DSummary* summary) {
  const JoinImages& images = inputs.images;
  std::vector<JoinCandidate>* candidates = inputs.candidates;
  options.Check();
  segment_options.Check();
  HAIRLAB_CHECK(images.orientation.empty() || images.orientation.type() == CV_32FC1,
                "grow2d: the orientation field must be CV_32FC1");
  HAIRLAB_CHECK(images.color.empty() || images.color.type() == CV_8UC3,
                "grow2d: the color image must be CV_8UC3");
  HAIRLAB_CHECK(images.depth_m.empty() || images.depth_m.type() == CV_32FC1,
                "grow2d: the depth in color pixels must be CV_32FC1");
  Grow2DSummary local;
  Grow2DSummary* sum = summary ? summary : &local;
  sum->enabled = options.enabled;
  StageTimer timer(sum);
  const std::vector<Segment2D>& segs = *segments;
  const int n = static_cast<int>(segs.size());
  std::vector<SegmentCues> cues;
  if (candidates != nullptr || options.max_depth_step_mm > 0) {
    cues.reserve(n);
    for (int i = 0; i < n; ++i)
      cues.push_back(ComputeSegmentCues(segs[i], images, options.depth_end_px, 6.0, 10,
                                        candidates == nullptr));
  }
  Chains chains(segments, options.tangent_length_px);
  int64_t connections = 0;
  for (int round = 1; options.enabled && round <= options.iterations; ++round) {
    const double reach = round * options.grow_step_px;  // Step 1
    std::vector<ChainEnd> ends;
    for (int c = 0; c < n; ++c) {
      if (!chains.Live(c)) continue;
      ends.push_back({c, 0, chains.EndOf(c, 0)});
      ends.push_back({c, 1, chains.EndOf(c, 1)});
    }
    connections += JoinClosestPairs(
        JoinablePairs(round, reach, ends, chains, segs, cues, images.orientation, options,
                      candidates),
        ends, &chains, candidates);
  }
  sum->segments = n;
  sum->connections = connections;
  sum->segments_flipped = 0;
  std::vector<Strand2D> strands =
      ChainsToStrands(&chains, segments, CrownPoint(inputs.mask, segment_options),
                      segment_options, &sum->segments_flipped);
  sum->strands = static_cast<int64_t>(strands.size());
  return strands;
}

}  // namespace hairlab
