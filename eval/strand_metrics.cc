#include "eval/strand_metrics.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <utility>

#include "core/error.h"
#include "core/math.h"
#include "core/parallel.h"
#include "eval/point_matcher.h"

namespace hairlab {

int MatchThresholdIndex(const std::string& key) {
  for (int k = 0; k < kNumThresholds; ++k)
    if (key == kMatchThresholds[k].key) return k;
  return -1;
}

void StrandMetricsOptions::Check() const {
  HAIRLAB_CHECK(std::isfinite(resample_step_mm) && resample_step_mm >= 0.01 &&
                    resample_step_mm <= 100,
                "resample_step_mm must be in [0.01, 100] mm, got ", resample_step_mm);
  HAIRLAB_CHECK(MatchThresholdIndex(consistency_threshold) >= 0,
                "consistency_threshold must be one of 2mm_20deg, 3mm_30deg, 4mm_40deg, "
                "4mm_90deg, got '",
                consistency_threshold, "'");
  HAIRLAB_CHECK(std::isfinite(coverage_distance_mm) && coverage_distance_mm > 0 &&
                    coverage_distance_mm <= 1000,
                "coverage_distance_mm must be in (0, 1000] mm, got ", coverage_distance_mm);
}

Json OptionalToJson(const std::optional<double>& value) {
  if (!value || !std::isfinite(*value)) return Json(nullptr);
  return Json(*value);
}

namespace {

// Arc lengths of one strand's samples (see SampleStrands); `cum` is scratch.
// Empty when the strand is skipped (fewer than two points, zero length).
void StrandSampleArcs(const HairModel& hair, int64_t s, double step_m, std::vector<double>* cum,
                      std::vector<double>* arc) {
  arc->clear();
  const int64_t n = hair.StrandSize(s);
  if (n < 2) return;
  const int64_t o = hair.offsets[s];
  cum->assign(n, 0.0);
  for (int64_t k = 1; k < n; ++k)
    (*cum)[k] =
        (*cum)[k - 1] + (hair.points[o + k] - hair.points[o + k - 1]).cast<double>().norm();
  const double total = (*cum)[n - 1];
  if (!(total > 0)) return;
  const double tol = 1e-9 * step_m;
  for (int64_t k = 0;; ++k) {
    const double target = static_cast<double>(k) * step_m;
    if (target > total + tol) break;
    arc->push_back(std::min(target, total));
  }
  if (total - arc->back() > 0.1 * step_m || arc->size() < 2) arc->push_back(total);
}

}  // namespace

StrandSamples SampleStrands(const HairModel& hair, double step_m,
                            std::span<const uint8_t> point_flags) {
  HAIRLAB_CHECK(std::isfinite(step_m) && step_m > 0, "SampleStrands: step must be positive, got ",
                step_m, " m");
  HAIRLAB_CHECK(point_flags.empty() || static_cast<int64_t>(point_flags.size()) == hair.NumPoints(),
                "SampleStrands: ", point_flags.size(), " point flags for ", hair.NumPoints(),
                " points");
  // Two passes over the strands, each in parallel: count every strand's
  // samples, then fill them in place. Each strand's arithmetic is the same as
  // in one sequential pass, so the samples do not depend on the thread count
  // (the truth's 9M samples were a tenth of an evaluation, sequentially).
  const int64_t num_strands = hair.NumStrands();
  std::vector<int64_t> first(num_strands + 1, 0);
  ParallelForRange(0, num_strands, 256, [&](int64_t b, int64_t e) {
    std::vector<double> cum, arc;
    for (int64_t s = b; s < e; ++s) {
      StrandSampleArcs(hair, s, step_m, &cum, &arc);
      first[s + 1] = static_cast<int64_t>(arc.size());
    }
  });
  StrandSamples out;
  for (int64_t s = 0; s < num_strands; ++s) {
    if (first[s + 1] > 0) out.offsets.push_back(out.offsets.back() + first[s + 1]);
    first[s + 1] += first[s];
  }
  const size_t total_samples = static_cast<size_t>(first[num_strands]);
  out.points.resize(total_samples);
  out.tangents.resize(total_samples);
  out.weights.resize(total_samples);
  out.strand.resize(total_samples);
  out.flag.resize(total_samples);
  ParallelForRange(0, num_strands, 256, [&](int64_t b, int64_t e) {
    std::vector<double> cum, arc;
    for (int64_t s = b; s < e; ++s) {
      if (first[s + 1] == first[s]) continue;
      StrandSampleArcs(hair, s, step_m, &cum, &arc);
      const int64_t n = hair.StrandSize(s);
      const int64_t o = hair.offsets[s];
      const size_t begin = static_cast<size_t>(first[s]);
      int64_t seg = 0;
      for (size_t i = 0; i < arc.size(); ++i) {
        const double target = arc[i];
        while (seg < n - 2 && cum[seg + 1] < target) ++seg;
        const double len = cum[seg + 1] - cum[seg];
        const double t = len > 0 ? std::clamp((target - cum[seg]) / len, 0.0, 1.0) : 0.0;
        const Eigen::Vector3d p = hair.points[o + seg].cast<double>() * (1 - t) +
                                  hair.points[o + seg + 1].cast<double>() * t;
        out.points[begin + i] = p.cast<float>();
        out.strand[begin + i] = static_cast<int32_t>(s);
        out.flag[begin + i] = point_flags.empty() ? 0 : point_flags[o + seg + (t < 0.5 ? 0 : 1)];
      }
      const size_t m = arc.size();
      for (size_t i = 0; i < m; ++i) {
        const size_t a = begin + (i > 0 ? i - 1 : 0);
        const size_t c = begin + std::min(i + 1, m - 1);
        Eigen::Vector3f d = out.points[c] - out.points[a];
        const float norm = d.norm();
        out.tangents[begin + i] = norm > 0 ? Eigen::Vector3f(d / norm) : Eigen::Vector3f::Zero();
        const double before = i > 0 ? arc[i] - arc[i - 1] : 0.0;
        const double after = i + 1 < m ? arc[i + 1] - arc[i] : 0.0;
        out.weights[begin + i] = static_cast<float>(0.5 * (before + after));
      }
    }
  });
  return out;
}

namespace {

std::optional<double> Ratio(double num, double den) {
  if (!(den > 0)) return std::nullopt;
  return num / den;
}

std::optional<double> F1(const std::optional<double>& p, const std::optional<double>& r) {
  if (!p || !r) return std::nullopt;
  if (*p + *r <= 0) return 0.0;
  return 2 * *p * *r / (*p + *r);
}

void LengthStats(const HairModel& hair, double* mean_mm, double* median_mm, double* total_mm) {
  std::vector<double> lengths = hair.StrandLengths();
  double total = 0;
  for (double l : lengths) total += l;
  *total_mm = total * 1e3;
  *mean_mm = lengths.empty() ? 0.0 : total * 1e3 / lengths.size();
  if (lengths.empty()) {
    *median_mm = 0;
    return;
  }
  std::sort(lengths.begin(), lengths.end());
  const size_t n = lengths.size();
  *median_mm = 1e3 * (n % 2 ? lengths[n / 2] : 0.5 * (lengths[n / 2 - 1] + lengths[n / 2]));
}

Json PerThresholdToJson(const StrandMetrics::PerThreshold& values) {
  Json j = Json::object();
  for (int k = 0; k < kNumThresholds; ++k) j[kMatchThresholds[k].key] = OptionalToJson(values[k]);
  return j;
}

}  // namespace

StrandMetricsTruth::StrandMetricsTruth(const HairModel& truth, std::span<const uint8_t> visible,
                                       const StrandMetricsOptions& options) {
  options.Check();
  HAIRLAB_CHECK(truth.NumStrands() > 0, "the true strand set is empty: nothing to score against");
  HAIRLAB_CHECK(visible.empty() || static_cast<int64_t>(visible.size()) == truth.NumPoints(),
                "truth visibility has ", visible.size(), " entries for ", truth.NumPoints(),
                " true points");
  resample_step_mm_ = options.resample_step_mm;
  has_visibility_ = !visible.empty();
  num_strands_ = truth.NumStrands();
  LengthStats(truth, &mean_length_mm_, &median_length_mm_, &total_length_mm_);
  samples_ = SampleStrands(truth, resample_step_mm_ * 1e-3, visible);
  HAIRLAB_CHECK(samples_.NumPoints() > 0,
                "the true strand set has no strand of positive length: nothing to score against");
  // The index keeps its own copy of the points and tangents (in its order).
  index_ = std::make_unique<StrandSampleIndex>(std::move(samples_.points),
                                               std::move(samples_.tangents), samples_.strand);
}

StrandMetricsTruth::~StrandMetricsTruth() = default;

StrandMetrics ComputeStrandMetrics(const HairModel& pred, const HairModel& truth,
                                   std::span<const uint8_t> truth_visible,
                                   const StrandMetricsOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const StrandMetricsTruth prepared(truth, truth_visible, options);
  StrandMetrics m = ComputeStrandMetrics(pred, prepared, options);
  m.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return m;
}

StrandMetrics ComputeStrandMetrics(const HairModel& pred, const StrandMetricsTruth& truth,
                                   const StrandMetricsOptions& options) {
  options.Check();
  HAIRLAB_CHECK(options.resample_step_mm == truth.resample_step_mm(),
                "strands.resample_step_mm is ", options.resample_step_mm,
                " but the truth was resampled at ", truth.resample_step_mm(), " mm");
  const auto start = std::chrono::steady_clock::now();
  const double step = options.resample_step_mm * 1e-3;
  StrandMetrics m;
  m.pred_strands = pred.NumStrands();
  m.true_strands = truth.num_strands();
  LengthStats(pred, &m.pred_mean_length_mm, &m.pred_median_length_mm, &m.pred_total_length_mm);
  m.true_mean_length_mm = truth.mean_length_mm();
  m.true_median_length_mm = truth.median_length_mm();
  m.true_total_length_mm = truth.total_length_mm();

  const StrandSamples ps = SampleStrands(pred, step);
  const StrandSamples& ts = truth.samples();
  m.pred_points = ps.NumPoints();
  m.true_points = ts.NumPoints();

  SampleMatcherOptions mo;
  mo.coverage_distance_m = options.coverage_distance_mm * 1e-3;
  mo.consistency_threshold = MatchThresholdIndex(options.consistency_threshold);
  SampleMatches pm, tm;
  {
    const StrandSampleIndex pred_index(ps.points, ps.tangents, ps.strand);
    pm = MatchStrandSamples(ps, pred_index, truth.index(), mo, /*collect_strands=*/false);
    tm = MatchStrandSamples(ts, truth.index(), pred_index, mo, /*collect_strands=*/true);
  }

  // Precision: predicted samples matched by the truth.
  std::array<int64_t, 2 * kNumThresholds> pred_hits{}, true_hits{}, visible_hits{};
  for (uint16_t f : pm.flags)
    for (int k = 0; k < 2 * kNumThresholds; ++k) pred_hits[k] += (f >> k) & 1;
  int64_t visible = 0;
  double covered = 0, total_weight = 0;
  for (int64_t i = 0; i < ts.NumPoints(); ++i) {
    const uint16_t f = tm.flags[i];
    const bool vis = ts.flag[i] != 0;
    visible += vis;
    for (int k = 0; k < 2 * kNumThresholds; ++k) {
      true_hits[k] += (f >> k) & 1;
      visible_hits[k] += vis && ((f >> k) & 1);
    }
    total_weight += ts.weights[i];
    if (f & kCoverageBit) covered += ts.weights[i];
  }
  const bool has_visibility = truth.has_visibility();
  m.visible_true_points = has_visibility ? visible : -1;
  for (int k = 0; k < kNumThresholds; ++k) {
    m.precision[k] = Ratio(pred_hits[k], m.pred_points);
    m.recall[k] = Ratio(true_hits[k], m.true_points);
    m.f1[k] = F1(m.precision[k], m.recall[k]);
    if (has_visibility) m.recall_visible[k] = Ratio(visible_hits[k], visible);
    m.f1_visible[k] = F1(m.precision[k], m.recall_visible[k]);
    const int d = kNumThresholds + k;
    m.directed_precision[k] = Ratio(pred_hits[d], m.pred_points);
    m.directed_recall[k] = Ratio(true_hits[d], m.true_points);
    m.directed_f1[k] = F1(m.directed_precision[k], m.directed_recall[k]);
  }
  if (m.pred_points > 0) {
    double sp = 0, st = 0;
    for (float d : pm.nearest_m) sp += d;
    for (float d : tm.nearest_m) st += d;
    m.mean_error_pred_to_true_mm = 1e3 * sp / m.pred_points;
    m.mean_error_true_to_pred_mm = 1e3 * st / m.true_points;
    // The distances are not needed after: their medians reorder them in place.
    m.median_error_pred_to_true_mm = 1e3 * Median(std::move(pm.nearest_m));
    m.median_error_true_to_pred_mm = 1e3 * Median(std::move(tm.nearest_m));
  }
  m.true_length_covered = Ratio(covered, total_weight);
  double consistency = 0;
  for (int64_t s = 0; s < ts.NumStrands(); ++s)
    consistency += static_cast<double>(tm.best_strand_share[s]);
  m.strand_consistency = consistency / ts.NumStrands();
  m.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return m;
}

Json StrandMetrics::ToJson() const {
  Json j = Json::object();
  j["precision"] = PerThresholdToJson(precision);
  j["recall"] = PerThresholdToJson(recall);
  j["recall_visible"] = PerThresholdToJson(recall_visible);
  j["f1"] = PerThresholdToJson(f1);
  j["f1_visible"] = PerThresholdToJson(f1_visible);
  j["directed"] = {{"precision", PerThresholdToJson(directed_precision)},
                   {"recall", PerThresholdToJson(directed_recall)},
                   {"f1", PerThresholdToJson(directed_f1)}};
  j["mean_error_mm"] = {{"pred_to_true", OptionalToJson(mean_error_pred_to_true_mm)},
                        {"true_to_pred", OptionalToJson(mean_error_true_to_pred_mm)}};
  j["median_error_mm"] = {{"pred_to_true", OptionalToJson(median_error_pred_to_true_mm)},
                          {"true_to_pred", OptionalToJson(median_error_true_to_pred_mm)}};
  j["strand_consistency"] = OptionalToJson(strand_consistency);
  j["true_length_covered"] = OptionalToJson(true_length_covered);
  j["counts"] = {{"pred_strands", pred_strands},
                 {"true_strands", true_strands},
                 {"pred_points", pred_points},
                 {"true_points", true_points}};
  j["length_mm"] = {{"pred_mean", pred_mean_length_mm},     {"pred_median", pred_median_length_mm},
                    {"pred_total", pred_total_length_mm},   {"true_mean", true_mean_length_mm},
                    {"true_median", true_median_length_mm}, {"true_total", true_total_length_mm}};
  return j;
}

std::string StrandMetrics::BriefReport() const {
  auto fmt = [](const std::optional<double>& v) -> std::string {
    if (!v) return "null";
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.3f", *v);
    return buf;
  };
  return StrCat("strand metrics: ", pred_strands, " predicted strands (", pred_points,
                " samples) vs ", true_strands, " true (", true_points, "); 3mm_30deg P ",
                fmt(precision[1]), " R ", fmt(recall[1]), " F1 ", fmt(f1[1]), "; mean error ",
                fmt(mean_error_pred_to_true_mm), " / ", fmt(mean_error_true_to_pred_mm),
                " mm; consistency ", fmt(strand_consistency), "; ", seconds, " s");
}

}  // namespace hairlab
