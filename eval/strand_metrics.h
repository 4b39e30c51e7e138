// 3D strand metrics of a predicted strand set against the true strands, the
// field's protocol (docs/metrics.md):
//
// - Both sets are resampled at equal arc length (1 mm by default) and every
//   sample carries its unit tangent (central differences of the samples).
// - A predicted sample is matched at a threshold (d, theta) when some true
//   sample lies within d and its undirected tangent angle is below theta;
//   precision is the matched share of predicted samples, recall the matched
//   share of true samples (the same test the other way), F1 their harmonic
//   mean. Thresholds 2mm_20deg, 3mm_30deg, 4mm_40deg and 4mm_90deg; the last is
//   distance-only. The directed variant compares root-to-tip tangents (angle in
//   [0, 180)), so a strand stored tip first fails it; at 90 degrees it asks for
//   the same general direction (dot > 0).
// - Recall and F1 against the visible true samples: a true sample is visible
//   when the nearest original true point along its strand (by arc length) is
//   seen by any sensor (truth/visibility.bin).
// - Mean and median nearest distance both ways (mm), position only.
// - Strand consistency: for each true strand, the largest share of its samples
//   matched (at `consistency_threshold`, 3mm_30deg) by one single predicted
//   strand; the plain mean over true strands. A true sample is matched by the
//   strand of its nearest predicted sample that passes the threshold (ties:
//   the lower strand index), so every strand cut in two scores 0.5.
// - True length covered: the share of true length (each sample weighted by
//   the arc length it stands for, half of each adjacent interval) that lies
//   within `coverage_distance_mm` (3 mm) of some predicted sample, any tangent.
//   Distance-only on purpose: it says where hair is present at all, which
//   recall at 3mm_30deg (the tangent-aware version) does not separate out.
//
// Undefined values are std::nullopt (JSON null), never 0 or 1: precision,
// the pred-to-true and true-to-pred distances of an empty prediction; visible
// recall without visibility or with no visible true sample. An empty truth is
// an error. Counts report the input strands and the resampled samples.
//
// Matching is exact (eval/point_matcher.h): a bounding-volume hierarchy
// search per query whose radius shrinks to what the still-unsatisfied tests
// need (and to the nearest distance found so far), so dense hair costs no
// more than it must; queries run in parallel (ParallelFor) and the result
// does not depend on the thread count.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/hair.h"
#include "core/json_io.h"

namespace hairlab {

struct MatchThreshold {
  const char* key;
  double distance_mm;
  double angle_deg;  // >= 90: distance-only (undirected)
};
inline constexpr int kNumThresholds = 4;
inline constexpr std::array<MatchThreshold, kNumThresholds> kMatchThresholds = {{
    {"2mm_20deg", 2.0, 20.0},
    {"3mm_30deg", 3.0, 30.0},
    {"4mm_40deg", 4.0, 40.0},
    {"4mm_90deg", 4.0, 90.0},
}};
// Index of a threshold key in kMatchThresholds, -1 if unknown.
int MatchThresholdIndex(const std::string& key);

struct StrandMetricsOptions {
  bool enabled = true;
  double resample_step_mm = 1.0;  // docs/metrics.md
  std::string consistency_threshold = "3mm_30deg";  // the middle threshold
  double coverage_distance_mm = 3.0;                // the middle threshold's distance

  template <class V>
  void Fields(V& v) {
    v("enabled", enabled, "compute the 3D strand metrics");
    v("resample_step_mm", resample_step_mm, "arc-length step of both sets' samples, mm");
    v("consistency_threshold", consistency_threshold,
      "threshold key at which strand consistency counts a sample as matched");
    v("coverage_distance_mm", coverage_distance_mm,
      "true_length_covered: a true sample within this distance of any predicted sample");
  }
  void Check() const;
};

// Strands resampled at equal arc length with unit tangents, flat.
struct StrandSamples {
  std::vector<Eigen::Vector3f> points;
  std::vector<Eigen::Vector3f> tangents;  // unit, root to tip
  std::vector<float> weights;             // arc length each sample stands for, metres
  std::vector<int32_t> strand;            // index of the input strand
  std::vector<uint8_t> flag;              // input point flag carried over (see below)
  std::vector<int64_t> offsets{0};        // per scored strand

