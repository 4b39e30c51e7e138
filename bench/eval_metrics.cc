// bench_eval_metrics: the 3D strand metrics on dense hair (target: a
// 1M-sample prediction against 1M true samples in at most 2 s on the 2-core
// machine).
//
// The wig is synthetic and dense like real hair (bench/dense_wig.h): 5000
// strands of 200 mm; the prediction is the truth with 1 mm smooth jitter
// (eval/perturb.h), so most queries find a match at once and many fail only
// after a full 2 mm search, as in a real evaluation.
//
// With HAIRLAB_EVAL_CAPTURE=<capture folder> the benchmark BM_PerturbedTruth
// also scores that capture's truth against perturbed copies of itself (1 mm
// jitter; 5 % of strands dropped; 3 cm pieces; only its visible runs, the
// ceiling of a surface method, and those runs cut down to 100 m) and against
// the null model (eval/null_model.h) of the same strand count and lengths,
// and prints the table to stdout once (the scale table).
//
// Evaluation speed on that capture (what every sweep point pays), before and after in one run, medians of 3 (CPU = the whole
// process, TBB workers included):
//   BM_SampleTruth/0 and /1: the truth's resampling, the single-threaded
//     pass (kept below as SampleStrandsSequential) against SampleStrands'
//     parallel two-pass fill; the first run checks that both give the same
//     samples bit for bit (else the benchmark fails).
//   BM_NullModelDepth/0 and /1: the null model's depth frames, through
//     ReadSensorFrames (which decodes color, IR and mask too) against depth.png
//     alone.
//   BM_LoadTruthCapture: the whole truth load (strands, visibility, images,
//     resampled and indexed truth).
//   BM_EvaluateReconstruction/0 and /1 (also HAIRLAB_EVAL_RECON=<a
//     reconstruction folder of that capture>): `hairlab evaluate --recon`
//     without and with the null model.
// Threads: HAIRLAB_BENCH_THREADS (default: all cores).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <benchmark/benchmark.h>

#include "bench/common.h"
#include "bench/dense_wig.h"
#include "core/capture.h"
#include "core/hair.h"
#include "core/image_io.h"
#include "core/json_io.h"
#include "core/parallel.h"
#include "eval/evaluate.h"
#include "eval/perturb.h"
#include "eval/strand_metrics.h"

