// bench_sim_tof_resolve: the ToF model's phasor-to-distance step
// (ResolveTofPhasors: three phases, the pruned multi-frequency unwrapping
// search, the de-aliasing test) on phasors like a depth render's: one to three
// returns between 0.5 and 4.5 m, amplitudes 5-500, the default phasor noise.
#include <array>
#include <cmath>
#include <complex>
#include <vector>

#include <benchmark/benchmark.h>

#include "core/rng.h"
#include "sim/tof_depth.h"

namespace hairlab {
namespace {

const std::vector<std::array<std::complex<double>, 3>>& Phasors() {
  static const auto* cases = [] {
    auto* v = new std::vector<std::array<std::complex<double>, 3>>;
    Rng rng(5);
    for (int i = 0; i < 65536; ++i) {
      std::array<std::complex<double>, 3> p{};
      const int returns = 1 + static_cast<int>(rng.UniformInt(3));
      const double d = rng.Uniform(0.5, 4.5);
      for (int j = 0; j < returns; ++j) {
        const double amp = std::exp(rng.Uniform(std::log(5.0), std::log(500.0)));
        const double dj = d + (j == 0 ? 0.0 : rng.Uniform(0.0, 0.05));
        for (int f = 0; f < 3; ++f)
          p[f] += std::polar(amp, 4 * M_PI * kKinectV2FrequenciesHz[f] * dj / kSpeedOfLight);
      }
      for (int f = 0; f < 3; ++f) p[f] += std::complex<double>(rng.Normal(), rng.Normal()) * 0.21;
      v->push_back(p);
    }
    return v;
  }();
  return *cases;
}

void BM_ResolveTofPhasors(benchmark::State& state) {
  const auto& cases = Phasors();
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(ResolveTofPhasors(cases[i]));
    i = (i + 1) & 65535;
  }
}
BENCHMARK(BM_ResolveTofPhasors);

}  // namespace
}  // namespace hairlab
