// Float sin, cos and log for the renders' lane-wise loops (sim/tof_depth.cc,
// sim/color_render.cc): branch-free polynomials (Cephes' minimax ones) that GCC
// vectorises where libm's calls would not, accurate to ~1e-7, far below the
// noise they feed (phasor phases, Box-Muller normals, light-disc samples).
// Pure functions of their input: identical results at any thread count.
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>

namespace hairlab {

// Float sin and cos for the lane-wise (vectorised) loops below, |x| < 2^22:
// round-to-nearest quadrant by the 1.5 x 2^23 trick (no floor, no branch),
// pi/2 in three parts, Cephes' minimax polynomials on [-pi/4, pi/4] (error
// ~1e-7, far below the ~1e-3 rad of phase noise the phasors carry). A pure
// function of x: identical at any thread count.
inline void SinCosF(float x, float* sin_x, float* cos_x) {
  constexpr float kRound = 12582912.0f;  // 1.5 x 2^23
  const float q = (x * static_cast<float>(2.0 / M_PI) + kRound) - kRound;
  const float r =
      ((x - q * 1.5703125f) - q * 4.837512969970703125e-4f) - q * 7.54978995489188216e-8f;
  const float z = r * r;
  const float s = ((-1.9515295891e-4f * z + 8.3321608736e-3f) * z - 1.6666654611e-1f) * z * r + r;
  const float c =
      ((2.443315711809948e-5f * z - 1.388731625493765e-3f) * z + 4.166664568298827e-2f) * z * z -
      0.5f * z + 1.0f;
  const int qi = static_cast<int>(q);
  const float ss = (qi & 1) ? c : s;
  const float cc = (qi & 1) ? s : c;
  *sin_x = (qi & 2) ? -ss : ss;
  *cos_x = ((qi + 1) & 2) ? -cc : cc;
}

// Float natural log of x > 0 (finite, normal): exponent by bits, Cephes' logf
// polynomial on [sqrt(1/2), sqrt(2)) (error ~1e-7). Branch-free, vectorisable.
inline float LogF(float x) {
  const uint32_t bits = std::bit_cast<uint32_t>(x);
  int e = static_cast<int>((bits >> 23) & 0xFF) - 126;
  float m = std::bit_cast<float>((bits & 0x807FFFFFu) | 0x3F000000u);  // [0.5, 1)
  const bool low = m < 0.70710678f;
  e = low ? e - 1 : e;
  m = low ? m + m - 1.0f : m - 1.0f;
  const float z = m * m;
  float y = ((((((((7.0376836292e-2f * m - 1.1514610310e-1f) * m + 1.1676998740e-1f) * m -
                  1.2420140846e-1f) *
                     m +
                 1.4249322787e-1f) *
                    m -
                1.6668057665e-1f) *
                   m +
               2.0000714765e-1f) *
                  m -
              2.4999993993e-1f) *
                 m +
             3.3333331174e-1f) *
            m * z;
  const float fe = static_cast<float>(e);
  y += -2.12194440e-4f * fe;
  y += -0.5f * z;
  return (m + y) + 0.693359375f * fe;
}

// Standard normals by Box-Muller from 64-bit draws: the upper 24 bits of
// draws[i] give u1 in (0, 1), the lower 24 bits u2; out[2i] = r cos, out[2i+1]
// = r sin, for i < pairs. Lane-wise in blocks of 8.
inline void NormalPairsF(int pairs, const uint64_t* draws, float* out) {
  for (int base = 0; base < pairs; base += 8) {
    const int m = pairs - base < 8 ? pairs - base : 8;
    alignas(32) float u1[8], u2[8], r[8], s[8], c[8];
    for (int i = 0; i < 8; ++i) {
      const uint64_t u = i < m ? draws[base + i] : 0;
      u1[i] = (static_cast<float>(static_cast<int32_t>(u >> 40)) + 0.5f) * 0x1.0p-24f;
      u2[i] = static_cast<float>(static_cast<int32_t>(u & 0xFFFFFF)) * 0x1.0p-24f;
    }
    for (int i = 0; i < 8; ++i) {
      r[i] = std::sqrt(-2.0f * LogF(u1[i]));
      SinCosF(static_cast<float>(2.0 * M_PI) * u2[i], &s[i], &c[i]);
    }
    for (int i = 0; i < m; ++i) {
      out[2 * (base + i)] = r[i] * c[i];
      out[2 * (base + i) + 1] = r[i] * s[i];
    }
  }
}

}  // namespace hairlab