namespace hairlab {
namespace {

void BM_StrandMetrics1M(benchmark::State& state) {
  const HairModel truth = DenseWig(5000, 200, 1e-3);
  const HairModel pred = JitterStrands(truth, 1.0, 10.0, 3);
  StrandMetrics m;
  for (auto _ : state) {
    m = ComputeStrandMetrics(pred, truth, {});
    benchmark::DoNotOptimize(m);
  }
  state.counters["pred_points"] = static_cast<double>(m.pred_points);
  state.counters["true_points"] = static_cast<double>(m.true_points);
  state.counters["P_3mm_30deg"] = *m.precision[1];
  state.counters["R_3mm_30deg"] = *m.recall[1];
  state.counters["consistency"] = *m.strand_consistency;
}
BENCHMARK(BM_StrandMetrics1M)->Unit(benchmark::kMillisecond)->Iterations(3);

// The scale table (see the top of this file).
void BM_PerturbedTruth(benchmark::State& state) {
  const char* dir = std::getenv("HAIRLAB_EVAL_CAPTURE");
  if (dir == nullptr || *dir == '\0') {
    state.SkipWithError("set HAIRLAB_EVAL_CAPTURE to a synthetic capture folder");
    return;
  }
  EvaluateOptions options;
  const TruthCapture truth = LoadTruthCapture(dir, options);
  const HairModel& t = truth.truth.strands;
  struct Column {
    const char* name;
    Json strands;
  };
  std::vector<Column> columns;
  for (auto _ : state) {
    columns.clear();
    Json e = Json::object();
    EvaluateStrandSet(t, truth, options, &e);  // the truth itself, and the null model beside
    columns.push_back({"truth", e["strands"]});
    const Json null_model = e["null_model"];
    options.null_model.enabled = false;
    const HairModel visible = truth.visible.empty() ? HairModel() : VisibleRuns(t, truth.visible);
    const double visible_m = visible.TotalLength();
    const double budget_drop = visible_m > 100.0 ? 1.0 - 100.0 / visible_m : 0.0;
    const std::pair<const char*, HairModel> perturbed[] = {
        {"jitter_1mm", JitterStrands(t, 1.0, 10.0, 11)},
        {"drop_5pct", DropStrands(t, 0.05, 12)},
        {"cut_30mm", CutStrands(t, 30.0)},
        // Every visible true point, exactly: the ceiling of a surface method.
        {"visible_only", visible},
        // The same at a reconstruction's budget: visible runs of random strands
        // adding up to about 100 m, the guides' total length on `default` and
        // `wavy`. Its recall is what exact guides of that length could reach.
        {"visible_100m", DropStrands(visible, budget_drop, 13)},
    };
    for (const auto& [name, hair] : perturbed) {
      Json p = Json::object();
      EvaluateStrandSet(hair, truth, options, &p);
      columns.push_back({name, p["strands"]});
    }
    columns.push_back({"null_model", null_model});
  }
  auto value = [](const Json& block, const std::string& a, const std::string& b) -> std::string {
    const Json& v = b.empty() ? block[a] : block[a][b];
    if (v.is_null()) return "null";
    char buf[32];
    std::snprintf(buf, sizeof(buf), v.is_number_integer() ? "%.0f" : "%.3f", v.get<double>());
    return buf;
  };
  std::printf("\n%-36s", "metric");
  for (const auto& c : columns) std::printf(" %12s", c.name);
  std::printf("\n");
  std::vector<std::pair<std::string, std::string>> rows;
  for (const char* m : {"precision", "recall", "recall_visible", "f1"})
    for (const char* th : {"2mm_20deg", "3mm_30deg", "4mm_40deg", "4mm_90deg"}) rows.push_back({m, th});
  rows.push_back({"mean_error_mm", "pred_to_true"});
  rows.push_back({"mean_error_mm", "true_to_pred"});
  rows.push_back({"median_error_mm", "pred_to_true"});
  rows.push_back({"median_error_mm", "true_to_pred"});
  rows.push_back({"strand_consistency", ""});
  rows.push_back({"true_length_covered", ""});
  rows.push_back({"counts", "pred_strands"});
  rows.push_back({"counts", "pred_points"});
  rows.push_back({"counts", "true_points"});
  for (const auto& [a, b] : rows) {
    std::printf("%-36s", (b.empty() ? a : a + "." + b).c_str());
    for (const auto& c : columns) std::printf(" %12s", value(c.strands, a, b).c_str());
    std::printf("\n");
  }
  std::fflush(stdout);
}
BENCHMARK(BM_PerturbedTruth)->Unit(benchmark::kSecond)->Iterations(1);

// --- Evaluation speed on a capture (see the top of this file) ---

// SampleStrands in one sequential pass growing the vectors (its form before
// the two-pass fill), kept as the benchmark's "before" and as the reference the
// parallel version must equal.
StrandSamples SampleStrandsSequential(const HairModel& hair, double step_m,
                                      std::span<const uint8_t> point_flags) {
  StrandSamples out;
  out.points.reserve(hair.NumPoints());
  std::vector<double> cum;
  std::vector<double> arc;
  for (int64_t s = 0; s < hair.NumStrands(); ++s) {
    const int64_t n = hair.StrandSize(s);
    if (n < 2) continue;
    const int64_t o = hair.offsets[s];
    cum.assign(n, 0.0);
    for (int64_t k = 1; k < n; ++k)
      cum[k] = cum[k - 1] + (hair.points[o + k] - hair.points[o + k - 1]).cast<double>().norm();
    const double total = cum[n - 1];
    if (!(total > 0)) continue;
    arc.clear();
    const double tol = 1e-9 * step_m;
    for (int64_t k = 0;; ++k) {
      const double target = static_cast<double>(k) * step_m;
      if (target > total + tol) break;
      arc.push_back(std::min(target, total));
    }
    if (total - arc.back() > 0.1 * step_m || arc.size() < 2) arc.push_back(total);
    const size_t first = out.points.size();
    int64_t seg = 0;
    for (double target : arc) {
      while (seg < n - 2 && cum[seg + 1] < target) ++seg;
      const double len = cum[seg + 1] - cum[seg];
      const double t = len > 0 ? std::clamp((target - cum[seg]) / len, 0.0, 1.0) : 0.0;
      const Eigen::Vector3d p = hair.points[o + seg].cast<double>() * (1 - t) +
                                hair.points[o + seg + 1].cast<double>() * t;
      out.points.push_back(p.cast<float>());
      out.strand.push_back(static_cast<int32_t>(s));
      out.flag.push_back(point_flags.empty() ? 0 : point_flags[o + seg + (t < 0.5 ? 0 : 1)]);
    }
    const size_t m = arc.size();
    for (size_t i = 0; i < m; ++i) {
      const size_t a = first + (i > 0 ? i - 1 : 0);
      const size_t b = first + std::min(i + 1, m - 1);
      Eigen::Vector3f d = out.points[b] - out.points[a];
      const float norm = d.norm();
      out.tangents.push_back(norm > 0 ? Eigen::Vector3f(d / norm) : Eigen::Vector3f::Zero());
      const double before = i > 0 ? arc[i] - arc[i - 1] : 0.0;
      const double after = i + 1 < m ? arc[i + 1] - arc[i] : 0.0;
      out.weights.push_back(static_cast<float>(0.5 * (before + after)));
    }
    out.offsets.push_back(static_cast<int64_t>(out.points.size()));
  }
  return out;
}

template <class T>
bool SameBits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

bool SameSamples(const StrandSamples& a, const StrandSamples& b) {
  return SameBits(a.points, b.points) && SameBits(a.tangents, b.tangents) &&
         SameBits(a.weights, b.weights) && SameBits(a.strand, b.strand) &&
         SameBits(a.flag, b.flag) && a.offsets == b.offsets;
}

void BM_SampleTruth(benchmark::State& state) {
  const char* dir = EnvOrNull("HAIRLAB_EVAL_CAPTURE");
  if (dir == nullptr) {
    state.SkipWithError("set HAIRLAB_EVAL_CAPTURE to a synthetic capture folder");
    return;
  }
  SetBenchThreads();
  EvaluateOptions options;
  options.strands.enabled = false;  // the load without the prepared truth
  const TruthCapture truth = LoadTruthCapture(dir, options);
  const double step = options.strands.resample_step_mm * 1e-3;
  const bool parallel = state.range(0) == 1;
  if (!SameSamples(SampleStrandsSequential(truth.truth.strands, step, truth.visible),
                   SampleStrands(truth.truth.strands, step, truth.visible))) {
    state.SkipWithError("SampleStrands differs from the sequential reference");
    return;
  }
  int64_t samples = 0;
  for (auto _ : state) {
    const StrandSamples s = parallel ? SampleStrands(truth.truth.strands, step, truth.visible)
                                     : SampleStrandsSequential(truth.truth.strands, step,
                                                               truth.visible);
    samples = s.NumPoints();
    benchmark::DoNotOptimize(samples);
  }
  state.counters["samples"] = static_cast<double>(samples);
  state.SetLabel(parallel ? "after: parallel two-pass" : "before: sequential push_back");
}
BENCHMARK(BM_SampleTruth)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(1)
    ->Repetitions(3)->MeasureProcessCPUTime()->UseRealTime();

void BM_NullModelDepth(benchmark::State& state) {
  const char* dir = EnvOrNull("HAIRLAB_EVAL_CAPTURE");
  if (dir == nullptr) {
    state.SkipWithError("set HAIRLAB_EVAL_CAPTURE to a synthetic capture folder");
    return;
  }
  SetBenchThreads();
  const CaptureInfo info = ReadCaptureInfo(dir);
  const bool depth_only = state.range(0) == 1;
  for (auto _ : state) {
    for (const Sensor& s : info.sensors) {
      const cv::Mat depth =
          depth_only ? ReadPng16(std::filesystem::path(dir) / s.name / "depth.png",
                                 ExpectedSize{s.depth_camera.width, s.depth_camera.height})
                     : ReadSensorFrames(dir, s).depth_mm;
      benchmark::DoNotOptimize(depth.data);
    }
  }
  state.SetLabel(depth_only ? "after: depth.png only" : "before: ReadSensorFrames");
}
BENCHMARK(BM_NullModelDepth)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(1)
    ->Repetitions(3)->MeasureProcessCPUTime()->UseRealTime();

void BM_LoadTruthCapture(benchmark::State& state) {
  const char* dir = EnvOrNull("HAIRLAB_EVAL_CAPTURE");
  if (dir == nullptr) {
    state.SkipWithError("set HAIRLAB_EVAL_CAPTURE to a synthetic capture folder");
    return;
  }
  SetBenchThreads();
  for (auto _ : state) {
    const TruthCapture truth = LoadTruthCapture(dir, EvaluateOptions{});
    benchmark::DoNotOptimize(truth.strand_truth.get());
  }
}
BENCHMARK(BM_LoadTruthCapture)->Unit(benchmark::kMillisecond)->Iterations(1)->Repetitions(3)
    ->MeasureProcessCPUTime()->UseRealTime();

void BM_EvaluateReconstruction(benchmark::State& state) {
  const char *dir, *recon;
  if (!CaptureAndRecon(state, &dir, &recon)) return;
  SetBenchThreads();
  EvaluateOptions options;
  options.null_model.enabled = state.range(0) == 1;
  double f1 = 0;
  for (auto _ : state) {
    const EvaluationResult r = EvaluateReconstruction(dir, recon, options);
    f1 = r.json["strands"]["f1"]["2mm_20deg"].get<double>();
  }
  state.counters["F1_2mm_20deg"] = f1;
  state.SetLabel(options.null_model.enabled ? "null model on" : "null model off");
}
BENCHMARK(BM_EvaluateReconstruction)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)
    ->Iterations(1)->Repetitions(3)->MeasureProcessCPUTime()->UseRealTime();

}  // namespace
}  // namespace hairlab
