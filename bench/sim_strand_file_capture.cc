// bench_sim_strand_file_capture: a whole capture (`hairlab simulate` without
// previews) of a strand-file scene at its default density: the wig (guides
// plus interpolated children), the BVH, depth and color of every sensor, the
// truth visibility and the writes. Default scene: scenes/ruby.json (both Ruby
// layers, 4867 guides x 18 = 87,606 fibres); HAIRLAB_BENCH_SCENE=FILE runs
// another. The target is at most 30 s and 4 GB peak on the 2-core machine.
// Counters:
//   wall_s        wall time of one capture (the benchmark's median over its
//                 repetitions is what to quote)
//   fibres        rendered fibres (guides + children)
//   peak_rss_gb   the process's peak resident set after the run (getrusage
//                 ru_maxrss): the whole process, so it bounds one capture's peak
// Skips with a message when ../shared/data is absent.
//
//   build/bench/bench_sim_strand_file_capture --benchmark_repetitions=3
#include <sys/resource.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>

#include <benchmark/benchmark.h>

#include "sim/scene.h"
#include "sim/simulate.h"

namespace hairlab {
namespace {

namespace fs = std::filesystem;

void BM_StrandFileCapture(benchmark::State& state) {
  const char* env = std::getenv("HAIRLAB_BENCH_SCENE");
  const fs::path scene_file =
      env ? fs::path(env) : fs::path(HAIRLAB_SOURCE_DIR) / "scenes" / "ruby.json";
  if (!fs::exists(fs::path(HAIRLAB_SOURCE_DIR).parent_path() / "shared" / "data") && !env) {
    state.SkipWithError("../shared/data is absent: the strand-file scenes need it");
    return;
  }
  const Scene scene = LoadScene(scene_file);
  const fs::path out = fs::temp_directory_path() / "hairlab_bench_strand_file_capture";
  SimulateOptions so;
  so.progress = false;
  so.write_preview = false;
  int64_t fibres = 0;
  double wall = 0;
  for (auto _ : state) {
    fs::remove_all(out);
    const auto t0 = std::chrono::steady_clock::now();
    const SimulateSummary s = Simulate(scene, out, so);
    wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    fibres = s.strands;
    state.SetIterationTime(wall);
  }
  fs::remove_all(out);
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  state.counters["wall_s"] = wall;
  state.counters["fibres"] = static_cast<double>(fibres);
  state.counters["peak_rss_gb"] = static_cast<double>(ru.ru_maxrss) / (1024.0 * 1024.0);
}
BENCHMARK(BM_StrandFileCapture)->Unit(benchmark::kSecond)->UseManualTime()->Iterations(1);

}  // namespace
}  // namespace hairlab
