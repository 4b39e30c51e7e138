#include "eval/point_matcher.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <nanoflann.hpp>

#include "core/math.h"
#include "core/parallel.h"

namespace hairlab {
namespace {

struct CloudAdaptor {
  const std::vector<Eigen::Vector3f>* points;
  size_t kdtree_get_point_count() const { return points->size(); }
  float kdtree_get_pt(size_t i, size_t d) const { return (*points)[i][d]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};

using KdTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, CloudAdaptor>,
                                        CloudAdaptor, 3, uint32_t>;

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

// nanoflann result set (the RadiusResultSet interface). Its worstDist() is the
// search radius (squared), shrinking as tests pass; see point_matcher.h.
class MatchCollector {
 public:
  using DistanceType = float;
  using IndexType = uint32_t;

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

  bool full() const { return true; }
  size_t size() const { return 0; }
  float worstDist() const { return worst_; }

  bool addPoint(float d2, uint32_t index) {
    if (d2 < best_) {
      best_ = d2;
      best_index_ = index;
      limit_ = std::min(limit_, d2);
      worst_ = std::max(needed_, limit_);
    }
    if (d2 > needed_) return true;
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
    return true;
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
    // nanoflann offers only d2 < worstDist(); a target exactly at a radius counts.
    needed_ = flags_ == kAllTests && !collect_
                  ? -1.0f
                  : std::nextafter(need, std::numeric_limits<float>::infinity());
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
  CloudAdaptor adaptor;
  KdTree tree;

  Impl(const std::vector<Eigen::Vector3f>& p, const std::vector<Eigen::Vector3f>& t,
       const std::vector<int32_t>& s)
      : points(p),
        tangents(t),
        strand(s),
        adaptor{&points},
        tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16)) {}
};

StrandSampleIndex::StrandSampleIndex(const std::vector<Eigen::Vector3f>& points,
                       const std::vector<Eigen::Vector3f>& tangents,
                       const std::vector<int32_t>& strand)
    : impl_(std::make_unique<Impl>(points, tangents, strand)) {}

StrandSampleIndex::~StrandSampleIndex() = default;

SampleMatches MatchStrandSamples(const StrandSamples& query, const StrandSampleIndex& target,
                         const SampleMatcherOptions& options, bool collect_strands) {
  const StrandSampleIndex::Impl& index = target.impl();
  const Tests tests = MakeTests(options);
  SampleMatches out;
  const int64_t n = query.NumPoints();
  out.flags.assign(n, 0);
  out.nearest_m.assign(n, std::numeric_limits<float>::infinity());
  if (options.collect_nearest_index) out.nearest_index.assign(n, 0);
  if (collect_strands) out.best_strand_share.assign(query.NumStrands(), 0.0f);
  if (index.points.empty()) return out;
  const nanoflann::SearchParams params(32, 0.0f, false);
  constexpr float kInf = std::numeric_limits<float>::infinity();
  ParallelForRange(0, query.NumStrands(), 8, [&](int64_t s_begin, int64_t s_end) {
    std::vector<int32_t> strand_hits;
    uint32_t previous_nearest = 0;
    for (int64_t s = s_begin; s < s_end; ++s) {
      strand_hits.clear();
      for (int64_t i = query.offsets[s]; i < query.offsets[s + 1]; ++i) {
        // Consecutive samples of a strand are a step apart, so the previous
        // sample's nearest target is within (its distance + the step) of this
        // one: starting the search at this sample's distance to it (slightly
        // widened against rounding) keeps a sample far from every target (most
        // true samples against a sparse prediction) from opening half the
        // tree. The answer is the same exact nearest.
        float bound2 = kInf;
        if (i > query.offsets[s]) {
          const float d2 = (query.points[i] - index.points[previous_nearest]).squaredNorm();
          bound2 = d2 * (1 + 1e-5f) + 1e-12f;
        }
        auto search = [&](float limit2) {
          MatchCollector collector(tests, query.tangents[i], index.tangents, index.strand,
                                   collect_strands, limit2);
          index.tree.findNeighbors(collector, query.points[i].data(), params);
          if (!collector.found()) return false;
          out.flags[i] = collector.flags();
          out.nearest_m[i] = collector.nearest();
          if (options.collect_nearest_index) out.nearest_index[i] = collector.nearest_index();
          previous_nearest = collector.nearest_index();
          if (collector.match_strand() >= 0) strand_hits.push_back(collector.match_strand());
          return true;
        };
        // Rounding beating the margin would leave nothing found: search again unbounded.
        if (!search(bound2)) search(kInf);
      }
      if (!collect_strands || strand_hits.empty()) continue;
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