  // strand has one entry per sample even where points and tangents were
  // released (a StrandMetricsTruth's: its index holds them).
  int64_t NumPoints() const { return static_cast<int64_t>(strand.size()); }
  int64_t NumStrands() const { return static_cast<int64_t>(offsets.size()) - 1; }
};

// Samples at arc lengths 0, step, 2 step, ... and the strand's end when more
// than a tenth of a step remains. Strands with fewer than two points or zero
// length are skipped. `point_flags` (empty, or one per input point): each
// sample takes the flag of the nearest input point along its strand.
StrandSamples SampleStrands(const HairModel& hair, double step_m,
                            std::span<const uint8_t> point_flags = {});

struct StrandMetrics {
  using Value = std::optional<double>;
  using PerThreshold = std::array<Value, kNumThresholds>;

  PerThreshold precision, recall, recall_visible, f1, f1_visible;
  PerThreshold directed_precision, directed_recall, directed_f1;
  Value mean_error_pred_to_true_mm, mean_error_true_to_pred_mm;
  Value median_error_pred_to_true_mm, median_error_true_to_pred_mm;
  Value strand_consistency;
  Value true_length_covered;
  int64_t pred_strands = 0, true_strands = 0;  // input strands
  int64_t pred_points = 0, true_points = 0;    // resampled samples
  int64_t visible_true_points = -1;            // -1: no visibility given
  // Length statistics of the input strands, mm.
  double pred_mean_length_mm = 0, pred_median_length_mm = 0, pred_total_length_mm = 0;
  double true_mean_length_mm = 0, true_median_length_mm = 0, true_total_length_mm = 0;
  double seconds = 0;

  // The keys of docs/formats.md (strands.*), plus "length_mm" statistics.
  Json ToJson() const;
  std::string BriefReport() const;
};

class StrandSampleIndex;  // eval/point_matcher.h

// The truth side of the metrics, resampled and indexed once, so that scoring
// several predictions against one truth (a reconstruction and its null model,
// perturbed copies, a sweep's points) costs only their own queries: on the
// default scene the truth is 9M samples, whose resampling and index take
// longer than scoring a reconstruction's guides against them.
class StrandMetricsTruth {
 public:
  // `visible`: empty, or one entry per true input point, non-zero when some
  // sensor sees it. Throws Error when the truth has no scorable strand or the
  // visibility has the wrong size. Keeps no reference to `truth`.
  StrandMetricsTruth(const HairModel& truth, std::span<const uint8_t> visible,
                     const StrandMetricsOptions& options = {});
  ~StrandMetricsTruth();
  StrandMetricsTruth(const StrandMetricsTruth&) = delete;
  StrandMetricsTruth& operator=(const StrandMetricsTruth&) = delete;

  // The samples without points and tangents (released: index() holds them);
  // weights, strand ids, flags and offsets as SampleStrands made them.
  const StrandSamples& samples() const { return samples_; }
  const StrandSampleIndex& index() const { return *index_; }
  double resample_step_mm() const { return resample_step_mm_; }
  bool has_visibility() const { return has_visibility_; }
  int64_t num_strands() const { return num_strands_; }
  double mean_length_mm() const { return mean_length_mm_; }
  double median_length_mm() const { return median_length_mm_; }
  double total_length_mm() const { return total_length_mm_; }

 private:
  StrandSamples samples_;
  std::unique_ptr<StrandSampleIndex> index_;
  double resample_step_mm_ = 0;
  bool has_visibility_ = false;
  int64_t num_strands_ = 0;
  double mean_length_mm_ = 0, median_length_mm_ = 0, total_length_mm_ = 0;
};

// Scores `pred` against a prepared truth. `options.resample_step_mm` must be
// the one the truth was prepared with (else Error).
StrandMetrics ComputeStrandMetrics(const HairModel& pred, const StrandMetricsTruth& truth,
                                   const StrandMetricsOptions& options = {});

// The same, preparing the truth for this one call.
StrandMetrics ComputeStrandMetrics(const HairModel& pred, const HairModel& truth,
                                   std::span<const uint8_t> truth_visible,
                                   const StrandMetricsOptions& options = {});

// nullopt -> null.
Json OptionalToJson(const std::optional<double>& value);

}  // namespace hairlab
