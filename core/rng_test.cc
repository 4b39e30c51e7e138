#include "core/rng.h"

#include <cmath>
#include <set>
#include <vector>

#include <gtest/gtest.h>

#include "core/parallel.h"

namespace hairlab {
namespace {

TEST(Rng, SameSeedSameNumbers) {
  Rng a(7), b(7);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(a.NextU64(), b.NextU64());
}

TEST(Rng, BatchDrawsAreTheSameSequence) {
  Rng a(9, {3, 4}), b(9, {3, 4});
  uint64_t batch[23];
  for (int round = 0; round < 5; ++round) {
    const int n = round == 4 ? 0 : 23 - 5 * round;
    b.NextU64s(batch, n);
    for (int i = 0; i < n; ++i) ASSERT_EQ(batch[i], a.NextU64()) << round << " " << i;
    ASSERT_EQ(a.NextU64(), b.NextU64());  // the state moved on alike
  }
}

TEST(Rng, GoldenValuesNeverChange) {
  // Captures and stored regression baselines depend on these exact numbers:
  // changing the generator or the seeding changes every synthetic capture.
  EXPECT_EQ(Rng(42).NextU64(), 1546998764402558742ull);
  EXPECT_DOUBLE_EQ(Rng(42, {1, 2}).Uniform(), 0.30393950636971623);
}

TEST(Rng, StreamsAreDistinct) {
  std::set<uint64_t> seen;
  for (uint64_t s = 0; s < 100; ++s)
    for (uint64_t t = 0; t < 100; ++t) seen.insert(MixSeed(1, {s, t}));
  EXPECT_EQ(seen.size(), 10000u);
  EXPECT_NE(MixSeed(1, {1, 2}), MixSeed(1, {2, 1}));
  EXPECT_NE(MixSeed(1, {0}), MixSeed(1, {0, 0}));
}

TEST(Rng, UniformMomentsAndRange) {
  Rng rng(3);
  double sum = 0, sum2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double u = rng.Uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    sum2 += u * u;
  }
  EXPECT_NEAR(sum / n, 0.5, 0.005);
  EXPECT_NEAR(sum2 / n - 0.25, 1.0 / 12.0, 0.002);
}

TEST(Rng, NormalMoments) {
  Rng rng(5);
  double sum = 0, sum2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double x = rng.Normal(2.0, 3.0);
    sum += x;
    sum2 += x * x;
  }
  const double mean = sum / n;
  EXPECT_NEAR(mean, 2.0, 0.03);
  EXPECT_NEAR(std::sqrt(sum2 / n - mean * mean), 3.0, 0.03);
}

TEST(Rng, UniformIntIsUnbiased) {
  Rng rng(9);
  std::vector<int> counts(7, 0);
  const int n = 70000;
  for (int i = 0; i < n; ++i) counts[rng.UniformInt(7)]++;
  for (int c : counts) EXPECT_NEAR(c, n / 7, 400);
}

TEST(Rng, PerItemStreamsGiveSameResultsAtAnyThreadCount) {
  auto run = [](int threads) {
    SetThreadCount(threads);
    std::vector<double> out(10000);
    ParallelFor(0, 10000, [&](int64_t i) {
      Rng rng(11, {static_cast<uint64_t>(i)});
      out[i] = rng.Normal();
    });
    SetThreadCount(0);
    return out;
  };
  EXPECT_EQ(run(1), run(2));
}

}  // namespace
}  // namespace hairlab
