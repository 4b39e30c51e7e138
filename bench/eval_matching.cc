// bench_eval_matching: the parts of the strand metrics on a real capture
// (eval/point_index.h, eval/point_matcher.h), each timed alone:
//   BM_IndexTruth      the truth's resampled samples indexed (9M on the default scene)
//   BM_MatchPredToTruth/0, /1  the predicted samples against the truth (precision),
//                      for the reconstruction's guides (0) and their null model (1)
//   BM_MatchTruthToPred/0, /1  the true samples against the prediction (recall,
//                      true-to-pred distances, consistency), the same two
// and the end-to-end `hairlab evaluate --recon` is BM_EvaluateReconstruction
// of bench_eval_metrics. Counters: samples, and the nearest-distance quantiles
// of the true samples (how far the truth lies from the prediction decides
// the cost of exact nearest distances).
//
//   HAIRLAB_EVAL_CAPTURE=<capture> HAIRLAB_EVAL_RECON=<its reconstruction> bench_eval_matching
// Threads: HAIRLAB_BENCH_THREADS (default: all cores).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <filesystem>
#include <memory>

#include "bench/common.h"
#include "core/hair_io.h"
#include "core/image_io.h"
#include "eval/evaluate.h"
#include "eval/null_model.h"
#include "eval/point_index.h"
#include "eval/point_matcher.h"
#include "eval/strand_metrics.h"

namespace hairlab {
namespace {

namespace fs = std::filesystem;

struct Inputs {
  TruthCapture truth;
  StrandSamples truth_samples;
  std::unique_ptr<StrandSampleIndex> truth_index;
  HairModel pred[2];  // the guides, their null model
};

// Loaded once (seconds); null when the capture variables are unset.
const Inputs* Load(benchmark::State& state) {
  const char *dir, *recon;
  if (!CaptureAndRecon(state, &dir, &recon)) return nullptr;
  static std::unique_ptr<Inputs> in;
  if (in) return in.get();
  in = std::make_unique<Inputs>();
  EvaluateOptions options;
  options.strands.enabled = false;
  in->truth = LoadTruthCapture(dir, options);
  in->truth_samples = SampleStrands(in->truth.truth.strands, 1e-3, in->truth.visible);
  const StrandSamples& ts = in->truth_samples;
  in->truth_index = std::make_unique<StrandSampleIndex>(ts.points, ts.tangents, ts.strand);
  in->pred[0] = ReadHair(fs::path(recon) / "guides.hair");
  std::vector<NullModelView> views;
  for (size_t i = 0; i < in->truth.info.sensors.size(); ++i) {
    const Sensor& s = in->truth.info.sensors[i];
    views.push_back({s, ReadPng16(in->truth.dir / s.name / "depth.png",
                                  ExpectedSize{s.depth_camera.width, s.depth_camera.height}),
                     in->truth.images[i].hair_mask});
  }
  in->pred[1] = BuildNullModel(views, in->pred[0].StrandLengths(), options.null_model);
  return in.get();
}

void BM_IndexTruth(benchmark::State& state) {
  const Inputs* in = Load(state);
  if (in == nullptr) return;
  SetBenchThreads();
  const StrandSamples& ts = in->truth_samples;
  for (auto _ : state) {
    const PointIndex index(ts.points, 16);
    benchmark::DoNotOptimize(index.num_leaves());
  }
  state.counters["samples"] = static_cast<double>(ts.NumPoints());
}
BENCHMARK(BM_IndexTruth)->Unit(benchmark::kMillisecond)->Iterations(1)->Repetitions(3)
    ->MeasureProcessCPUTime()->UseRealTime();

void Match(benchmark::State& state, bool truth_to_pred) {
  const Inputs* in = Load(state);
  if (in == nullptr) return;
  SetBenchThreads();
  const HairModel& pred = in->pred[state.range(0)];
  const StrandSamples ps = SampleStrands(pred, 1e-3);
  const StrandSampleIndex pred_index(ps.points, ps.tangents, ps.strand);
  const StrandSamples& ts = in->truth_samples;
  SampleMatches m;
  for (auto _ : state) {
    m = truth_to_pred ? MatchStrandSamples(ts, *in->truth_index, pred_index, {}, true)
                      : MatchStrandSamples(ps, pred_index, *in->truth_index, {}, false);
    benchmark::DoNotOptimize(m.flags.data());
  }
  std::vector<float> d = m.nearest_m;
  std::sort(d.begin(), d.end());
  for (double q : {0.5, 0.9, 0.99})
    state.counters["nearest_mm_p" + std::to_string(static_cast<int>(q * 100))] =
        1e3 * d[std::min(d.size() - 1, static_cast<size_t>(q * d.size()))];
  state.counters["queries"] = static_cast<double>(d.size());
  state.counters["targets"] = static_cast<double>(truth_to_pred ? ps.NumPoints() : ts.NumPoints());
  state.SetLabel(state.range(0) == 0 ? "guides" : "null model");
}

void BM_MatchPredToTruth(benchmark::State& state) { Match(state, false); }
BENCHMARK(BM_MatchPredToTruth)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(1)
    ->Repetitions(3)->MeasureProcessCPUTime()->UseRealTime();

void BM_MatchTruthToPred(benchmark::State& state) { Match(state, true); }
BENCHMARK(BM_MatchTruthToPred)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(1)
    ->Repetitions(3)->MeasureProcessCPUTime()->UseRealTime();

}  // namespace
}  // namespace hairlab
