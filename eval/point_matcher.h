// The neighbour queries behind the strand metrics (eval/strand_metrics.h):
// for every query sample, which of the match tests (kMatchThresholds,
// undirected and directed, and the coverage distance) some target sample
// passes, its nearest target distance, and optionally the target strand it is
// assigned to for strand consistency.
//
// Both sets are indexed by eval/point_index.h. The queries are searched a
// leaf of their own index at a time (two against a sparser target: a few
// Morton-adjacent samples, one traversal of the target index for all of
// them); each query keeps a search radius of max(the largest radius a
// still-unsatisfied test needs, the nearest distance so far): once a test
// passes it stops widening the search, so a sample in dense hair looks at a
// handful of neighbours instead of every sample within 4 mm, and beyond the
// nearest a target leaf is scanned only for the tests its tangents (their
// box) can pass. Each target leaf is scanned four samples at a time (vector
// arithmetic lane by lane as the scalar code computes it). The answers are
// exact (no approximate search): a test fails only after every target
// within its radius that could pass it was seen, and ties of the nearest go
// to the lower target index, so nothing depends on the order of the search
// or the thread count.
//
// For strand consistency each query sample is assigned to the strand of its
// nearest target sample that passes the consistency threshold (ties: the
// lower strand index), and a query strand's share is the largest number of
// its samples assigned to one target strand over its sample count. Assigning
// to the nearest (rather than to every strand within reach) is what makes a
// strand cut in two score 0.5, not 0.5 plus the matching radius' overlap.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "eval/strand_metrics.h"

namespace hairlab {

// Bits of SampleMatches::flags: k (undirected threshold k), kNumThresholds + k
// (directed threshold k), kCoverageBit (a target within the coverage distance).
inline constexpr int kCoverageShift = 2 * kNumThresholds;
inline constexpr uint16_t kCoverageBit = 1u << kCoverageShift;

// The index over a set of samples: their points and tangents copied in the
// index's order (the vectors given may be released after); keeps a
// reference to the strand ids, which must outlive it.
class PointIndex;  // eval/point_index.h

class StrandSampleIndex {
 public:
  StrandSampleIndex(const std::vector<Eigen::Vector3f>& points,
             const std::vector<Eigen::Vector3f>& tangents, const std::vector<int32_t>& strand);
  // The same, emptying `points` and `tangents` as soon as each is copied (a
  // truth's 30M samples hold 720 MB in the two).
  StrandSampleIndex(std::vector<Eigen::Vector3f>&& points, std::vector<Eigen::Vector3f>&& tangents,
                    const std::vector<int32_t>& strand);
  ~StrandSampleIndex();
  StrandSampleIndex(const StrandSampleIndex&) = delete;
  StrandSampleIndex& operator=(const StrandSampleIndex&) = delete;

  struct Impl;
  const Impl& impl() const { return *impl_; }
  const PointIndex& points_index() const;

 private:
  std::unique_ptr<Impl> impl_;
};

struct SampleMatcherOptions {
  double coverage_distance_m = 3e-3;
  int consistency_threshold = 1;  // index into kMatchThresholds
  bool collect_nearest_index = false;  // fill SampleMatches::nearest_index
};

struct SampleMatches {
  std::vector<uint16_t> flags;          // per query sample
  std::vector<float> nearest_m;         // per query sample; +inf when the target is empty
  std::vector<uint32_t> nearest_index;  // per query sample, into the target (collect_nearest_index)
  std::vector<Eigen::Vector3f> nearest_tangent;  // that target's tangent (collect_nearest_index)
  std::vector<float> best_strand_share; // per query strand (collect_strands only)
};

// `query_index`: an index over query.points (the queries are searched a leaf
// of it at a time); without it, one is built for the call.
SampleMatches MatchStrandSamples(const StrandSamples& query, const StrandSampleIndex& query_index,
                                 const StrandSampleIndex& target,
                                 const SampleMatcherOptions& options, bool collect_strands);
SampleMatches MatchStrandSamples(const StrandSamples& query, const StrandSampleIndex& target,
                                 const SampleMatcherOptions& options, bool collect_strands);

}  // namespace hairlab
