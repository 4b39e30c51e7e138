// The neighbour queries behind the strand metrics (eval/strand_metrics.h):
// for every query sample, which of the match tests (kMatchThresholds,
// undirected and directed, and the coverage distance) some target sample
// passes, its nearest target distance, and optionally the target strand it is
// assigned to for strand consistency.
//
// One nanoflann KD-tree search per query sample with a result set whose
// search radius is max(the largest radius a still-unsatisfied test needs, the
// nearest distance so far): once a test passes it stops widening the search,
// so a sample in dense hair looks at a handful of neighbours instead of every
// sample within 4 mm. The answers are exact (no approximate search): a test
// fails only after every target within its radius was seen.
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

// A KD-tree over target samples; keeps references to the vectors given.
class StrandSampleIndex {
 public:
  StrandSampleIndex(const std::vector<Eigen::Vector3f>& points,
             const std::vector<Eigen::Vector3f>& tangents, const std::vector<int32_t>& strand);
  ~StrandSampleIndex();
  StrandSampleIndex(const StrandSampleIndex&) = delete;
  StrandSampleIndex& operator=(const StrandSampleIndex&) = delete;

  struct Impl;
  const Impl& impl() const { return *impl_; }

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
  std::vector<float> best_strand_share; // per query strand (collect_strands only)
};

SampleMatches MatchStrandSamples(const StrandSamples& query, const StrandSampleIndex& target,
                         const SampleMatcherOptions& options, bool collect_strands);

}  // namespace hairlab
