#include "eval/point_matcher.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

#include "core/error.h"
#include "core/math.h"
#include "core/parallel.h"
#include "eval/point_index.h"

namespace hairlab {
namespace {

// The tests one query runs, squared radii and cosines precomputed.
struct Tests {
  std::array<float, kNumThresholds> r2;
  std::array<float, kNumThresholds> cos_undirected;  // -2: distance-only
  std::array<float, kNumThresholds> cos_directed;
  float coverage_r2;
  int consistency;  // threshold index
};

Tests MakeTests(const SampleMatcherOptions& options) {
  Tests t;
  for (int k = 0; k < kNumThresholds; ++k) {
    const double d = kMatchThresholds[k].distance_mm * 1e-3;
    const double a = kMatchThresholds[k].angle_deg;
    t.r2[k] = static_cast<float>(d * d);
    // Angle below a: |cos| > cos(a) undirected, cos > cos(a) directed. At
    // 90 degrees exactly, cos is 0 (not 6e-17), and undirected is distance-only.
    const double c = a == 90.0 ? 0.0 : std::cos(Radians(a));
    t.cos_undirected[k] = a >= 90.0 ? -2.0f : static_cast<float>(c);
    t.cos_directed[k] = static_cast<float>(c);
  }
  t.coverage_r2 = static_cast<float>(options.coverage_distance_m * options.coverage_distance_m);
  t.consistency = options.consistency_threshold;
  return t;
}

constexpr uint16_t kAllTests = (1u << (2 * kNumThresholds + 1)) - 1;

// The visitor of PointIndex::Search. Its Radius2() is the search radius
// (squared), shrinking as tests pass; see point_matcher.h.
class MatchCollector {
 public:

  // `nearest_bound2`: a squared distance the nearest target is known not to
  // exceed (+inf: unknown). It only narrows the search; flags and the nearest
  // distance are those of targets actually visited.
  MatchCollector(const Tests& tests, const Eigen::Vector3f& tangent,
                 const std::vector<Eigen::Vector3f>& target_tangents,
                 const std::vector<int32_t>& target_strand, bool collect_strand,
                 float nearest_bound2)
      : tests_(tests),
        tangent_(tangent),
        target_tangents_(target_tangents),
        target_strand_(target_strand),
        collect_(collect_strand),
        limit_(nearest_bound2) {
    UpdateNeeded();
  }

  float Radius2() const { return worst_; }

  bool Visit(float d2, uint32_t index) {
    // Ties go to the lower target index, so the nearest does not depend on
    // the order the index visits its points in.
    const bool nearest = d2 < best_ || (d2 == best_ && index < best_index_);
    if (nearest) {
      best_ = d2;
      best_index_ = index;
      limit_ = std::min(limit_, d2);
      worst_ = std::max(needed_, limit_);
    }
    if (d2 > needed_) return nearest;
    const float dot = tangent_.dot(target_tangents_[index]);
    const float adot = std::abs(dot);
    uint16_t f = flags_;
    for (int k = 0; k < kNumThresholds; ++k) {
      if (d2 > tests_.r2[k]) continue;
      if (adot > tests_.cos_undirected[k]) f |= 1u << k;
      if (dot > tests_.cos_directed[k]) f |= 1u << (kNumThresholds + k);
    }
    if (d2 <= tests_.coverage_r2) f |= kCoverageBit;
    bool update = f != flags_;
    flags_ = f;
    if (collect_) {
      // The nearest target passing the consistency test; ties go to the
      // lower strand index, so the answer does not depend on the tree order.
      const int c = tests_.consistency;
      if (d2 <= tests_.r2[c] && adot > tests_.cos_undirected[c]) {
        const int32_t s = target_strand_[index];
        if (d2 < match_d2_ || (d2 == match_d2_ && s < match_strand_)) {
          match_d2_ = d2;
          match_strand_ = s;
          update = true;
        }
      }
    }
    if (update) UpdateNeeded();
    return nearest;
  }

