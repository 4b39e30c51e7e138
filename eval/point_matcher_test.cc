#include "eval/point_matcher.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "core/math.h"
#include "core/parallel.h"
#include "core/rng.h"
#include "eval/strand_metrics.h"

namespace hairlab {
namespace {

// Random walks in a 3 cm cube, 1 mm steps, each with its own drift; every
// third strand also stored reversed and every fifth shifted by 1.5 mm, so
// the directed tests, ties and near misses all occur.
HairModel Walks(int n, uint64_t seed, float extent = 0.03f) {
  HairModel hair;
  Rng rng(seed, {});
  for (int s = 0; s < n; ++s) {
    Eigen::Vector3f p(static_cast<float>(rng.Uniform(0, extent)),
                      static_cast<float>(rng.Uniform(0, extent)),
                      static_cast<float>(rng.Uniform(0, extent)));
    const Eigen::Vector3f drift(static_cast<float>(rng.Uniform(-1, 1)),
                                static_cast<float>(rng.Uniform(-1, 1)),
                                static_cast<float>(rng.Uniform(-1, 1)));
    std::vector<Eigen::Vector3f> pts;
    for (int k = 0; k < 25; ++k) {
      pts.push_back(p);
      Eigen::Vector3f step = drift + Eigen::Vector3f(static_cast<float>(rng.Uniform(-0.5, 0.5)),
                                                     static_cast<float>(rng.Uniform(-0.5, 0.5)),
                                                     static_cast<float>(rng.Uniform(-0.5, 0.5)));
      p += 1e-3f * step.normalized();
    }
    hair.AddStrand(pts);
    if (s % 3 == 0) hair.AddStrand(std::vector<Eigen::Vector3f>(pts.rbegin(), pts.rend()));
    if (s % 5 == 0) {
      for (auto& q : pts) q += Eigen::Vector3f(1.5e-3f, 0, 0);
      hair.AddStrand(pts);
    }
  }
  return hair;
}

struct Expected {
  std::vector<uint16_t> flags;
  std::vector<float> nearest_m;
  std::vector<uint32_t> nearest_index;
  std::vector<float> best_strand_share;
};

// Every query against every target, the float arithmetic as the matcher's
// (squared distance (dx² + dy²) + dz², dot (x + y) + z), ties of the nearest
// to the lower target index, of the consistency match to the lower strand.
Expected Scan(const StrandSamples& q, const StrandSamples& t, const SampleMatcherOptions& o) {
  float r2[kNumThresholds], cu[kNumThresholds], cd[kNumThresholds];
  for (int k = 0; k < kNumThresholds; ++k) {
    const double d = kMatchThresholds[k].distance_mm * 1e-3, a = kMatchThresholds[k].angle_deg;
    r2[k] = static_cast<float>(d * d);
    const double c = a == 90.0 ? 0.0 : std::cos(Radians(a));
    cu[k] = a >= 90.0 ? -2.0f : static_cast<float>(c);
    cd[k] = static_cast<float>(c);
  }
  const float cov2 = static_cast<float>(o.coverage_distance_m * o.coverage_distance_m);
  const int c = o.consistency_threshold;
  Expected e;
  const int64_t n = q.NumPoints();
  e.flags.assign(n, 0);
  e.nearest_m.assign(n, std::numeric_limits<float>::infinity());
  e.nearest_index.assign(n, 0);
  std::vector<int32_t> match(n, -1);
  for (int64_t i = 0; i < n; ++i) {
    float best = std::numeric_limits<float>::infinity(), match_d2 = best;
    for (int64_t j = 0; j < t.NumPoints(); ++j) {
      const float dx = t.points[j].x() - q.points[i].x(), dy = t.points[j].y() - q.points[i].y(),
                  dz = t.points[j].z() - q.points[i].z();
      float d2 = dx * dx;
      d2 += dy * dy;
      d2 += dz * dz;
      if (d2 < best) {
        best = d2;
        e.nearest_index[i] = static_cast<uint32_t>(j);
      }
      const float dot = t.tangents[j].x() * q.tangents[i].x() +
                        t.tangents[j].y() * q.tangents[i].y() +
                        t.tangents[j].z() * q.tangents[i].z();
      const float adot = std::abs(dot);
      for (int k = 0; k < kNumThresholds; ++k) {
        if (d2 > r2[k]) continue;
        if (adot > cu[k]) e.flags[i] |= 1u << k;
        if (dot > cd[k]) e.flags[i] |= 1u << (kNumThresholds + k);
      }
      if (d2 <= cov2) e.flags[i] |= kCoverageBit;
      if (d2 <= r2[c] && adot > cu[c] &&
          (d2 < match_d2 || (d2 == match_d2 && t.strand[j] < match[i]))) {
        match_d2 = d2;
        match[i] = t.strand[j];
      }
    }
    e.nearest_m[i] = std::sqrt(best);
  }
  e.best_strand_share.assign(q.NumStrands(), 0.0f);
  for (int64_t s = 0; s < q.NumStrands(); ++s) {
    int64_t most = 0;
    for (int64_t i = q.offsets[s]; i < q.offsets[s + 1]; ++i)
      if (match[i] >= 0)
        most = std::max<int64_t>(
            most, std::count(match.begin() + q.offsets[s], match.begin() + q.offsets[s + 1],
                             match[i]));
    e.best_strand_share[s] =
        static_cast<float>(static_cast<double>(most) / (q.offsets[s + 1] - q.offsets[s]));
  }
  return e;
}

void ExpectEqual(const SampleMatches& m, const Expected& e, const StrandSamples& t,
                 bool collect_strands, const char* what) {
  ASSERT_EQ(m.flags.size(), e.flags.size()) << what;
  for (size_t i = 0; i < e.flags.size(); ++i) {
    ASSERT_EQ(m.flags[i], e.flags[i]) << what << " query " << i;
    ASSERT_EQ(m.nearest_m[i], e.nearest_m[i]) << what << " query " << i;
    ASSERT_EQ(m.nearest_index[i], e.nearest_index[i]) << what << " query " << i;
    ASSERT_EQ(m.nearest_tangent[i], t.tangents[e.nearest_index[i]]) << what << " query " << i;
  }
  if (collect_strands) {
    EXPECT_EQ(m.best_strand_share, e.best_strand_share) << what;
  }
}

// Both directions: a dense set against a sparse one (two query leaves per
// traversal) and the reverse (one), the sparse set holding every sample
// twice (ties of the nearest go to the lower index).
TEST(PointMatcher, EveryAnswerEqualsAScanOfEveryTargetInBothDirections) {
  const StrandSamples dense = SampleStrands(Walks(120, 1), 1e-3);
  StrandSamples sparse = SampleStrands(Walks(25, 2), 1e-3);
  const size_t n = sparse.points.size();
  for (size_t i = 0; i < n; ++i) {
    sparse.points.push_back(sparse.points[i]);
    sparse.tangents.push_back(sparse.tangents[i]);
    sparse.strand.push_back(sparse.strand[i]);
  }
  sparse.offsets.push_back(sparse.offsets.back() + static_cast<int64_t>(n));
  ASSERT_GT(dense.NumPoints(), 2 * sparse.NumPoints());
  SampleMatcherOptions o;
  o.collect_nearest_index = true;
  const StrandSampleIndex dense_index(dense.points, dense.tangents, dense.strand);
  const StrandSampleIndex sparse_index(sparse.points, sparse.tangents, sparse.strand);
  for (bool collect : {false, true}) {
    ExpectEqual(MatchStrandSamples(dense, dense_index, sparse_index, o, collect),
                Scan(dense, sparse, o), sparse, collect, "dense to sparse");
    ExpectEqual(MatchStrandSamples(sparse, sparse_index, dense_index, o, collect),
                Scan(sparse, dense, o), dense, collect, "sparse to dense");
  }
  // Some of every kind: matched, unmatched, matched only undirected.
  const SampleMatches m = MatchStrandSamples(dense, sparse_index, o, true);
  int64_t all = 0, none = 0, undirected_only = 0;
  for (uint16_t f : m.flags) {
    all += (f & ((1u << (2 * kNumThresholds)) - 1)) == (1u << (2 * kNumThresholds)) - 1;
    none += f == 0;
    undirected_only += (f & 1) && !(f & (1u << kNumThresholds));
  }
  EXPECT_GT(all, 0);
  EXPECT_GT(none, 0);
  EXPECT_GT(undirected_only, 0);
}

TEST(PointMatcher, EmptySinglePointAndAllEqualSetsAreMatched) {
  const StrandSamples walks = SampleStrands(Walks(10, 3), 1e-3);
  const StrandSamples none;
  SampleMatcherOptions o;
  o.collect_nearest_index = true;
  const StrandSampleIndex walks_index(walks.points, walks.tangents, walks.strand);
  const StrandSampleIndex none_index(none.points, none.tangents, none.strand);
  // Against an empty target: nothing matched, every distance infinite.
  const SampleMatches to_none = MatchStrandSamples(walks, walks_index, none_index, o, true);
  ASSERT_EQ(to_none.flags.size(), static_cast<size_t>(walks.NumPoints()));
  for (int64_t i = 0; i < walks.NumPoints(); ++i) {
    EXPECT_EQ(to_none.flags[i], 0);
    EXPECT_EQ(to_none.nearest_m[i], std::numeric_limits<float>::infinity());
  }
  EXPECT_EQ(to_none.best_strand_share, std::vector<float>(walks.NumStrands(), 0.0f));
  // No query: empty answers.
  const SampleMatches from_none = MatchStrandSamples(none, none_index, walks_index, o, true);
  EXPECT_TRUE(from_none.flags.empty());
  EXPECT_TRUE(from_none.best_strand_share.empty());
  // One target sample; then 40 samples at one point (every distance a tie).
  StrandSamples one;
  one.points = {walks.points[7]};
  one.tangents = {walks.tangents[7]};
  one.strand = {0};
  one.offsets = {0, 1};
  StrandSamples same;
  same.points.assign(40, walks.points[3]);
  same.tangents.assign(40, walks.tangents[3]);
  for (int i = 0; i < 40; ++i) same.strand.push_back(i / 10);
  same.offsets = {0, 10, 20, 30, 40};
  for (const StrandSamples* t : {&one, &same}) {
    const StrandSampleIndex t_index(t->points, t->tangents, t->strand);
    ExpectEqual(MatchStrandSamples(walks, walks_index, t_index, o, true), Scan(walks, *t, o), *t,
                true, "to a tiny target");
    const StrandSampleIndex q_index(t->points, t->tangents, t->strand);
    ExpectEqual(MatchStrandSamples(*t, q_index, walks_index, o, true), Scan(*t, walks, o), walks,
                true, "from a tiny query");
  }
}

TEST(PointMatcher, AnswersAreTheSameAtOneAndTwoThreads) {
  const StrandSamples dense = SampleStrands(Walks(400, 4, 0.05f), 1e-3);
  const StrandSamples sparse = SampleStrands(Walks(60, 5, 0.05f), 1e-3);
  SampleMatcherOptions o;
  o.collect_nearest_index = true;
  const StrandSampleIndex sparse_index(sparse.points, sparse.tangents, sparse.strand);
  const StrandSampleIndex dense_index(dense.points, dense.tangents, dense.strand);
  SampleMatches a[2], b[2];
  for (int threads : {1, 2}) {
    SetThreadCount(threads);
    a[threads - 1] = MatchStrandSamples(dense, dense_index, sparse_index, o, true);
    b[threads - 1] = MatchStrandSamples(sparse, sparse_index, dense_index, o, true);
  }
  SetThreadCount(0);
  for (const SampleMatches* m : {a, b}) {
    EXPECT_EQ(m[0].flags, m[1].flags);
    EXPECT_EQ(m[0].nearest_m, m[1].nearest_m);
    EXPECT_EQ(m[0].nearest_index, m[1].nearest_index);
    EXPECT_EQ(m[0].best_strand_share, m[1].best_strand_share);
  }
}

}  // namespace
}  // namespace hairlab
