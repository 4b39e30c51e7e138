// The whole reconstruction (recon/reconstruct.h) on one capture folder, with
// figures off: the time `hairlab reconstruct` reports as compute_seconds plus
// reading and writing. The capture comes from $HAIRLAB_BENCH_CAPTURE (e.g. the
// default scene: `hairlab simulate --scene scenes/default.json --out CAP`);
// without it the benchmark is skipped. Counters: compute_seconds and the
// per-stage seconds of the last run.
//
//   HAIRLAB_BENCH_CAPTURE=CAP bench_recon_reconstruct --benchmark_min_time=1
#include <cstdlib>
#include <filesystem>

#include <benchmark/benchmark.h>

#include "recon/reconstruct.h"

namespace hairlab {
namespace {

void BM_Reconstruct(benchmark::State& state) {
  const char* cap = std::getenv("HAIRLAB_BENCH_CAPTURE");
  if (cap == nullptr || !std::filesystem::exists(std::filesystem::path(cap) / "capture.json")) {
    state.SkipWithError("set HAIRLAB_BENCH_CAPTURE to a capture folder");
    return;
  }
  const std::filesystem::path out =
      std::filesystem::temp_directory_path() / "hairlab_bench_reconstruct";
  ReconstructRun run;
  run.figures = false;
  ReconstructSummary s;
  for (auto _ : state) s = Reconstruct(cap, out, ReconstructOptions(), run);
  state.counters["compute_seconds"] = s.compute_seconds;
  for (const auto& [name, stage] : s.summary["stages"].items())
    state.counters[name + "_s"] = stage["seconds"].get<double>();
  std::filesystem::remove_all(out);
}
BENCHMARK(BM_Reconstruct)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
}  // namespace hairlab