  uint16_t flags() const { return flags_; }
  bool found() const { return best_ < std::numeric_limits<float>::infinity(); }
  float nearest() const { return std::sqrt(best_); }
  uint32_t nearest_index() const { return best_index_; }
  int32_t match_strand() const { return match_strand_; }

 private:
  void UpdateNeeded() {
    float need = 0;
    for (int k = 0; k < kNumThresholds; ++k) {
      const uint16_t both = (1u << k) | (1u << (kNumThresholds + k));
      if ((flags_ & both) != both) need = std::max(need, tests_.r2[k]);
    }
    if (!(flags_ & kCoverageBit)) need = std::max(need, tests_.coverage_r2);
    if (collect_) need = std::max(need, std::min(tests_.r2[tests_.consistency], match_d2_));
    // The index visits d2 <= Radius2(): a target exactly at a radius counts.
    needed_ = flags_ == kAllTests && !collect_ ? -1.0f : need;
    worst_ = std::max(needed_, limit_);
  }

  const Tests& tests_;
  Eigen::Vector3f tangent_;
  const std::vector<Eigen::Vector3f>& target_tangents_;
  const std::vector<int32_t>& target_strand_;
  bool collect_;
  uint16_t flags_ = 0;
  float match_d2_ = std::numeric_limits<float>::infinity();
  int32_t match_strand_ = -1;
  float best_ = std::numeric_limits<float>::infinity();
  uint32_t best_index_ = 0;
  float limit_;  // min(best_, the bound given): the nearest search's radius
  float needed_ = 0;
  float worst_ = std::numeric_limits<float>::infinity();
};

}  // namespace

struct StrandSampleIndex::Impl {
  const std::vector<Eigen::Vector3f>& points;
  const std::vector<Eigen::Vector3f>& tangents;
  const std::vector<int32_t>& strand;
  PointIndex tree;

  Impl(const std::vector<Eigen::Vector3f>& p, const std::vector<Eigen::Vector3f>& t,
       const std::vector<int32_t>& s)
      : points(p), tangents(t), strand(s), tree(p, 16) {}
};

StrandSampleIndex::StrandSampleIndex(const std::vector<Eigen::Vector3f>& points,
                       const std::vector<Eigen::Vector3f>& tangents,
                       const std::vector<int32_t>& strand)
    : impl_(std::make_unique<Impl>(points, tangents, strand)) {}

StrandSampleIndex::~StrandSampleIndex() = default;

namespace {

// The queries of one leaf of the query index, searched together: one
// traversal of the target index serves all of them (consecutive Morton
// points are close, so they need mostly the same target leaves).
class QueryBatch {
 public:
  QueryBatch(const Tests& tests, const StrandSampleIndex::Impl& target, bool collect_strands)
      : tests_(tests), target_(target), collect_(collect_strands) {}

  void Reset(const PointIndex& queries, uint32_t begin, uint32_t end,
             const std::vector<Eigen::Vector3f>& tangents) {
    collectors_.clear();
    q_.clear();
    for (uint32_t slot = begin; slot < end; ++slot) {
      const Eigen::Vector3f& p = queries.point(slot);
      q_.push_back({p.x(), p.y(), p.z()});
      collectors_.emplace_back(tests_, tangents[queries.index(slot)], target_.tangents,
                               target_.strand, collect_, std::numeric_limits<float>::infinity());
    }
    UpdateRadius();
  }

  float Radius2() const { return radius2_; }

  void Leaf(const PointIndex& t, uint32_t begin, uint32_t end, const float* lo, const float* hi) {
    for (size_t i = 0; i < collectors_.size(); ++i) {
      MatchCollector& c = collectors_[i];
      const std::array<float, 3>& q = q_[i];
      float box2 = 0;
      for (int k = 0; k < 3; ++k) {
        const float g = std::max(std::max(lo[k] - q[k], q[k] - hi[k]), 0.0f);
        box2 += g * g;
      }
      if (box2 > c.Radius2()) continue;
      for (uint32_t s = begin; s < end; ++s) {
        const Eigen::Vector3f& p = t.point(s);
        const float dx = p.x() - q[0], dy = p.y() - q[1], dz = p.z() - q[2];
        float d2 = dx * dx;
        d2 += dy * dy;
        d2 += dz * dz;
        if (d2 <= c.Radius2()) c.Visit(d2, t.index(s));
      }
    }
    UpdateRadius();
  }

