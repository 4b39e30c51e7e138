// The whole 2D pipeline (Section 4) on one synthetic 1080p view (target:
// under 1 s per view), and each stage's share, with the computed mask (the
// simulator writes none) and with a given one.
#include <benchmark/benchmark.h>

#include "recon/pipeline2d.h"
#include "recon/pipeline2d_testing.h"

namespace {

void BM_Pipeline2D(benchmark::State& state, bool computed_mask) {
  hairlab::testing2d::SyntheticView v = hairlab::testing2d::MakeSyntheticView();
  if (!computed_mask) v.frames.mask = v.hair_color;
  hairlab::Options2D o;
  o.orientation.continuous = true;
  hairlab::View2D view;
  for (auto _ : state) {
    view = hairlab::RunPipeline2D({.sensor = v.sensor, .frames = v.frames}, o);
    benchmark::DoNotOptimize(view.strands.segments.data());
  }
  const hairlab::Json stages = hairlab::SummaryJson(view.summary);
  for (auto it = stages.begin(); it != stages.end(); ++it)
    state.counters[it.key() + "_s"] = it.value()["seconds"].get<double>();
  state.counters["segments"] = view.strands.segments.size();
}

BENCHMARK_CAPTURE(BM_Pipeline2D, computed_mask, true)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_Pipeline2D, capture_mask, false)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
