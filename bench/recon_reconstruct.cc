// The whole reconstruction (recon/reconstruct.h) on one capture folder, with
// figures off: the time `hairlab reconstruct` reports as compute_seconds plus
// reading and writing. The capture comes from $HAIRLAB_BENCH_CAPTURE (e.g. the
// default scene: `hairlab simulate --scene scenes/default.json --out CAP`);
// without it the bundled small scene (scenes/regress_small.json) is simulated
// once into a temporary folder, outside the timing. Counters: compute_seconds
// and the per-stage seconds of the last run.
//
//   HAIRLAB_BENCH_CAPTURE=CAP bench_recon_reconstruct --benchmark_min_time=1
#include <cstdlib>
#include <filesystem>
#include <string>

#include <benchmark/benchmark.h>

#include "core/error.h"
#include "recon/reconstruct.h"
#include "sim/scene.h"
#include "sim/simulate.h"

namespace hairlab {
namespace {

// $HAIRLAB_BENCH_CAPTURE, else the small bundled scene simulated once.
std::filesystem::path Capture() {
  static const std::filesystem::path capture = [] {
    const char* env = std::getenv("HAIRLAB_BENCH_CAPTURE");
    if (env != nullptr && *env) {
      HAIRLAB_CHECK(std::filesystem::exists(std::filesystem::path(env) / "capture.json"),
                    "HAIRLAB_BENCH_CAPTURE=", env, ": no capture.json there");
      return std::filesystem::path(env);
    }
    const std::filesystem::path out =
        std::filesystem::temp_directory_path() / "hairlab_bench_reconstruct_capture";
    std::filesystem::remove_all(out);
    SimulateOptions options;
    options.progress = false;
    options.write_preview = false;
    Simulate(LoadScene(std::filesystem::path(HAIRLAB_SOURCE_DIR) / "scenes" / "regress_small.json"),
             out, options);
    return out;
  }();
  return capture;
}

void BM_Reconstruct(benchmark::State& state) {
  const std::string cap = Capture().string();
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
