#include "core/rng.h"

#include <cmath>

namespace hairlab {
namespace {

uint64_t SplitMix64(uint64_t* state) {
  uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

inline uint64_t Rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

}  // namespace

uint64_t MixSeed(uint64_t seed, std::initializer_list<uint64_t> stream) {
  uint64_t state = seed;
  uint64_t h = SplitMix64(&state);
  for (uint64_t s : stream) {
    // Each identifier goes through a full SplitMix round so that (1, 2) and
    // (2, 1), or (0) and (0, 0), give unrelated streams.
    state = h ^ (s + 0x632BE59BD9B4E019ull);
    h = SplitMix64(&state);
  }
  return h;
}

Rng::Rng(uint64_t seed) {
  uint64_t state = seed;
  for (auto& s : s_) s = SplitMix64(&state);
}

namespace {

// One xoshiro256** step on the state s.
inline uint64_t Xoshiro256Next(uint64_t* s) {
  const uint64_t result = Rotl(s[1] * 5, 7) * 9;
  const uint64_t t = s[1] << 17;
  s[2] ^= s[0];
  s[3] ^= s[1];
  s[1] ^= s[2];
  s[0] ^= s[3];
  s[2] ^= t;
  s[3] = Rotl(s[3], 45);
  return result;
}

}  // namespace

uint64_t Rng::NextU64() { return Xoshiro256Next(s_); }

void Rng::NextU64s(uint64_t* out, int n) {
  uint64_t s[4] = {s_[0], s_[1], s_[2], s_[3]};  // in registers for the loop
  for (int i = 0; i < n; ++i) out[i] = Xoshiro256Next(s);
  for (int k = 0; k < 4; ++k) s_[k] = s[k];
}

double Rng::Uniform() {
  // 53 random bits into [0, 1).
  return static_cast<double>(NextU64() >> 11) * 0x1.0p-53;
}

uint64_t Rng::UniformInt(uint64_t n) {
  // Rejection sampling: draws past the largest multiple of n are redrawn, so
  // every value is equally likely (a plain modulo would favour small ones).
  const uint64_t limit = UINT64_MAX - UINT64_MAX % n;
  uint64_t x = NextU64();
  while (x >= limit) x = NextU64();
  return x % n;
}

double Rng::Normal() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_normal_;
  }
  double u1 = Uniform();
  while (u1 <= 0.0) u1 = Uniform();
  const double u2 = Uniform();
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double phi = 2.0 * M_PI * u2;
  spare_normal_ = r * std::sin(phi);
  has_spare_ = true;
  return r * std::cos(phi);
}

}  // namespace hairlab