  const MatchCollector& collector(size_t i) const { return collectors_[i]; }

 private:
  void UpdateRadius() {
    radius2_ = -1.0f;
    for (const MatchCollector& c : collectors_) radius2_ = std::max(radius2_, c.Radius2());
  }

  const Tests& tests_;
  const StrandSampleIndex::Impl& target_;
  bool collect_;
  std::vector<MatchCollector> collectors_;
  std::vector<std::array<float, 3>> q_;
  float radius2_ = -1.0f;
};

}  // namespace

const PointIndex& StrandSampleIndex::points_index() const { return impl_->tree; }

SampleMatches MatchStrandSamples(const StrandSamples& query, const StrandSampleIndex& target,
                                 const SampleMatcherOptions& options, bool collect_strands) {
  const StrandSampleIndex query_index(query.points, query.tangents, query.strand);
  return MatchStrandSamples(query, query_index, target, options, collect_strands);
}

SampleMatches MatchStrandSamples(const StrandSamples& query, const StrandSampleIndex& query_index,
                                 const StrandSampleIndex& target,
                                 const SampleMatcherOptions& options, bool collect_strands) {
  const StrandSampleIndex::Impl& index = target.impl();
  const PointIndex& queries = query_index.points_index();
  HAIRLAB_CHECK(queries.size() == query.NumPoints(), "MatchStrandSamples: the query index has ",
                queries.size(), " points, the query ", query.NumPoints());
  const Tests tests = MakeTests(options);
  SampleMatches out;
  const int64_t n = query.NumPoints();
  out.flags.assign(n, 0);
  out.nearest_m.assign(n, std::numeric_limits<float>::infinity());
  if (options.collect_nearest_index) out.nearest_index.assign(n, 0);
  if (collect_strands) out.best_strand_share.assign(query.NumStrands(), 0.0f);
  if (index.points.empty() || n == 0) return out;
  std::vector<int32_t> match(collect_strands ? n : 0, -1);
  ParallelForRange(0, queries.num_leaves(), 16, [&](int64_t l_begin, int64_t l_end) {
    QueryBatch batch(tests, index, collect_strands);
    for (int64_t l = l_begin; l < l_end; ++l) {
      const uint32_t begin = queries.leaf_begin(l), end = queries.leaf_end(l);
      batch.Reset(queries, begin, end, query.tangents);
      index.tree.SearchBox(queries.leaf_lo(l), queries.leaf_hi(l), batch);
      for (uint32_t slot = begin; slot < end; ++slot) {
        const MatchCollector& c = batch.collector(slot - begin);
        const uint32_t i = queries.index(slot);
        out.flags[i] = c.flags();
        out.nearest_m[i] = c.nearest();
        if (options.collect_nearest_index) out.nearest_index[i] = c.nearest_index();
        if (collect_strands) match[i] = c.match_strand();
      }
    }
  });
  if (!collect_strands) return out;
  ParallelForRange(0, query.NumStrands(), 64, [&](int64_t s_begin, int64_t s_end) {
    std::vector<int32_t> strand_hits;
    for (int64_t s = s_begin; s < s_end; ++s) {
      strand_hits.clear();
      for (int64_t i = query.offsets[s]; i < query.offsets[s + 1]; ++i)
        if (match[i] >= 0) strand_hits.push_back(match[i]);
      if (strand_hits.empty()) continue;
      std::sort(strand_hits.begin(), strand_hits.end());
      int64_t best = 0;
      for (size_t a = 0; a < strand_hits.size();) {
        size_t b = a;
        while (b < strand_hits.size() && strand_hits[b] == strand_hits[a]) ++b;
        best = std::max<int64_t>(best, b - a);
        a = b;
      }
      out.best_strand_share[s] =
          static_cast<float>(static_cast<double>(best) / (query.offsets[s + 1] - query.offsets[s]));
    }
  });
  return out;
}

}  // namespace hairlab
