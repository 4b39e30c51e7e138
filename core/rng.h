// Seeded random numbers. Every random choice in hairlab goes through Rng.
//
// Determinism at any thread count comes from giving every independent work
// item its own stream, derived from the run's seed and the item's identity
// (Rng(seed, {sensor, pixel}) or Rng(seed, {strand})), never from a generator
// shared across threads. The generator is xoshiro256** seeded by SplitMix64;
// distributions are our own (libstdc++'s are implementation-defined), so the
// numbers are the same on every machine.
#pragma once

#include <cstdint>
#include <initializer_list>

namespace hairlab {

// Mixes a seed with stream identifiers into a well-spread 64-bit value.
uint64_t MixSeed(uint64_t seed, std::initializer_list<uint64_t> stream);

class Rng {
 public:
  explicit Rng(uint64_t seed);
  Rng(uint64_t seed, std::initializer_list<uint64_t> stream) : Rng(MixSeed(seed, stream)) {}

  uint64_t NextU64();
  // The next n values of NextU64, in order, into out: one call for a batch
  // (the renders' hot loops draw a pixel's values at once).
  void NextU64s(uint64_t* out, int n);
  // Uniform in [0, 1).
  double Uniform();
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform integer in [0, n), n > 0.
  uint64_t UniformInt(uint64_t n);
  // Standard normal (Box–Muller, both values used).
  double Normal();
  double Normal(double mean, double sigma) { return mean + sigma * Normal(); }

 private:
  uint64_t s_[4];
  double spare_normal_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace hairlab
