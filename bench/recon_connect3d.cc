// The 3D connection (recon/connect3d.h) on a synthetic set of lifted pieces
// the size of a view set's: strands over a head-sized shell, each cut into
// pieces with centimetre gaps and jittered, plus a third as many pieces crossing
// them. Run with the support check off (the paper's cone alone) and on (the
// default, 4 mm): the difference is what the check costs.
#include <cmath>
#include <random>

#include <benchmark/benchmark.h>

#include "recon/connect3d.h"

namespace {

hairlab::Strands3D ShellPieces(int strands) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0, 1);
  std::normal_distribution<float> jitter(0, 0.0003f);
  const float R = 0.1f, step = 0.002f;
  hairlab::Strands3D out;
  auto add_strand = [&](float azimuth, float from, float to, bool crossing) {
    // Along a meridian (from the crown down) or, crossing, along a parallel.
    hairlab::Strand3D piece;
    const int n = static_cast<int>((to - from) * R / step);
    for (int k = 0; k <= n; ++k) {
      const float t = from + (to - from) * k / std::max(n, 1);
      const float polar = crossing ? azimuth : t, az = crossing ? t : azimuth;
      piece.points.emplace_back(R * std::sin(polar) * std::cos(az) + jitter(rng),
                                R * std::cos(polar) + jitter(rng),
                                R * std::sin(polar) * std::sin(az) + jitter(rng));
      // Gaps of 1-3 cm cut the strand into pieces.
      if (u(rng) < step / 0.04f && piece.points.size() > 5) {
        out.push_back(piece);
        piece.points.clear();
        k += static_cast<int>((0.01f + 0.02f * u(rng)) / step);
      }
    }
    if (piece.points.size() > 2) out.push_back(piece);
  };
  for (int i = 0; i < strands; ++i) add_strand(6.2832f * u(rng), 0.2f, 2.2f, false);
  for (int i = 0; i < strands / 3; ++i) {
    const float a0 = 6.2832f * u(rng);
    add_strand(0.5f + 1.5f * u(rng), a0, a0 + 0.5f, true);
  }
  return out;
}

void BM_Connect3D(benchmark::State& state) {
  const hairlab::Strands3D pieces = ShellPieces(static_cast<int>(state.range(0)));
  hairlab::Connect3DOptions o;
  o.support_radius_m = state.range(1) / 1000.0;
  hairlab::Connect3DSummary sum;
  for (auto _ : state) {
    const hairlab::Strands3D out = hairlab::Connect3D(pieces, o, &sum);
    benchmark::DoNotOptimize(out.size());
  }
  state.counters["pieces"] = static_cast<double>(pieces.size());
  state.counters["long"] = static_cast<double>(sum.long_connections);
  state.counters["refused"] = static_cast<double>(sum.long_refused);
}
// Args: strands, support radius in mm (0: off).
BENCHMARK(BM_Connect3D)->Args({2000, 0})->Args({2000, 4})->Unit(benchmark::kMillisecond);

}  // namespace
