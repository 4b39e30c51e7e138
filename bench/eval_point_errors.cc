// bench_eval_point_errors: the per-point error export of `hairlab evaluate
// --errors FILE.ply` (eval/point_errors.h): ComputePointErrors against a
// prepared truth, WritePointErrors and ReadPointErrors, their time and the
// bytes written.
//
// Synthetic, at the default scene's sizes (bench/dense_wig.h): the truth is
// N strands of 300 mm, 200 points 1.5 mm apart (the default scene: 30000
// strands, 6.0M points); the prediction is every 10th true strand with 1 mm
// smooth jitter (eval/perturb.h) resampled every 3.2 mm (the default scene's
// guides: 3209 strands, 299600 points, 3.2 mm apart). N = 3000 and 30000.
// The truth is prepared (resampled, indexed) outside the timing: `hairlab
// evaluate` prepares it for the metrics anyway, the export reuses it.
//
// With HAIRLAB_EVAL_CAPTURE=<capture> and HAIRLAB_EVAL_RECON=<its
// reconstruction>: BM_EvaluateWithErrors/0 and /1 run `hairlab evaluate`
// (null model off) without and with --errors, so the difference is what the
// export adds to a real evaluation.
//
//   bench_eval_point_errors
// Threads: HAIRLAB_BENCH_THREADS (default: all cores).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <memory>
#include <span>
#include <string>

#include "bench/common.h"
#include "bench/dense_wig.h"
#include "core/hair.h"
#include "eval/evaluate.h"
#include "eval/perturb.h"
#include "eval/point_errors.h"
#include "eval/strand_metrics.h"

namespace hairlab {
namespace {

namespace fs = std::filesystem;

constexpr int kTruePointsPerStrand = 200;
constexpr double kTrueStepM = 1.5e-3;
constexpr int kPredEvery = 10;
constexpr double kPredStepM = 3.2e-3;

struct Scene {
  std::unique_ptr<StrandMetricsTruth> truth;
  HairModel pred;
  int64_t true_points = 0;
};

// One scene per truth size, built once (the 30000-strand truth takes seconds).
const Scene& SceneFor(int true_strands) {
  static std::map<int, Scene> scenes;
  Scene& s = scenes[true_strands];
  if (!s.truth) {
    const HairModel truth = DenseWig(true_strands, kTruePointsPerStrand, kTrueStepM);
    s.true_points = truth.NumPoints();
    s.truth = std::make_unique<StrandMetricsTruth>(truth, std::span<const uint8_t>{});
    HairModel picked;
    for (int64_t i = 0; i < truth.NumStrands(); i += kPredEvery) picked.AddStrand(truth.Strand(i));
    s.pred = ResampleByArcLength(JitterStrands(picked, 1.0, 10.0, 3), kPredStepM);
  }
  return s;
}

void Counters(benchmark::State& state, const Scene& s) {
  state.counters["pred_points"] = static_cast<double>(s.pred.NumPoints());
  state.counters["pred_strands"] = static_cast<double>(s.pred.NumStrands());
  state.counters["true_points"] = static_cast<double>(s.true_points);
  state.counters["true_samples"] = static_cast<double>(s.truth->samples().NumPoints());
}

void BM_ComputePointErrors(benchmark::State& state) {
  SetBenchThreads();
  const Scene& s = SceneFor(static_cast<int>(state.range(0)));
  double median_mm = 0;
  for (auto _ : state) {
    PointErrors e = ComputePointErrors(s.pred, *s.truth);
    std::nth_element(e.error_mm.begin(), e.error_mm.begin() + e.error_mm.size() / 2,
                     e.error_mm.end());
    median_mm = e.error_mm[e.error_mm.size() / 2];
  }
  Counters(state, s);
  state.counters["median_error_mm"] = median_mm;
  state.counters["points_per_s"] = benchmark::Counter(
      static_cast<double>(s.pred.NumPoints()), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_ComputePointErrors)->Arg(3000)->Arg(30000)->Unit(benchmark::kMillisecond)
    ->Iterations(1)->Repetitions(3)->MeasureProcessCPUTime()->UseRealTime();

void BM_WritePointErrors(benchmark::State& state) {
  const Scene& s = SceneFor(static_cast<int>(state.range(0)));
  const PointErrors e = ComputePointErrors(s.pred, *s.truth);
  const fs::path path = BenchScratchDir() / "errors.ply";
  for (auto _ : state) WritePointErrors(path, e);
  const double bytes = static_cast<double>(fs::file_size(path));
  Counters(state, s);
  state.counters["file_bytes"] = bytes;
  state.counters["bytes_per_point"] = bytes / static_cast<double>(s.pred.NumPoints());
  state.counters["bytes_per_s"] =
      benchmark::Counter(bytes, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_WritePointErrors)->Arg(3000)->Arg(30000)->Unit(benchmark::kMillisecond)
    ->Iterations(3)->Repetitions(3)->MeasureProcessCPUTime()->UseRealTime();

void BM_ReadPointErrors(benchmark::State& state) {
  const Scene& s = SceneFor(static_cast<int>(state.range(0)));
  const fs::path path = BenchScratchDir() / "read.ply";
  WritePointErrors(path, ComputePointErrors(s.pred, *s.truth));
  const double bytes = static_cast<double>(fs::file_size(path));
  for (auto _ : state) {
    PointErrors e = ReadPointErrors(path);
    benchmark::DoNotOptimize(e.error_mm.data());
  }
  Counters(state, s);
  state.counters["file_bytes"] = bytes;
  state.counters["bytes_per_s"] =
      benchmark::Counter(bytes, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_ReadPointErrors)->Arg(3000)->Arg(30000)->Unit(benchmark::kMillisecond)
    ->Iterations(3)->Repetitions(3)->MeasureProcessCPUTime()->UseRealTime();

void BM_EvaluateWithErrors(benchmark::State& state) {
  const char *dir, *recon;
  if (!CaptureAndRecon(state, &dir, &recon)) return;
  SetBenchThreads();
  EvaluateOptions options;
  options.null_model.enabled = false;
  const bool with_errors = state.range(0) == 1;
  const fs::path path = with_errors ? BenchScratchDir() / "capture_errors.ply" : fs::path();
  for (auto _ : state) {
    const EvaluationResult r = EvaluateReconstruction(dir, recon, options, path);
    benchmark::DoNotOptimize(r.seconds);
  }
  if (with_errors) state.counters["file_bytes"] = static_cast<double>(fs::file_size(path));
  state.SetLabel(with_errors ? "with --errors" : "without --errors");
}
BENCHMARK(BM_EvaluateWithErrors)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(1)
    ->Repetitions(3)->MeasureProcessCPUTime()->UseRealTime();

}  // namespace
}  // namespace hairlab
