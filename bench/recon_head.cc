// The head localisation (recon/head.h) of one view: on the synthetic test
// view (a head-sized sphere before a wall), and on a capture's sensors when
// HAIRLAB_BENCH_CAPTURE names a capture folder (a simulated bust or a real
// room), one benchmark per sensor. Its cost is what the stage adds to each
// view's 2D pipeline.
#include <cstdlib>
#include <filesystem>
#include <string>

#include <benchmark/benchmark.h>

#include "core/capture.h"
#include "recon/head.h"
#include "recon/pipeline2d_testing.h"

namespace {

void RunHead(benchmark::State& state, const hairlab::Sensor& sensor,
             const hairlab::SensorFrames& frames) {
  const hairlab::HeadLocatorOptions o;
  hairlab::HeadLocation head;
  hairlab::HeadSummary sum;
  for (auto _ : state) {
    head = hairlab::LocateHead(sensor, frames, o, &sum);
    benchmark::DoNotOptimize(head.found);
  }
  state.counters["found"] = head.found ? 1 : 0;
  state.counters["candidates"] = sum.candidates;
  state.counters["coverage"] = sum.coverage;
}

void BM_HeadSyntheticView(benchmark::State& state) {
  const hairlab::testing2d::SyntheticView v = hairlab::testing2d::MakeSyntheticView();
  RunHead(state, v.sensor, v.frames);
}
BENCHMARK(BM_HeadSyntheticView)->Unit(benchmark::kMillisecond)->UseRealTime();

// One benchmark per sensor of $HAIRLAB_BENCH_CAPTURE.
const bool kCaptureRegistered = [] {
  const char* dir = std::getenv("HAIRLAB_BENCH_CAPTURE");
  if (dir == nullptr || !std::filesystem::exists(std::filesystem::path(dir) / "capture.json"))
    return false;
  const hairlab::CaptureInfo info = hairlab::ReadCaptureInfo(dir);
  for (const hairlab::Sensor& s : info.sensors) {
    const hairlab::SensorFrames frames = hairlab::ReadSensorFrames(dir, s);
    benchmark::RegisterBenchmark(("BM_HeadCapture/" + s.name).c_str(),
                                 [s, frames](benchmark::State& st) { RunHead(st, s, frames); })
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
  }
  return true;
}();

}  // namespace
