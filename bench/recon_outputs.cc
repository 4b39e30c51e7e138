// The plain `hairlab reconstruct` (every file of DESIGN.md "Interfaces" plus
// the figures) against a sweep point's `--metrics-only` (only what
// `hairlab evaluate` reads), on one capture folder: the difference is the
// writing and figure time. The capture comes from $HAIRLAB_BENCH_CAPTURE (e.g.
// `hairlab simulate --scene scenes/default.json --out CAP`); without it the
// benchmark is skipped. Counters: the run's compute, write and figure seconds.
//
//   HAIRLAB_BENCH_CAPTURE=CAP bench_recon_outputs
#include <cstdlib>
#include <filesystem>

#include <benchmark/benchmark.h>

#include "recon/reconstruct.h"

namespace hairlab {
namespace {

// Arg 0: every output and the figures; 1: --metrics-only.
void BM_ReconstructOutputs(benchmark::State& state) {
  const char* cap = std::getenv("HAIRLAB_BENCH_CAPTURE");
  if (cap == nullptr || !std::filesystem::exists(std::filesystem::path(cap) / "capture.json")) {
    state.SkipWithError("set HAIRLAB_BENCH_CAPTURE to a capture folder");
    return;
  }
  const std::filesystem::path out =
      std::filesystem::temp_directory_path() / "hairlab_bench_recon_outputs";
  ReconstructRun run;
  run.figures = state.range(0) == 0;
  run.metrics_only = state.range(0) == 1;
  ReconstructSummary s;
  for (auto _ : state) s = Reconstruct(cap, out, ReconstructOptions(), run);
  state.counters["compute_s"] = s.compute_seconds;
  state.counters["write_s"] = s.summary["write_seconds"].get<double>();
  state.counters["figure_s"] = s.summary["figure_seconds"].get<double>();
  std::filesystem::remove_all(out);
}
BENCHMARK(BM_ReconstructOutputs)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
}  // namespace hairlab
