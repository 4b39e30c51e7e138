// Wig generation (sim/wig.h): 30k and 100k strands of the default long straight
// style (30 cm, 1.5 mm segments) on the procedural head, and the head itself.
// Run: bench/bench_sim_wig. BM_GenerateWig's arguments are {strands, threads}
// (hairlab::SetThreadCount); CPU time is the calling thread's.
#include <benchmark/benchmark.h>

#include "core/parallel.h"
#include "sim/head.h"
#include "sim/wig.h"

namespace hairlab {
namespace {

const Head& BenchHead() {
  static const Head head = Head::Build(HeadOptions{}, ".");
  return head;
}

void BM_ProceduralHead(benchmark::State& state) {
  for (auto _ : state) {
    Head head = Head::Build(HeadOptions{}, ".");
    benchmark::DoNotOptimize(head.mesh().NumTriangles());
  }
}
BENCHMARK(BM_ProceduralHead)->Unit(benchmark::kMillisecond);

// Args: strands, threads.
void BM_GenerateWig(benchmark::State& state) {
  const Head& head = BenchHead();
  WigOptions o = WigPreset("long_straight");
  o.num_strands = state.range(0);
  SetThreadCount(static_cast<int>(state.range(1)));
  int64_t points = 0;
  for (auto _ : state) {
    const Wig wig = GenerateWig(o, head, 1, ".");
    points = wig.strands.NumPoints();
    benchmark::DoNotOptimize(points);
  }
  SetThreadCount(0);
  state.counters["points"] = static_cast<double>(points);
  state.counters["strands/s"] = benchmark::Counter(static_cast<double>(state.range(0)),
                                                   benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_GenerateWig)
    ->Args({30000, 1})
    ->Args({30000, 2})
    ->Args({100000, 2})
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();

void BM_GenerateCurlyWig(benchmark::State& state) {
  const Head& head = BenchHead();
  WigOptions o = WigPreset("curly");
  o.num_strands = state.range(0);
  SetThreadCount(2);
  for (auto _ : state) benchmark::DoNotOptimize(GenerateWig(o, head, 1, ".").strands.NumPoints());
  SetThreadCount(0);
}
BENCHMARK(BM_GenerateCurlyWig)->Arg(30000)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

}  // namespace
}  // namespace hairlab
