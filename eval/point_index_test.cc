#include "eval/point_index.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "core/error.h"
#include "core/math.h"
#include "core/parallel.h"
#include "core/rng.h"
#include "eval/point_matcher.h"
#include "eval/strand_metrics.h"

namespace hairlab {
namespace {

// Records every point handed to it within a fixed radius of any of its
// queries; the radius never shrinks, so the search must hand over all of them.
struct RecordingBatch {
  const std::vector<Eigen::Vector3f>* points = nullptr;  // the indexed points
  std::vector<Eigen::Vector3f> queries;
  float radius2 = 0;
  std::vector<std::vector<uint32_t>> found;  // per query

  float Radius2() const { return radius2; }
  void Leaf(const PointIndex& t, int64_t leaf, uint32_t begin, uint32_t end, const float*,
            const float*) {
    EXPECT_EQ(t.leaf_begin(leaf), begin);
    EXPECT_EQ(t.leaf_end(leaf), end);
    for (size_t q = 0; q < queries.size(); ++q)
      for (uint32_t s = begin; s < end; ++s) {
        const Eigen::Vector3f& p = (*points)[t.index(s)];
        const float dx = p.x() - queries[q].x(), dy = p.y() - queries[q].y(),
                    dz = p.z() - queries[q].z();
        float d2 = dx * dx;
        d2 += dy * dy;
        d2 += dz * dz;
        if (d2 <= radius2) found[q].push_back(t.index(s));
      }
  }
};

std::vector<Eigen::Vector3f> Cloud(int n, uint64_t seed) {
  Rng rng(seed, {});
  std::vector<Eigen::Vector3f> p;
  for (int i = 0; i < n; ++i)
    p.emplace_back(static_cast<float>(rng.Uniform(-0.05, 0.05)),
                   static_cast<float>(rng.Uniform(-0.05, 0.05)),
                   static_cast<float>(rng.Uniform(-0.01, 0.01)));
  return p;
}

// Every point within the radius of every query of a box, compared with a
// scan of all points, on clouds with duplicates, a line and a single value.
TEST(PointIndex, SearchBoxHandsOverExactlyThePointsWithinTheRadius) {
  std::vector<std::vector<Eigen::Vector3f>> clouds = {Cloud(3000, 1)};
  std::vector<Eigen::Vector3f> dup = Cloud(500, 2);
  dup.insert(dup.end(), dup.begin(), dup.end());  // every point twice
  clouds.push_back(dup);
  std::vector<Eigen::Vector3f> line;
  for (int i = 0; i < 800; ++i) line.emplace_back(1e-3f * i, 0.0f, 0.0f);
  clouds.push_back(line);
  clouds.push_back(std::vector<Eigen::Vector3f>(100, Eigen::Vector3f(0.01f, 0.02f, 0.03f)));
  for (const auto& points : clouds) {
    for (int leaf : {1, 3, 16}) {
      const PointIndex index(points, leaf);
      ASSERT_EQ(index.size(), static_cast<int64_t>(points.size()));
      Rng rng(9, {static_cast<uint64_t>(leaf)});
      for (int trial = 0; trial < 20; ++trial) {
        RecordingBatch batch;
        batch.points = &points;
        Eigen::Vector3f c = points[rng.UniformInt(points.size())];
        float lo[3], hi[3];
        for (int k = 0; k < 3; ++k) lo[k] = hi[k] = c[k];
        for (int q = 0; q < 5; ++q) {
          const Eigen::Vector3f p =
              c + Eigen::Vector3f(static_cast<float>(rng.Uniform(-2e-3, 2e-3)),
                                  static_cast<float>(rng.Uniform(-2e-3, 2e-3)),
                                  static_cast<float>(rng.Uniform(-2e-3, 2e-3)));
          batch.queries.push_back(p);
          for (int k = 0; k < 3; ++k) {
            lo[k] = std::min(lo[k], p[k]);
            hi[k] = std::max(hi[k], p[k]);
          }
        }
        batch.radius2 = static_cast<float>(std::pow(rng.Uniform(0.5e-3, 6e-3), 2));
        batch.found.resize(batch.queries.size());
        index.SearchBox(lo, hi, batch);
        for (size_t q = 0; q < batch.queries.size(); ++q) {
          std::vector<uint32_t> expected;
          for (uint32_t j = 0; j < points.size(); ++j) {
            const float dx = points[j].x() - batch.queries[q].x(),
                        dy = points[j].y() - batch.queries[q].y(),
                        dz = points[j].z() - batch.queries[q].z();
            float d2 = dx * dx;
            d2 += dy * dy;
            d2 += dz * dz;
            if (d2 <= batch.radius2) expected.push_back(j);
          }
          std::vector<uint32_t> got = batch.found[q];
          std::sort(got.begin(), got.end());
          ASSERT_EQ(got, expected) << "leaf " << leaf << " trial " << trial << " query " << q;
        }
      }
    }
  }
}

TEST(PointIndex, OrderAndLeavesAreTheSameAtOneAndTwoThreads) {
  const std::vector<Eigen::Vector3f> points = Cloud(200000, 3);
  SetThreadCount(1);
  const PointIndex a(points, 16);
  SetThreadCount(2);
  const PointIndex b(points, 16);
  SetThreadCount(0);
  ASSERT_EQ(a.num_leaves(), b.num_leaves());
  for (int64_t l = 0; l < a.num_leaves(); ++l) {
    ASSERT_EQ(a.leaf_begin(l), b.leaf_begin(l));
    ASSERT_EQ(a.leaf_end(l), b.leaf_end(l));
    ASSERT_LE(a.leaf_end(l) - a.leaf_begin(l), 16u);
    for (int k = 0; k < 3; ++k) ASSERT_EQ(a.leaf_lo(l)[k], b.leaf_lo(l)[k]);
  }
  for (uint32_t s = 0; s < points.size(); ++s) ASSERT_EQ(a.index(s), b.index(s));
}

TEST(PointIndex, EmptyAndSinglePointSetsAreSearchable) {
  const std::vector<Eigen::Vector3f> none;
  const PointIndex empty(none);
  EXPECT_EQ(empty.size(), 0);
  EXPECT_EQ(empty.num_leaves(), 0);
  RecordingBatch batch;
  batch.queries = {Eigen::Vector3f::Zero()};
  batch.found.resize(1);
  batch.radius2 = std::numeric_limits<float>::infinity();
  const float lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  empty.SearchBox(lo, hi, batch);
  EXPECT_TRUE(batch.found[0].empty());
  const std::vector<Eigen::Vector3f> one = {Eigen::Vector3f(1, 2, 3)};
  const PointIndex single(one);
  batch.points = &one;
  single.SearchBox(lo, hi, batch);
  EXPECT_EQ(batch.found[0], std::vector<uint32_t>{0});
  EXPECT_THROW(PointIndex(one, 0), Error);
}

// The matcher's per-sample answers against a scan of every target: flags,
// the nearest distance and index (ties to the lower index: the target holds
// every sample twice) and the consistency strand share.
TEST(PointIndex, MatcherAnswersEqualAScanOfEveryTarget) {
  HairModel truth, pred;
  Rng rng(5, {});
  for (int s = 0; s < 60; ++s) {
    std::vector<Eigen::Vector3f> pts;
    Eigen::Vector3f p(static_cast<float>(rng.Uniform(-0.02, 0.02)), 0.0f,
                      static_cast<float>(rng.Uniform(-0.02, 0.02)));
    for (int k = 0; k < 40; ++k) {
      pts.push_back(p);
      p += Eigen::Vector3f(static_cast<float>(rng.Uniform(-5e-4, 5e-4)), -1e-3f,
                           static_cast<float>(rng.Uniform(-5e-4, 5e-4)));
    }
    truth.AddStrand(pts);
    if (s % 3 == 0) {
      for (auto& q : pts) q += Eigen::Vector3f(2e-3f, 0, 0);
      pred.AddStrand(pts);
    }
  }
  StrandSamples ts = SampleStrands(truth, 1e-3);
  // Every target sample twice.
  const size_t n = ts.points.size();
  for (size_t i = 0; i < n; ++i) {
    ts.points.push_back(ts.points[i]);
    ts.tangents.push_back(ts.tangents[i]);
    ts.strand.push_back(ts.strand[i]);
  }
  const StrandSamples ps = SampleStrands(pred, 1e-3);
  const StrandSampleIndex target(ts.points, ts.tangents, ts.strand);
  SampleMatcherOptions mo;
  mo.collect_nearest_index = true;
  const SampleMatches m = MatchStrandSamples(ps, target, mo, /*collect_strands=*/true);
  const float r2 = 9e-6f, cos30 = static_cast<float>(std::cos(Radians(30.0)));
  std::vector<int32_t> match(ps.NumPoints(), -1);
  for (int64_t i = 0; i < ps.NumPoints(); ++i) {
    float best = std::numeric_limits<float>::infinity(), match_d2 = best;
    uint32_t best_j = 0;
    for (uint32_t j = 0; j < ts.points.size(); ++j) {
      const Eigen::Vector3f d = ts.points[j] - ps.points[i];
      float d2 = d.x() * d.x();
      d2 += d.y() * d.y();
      d2 += d.z() * d.z();
      if (d2 < best) {
        best = d2;
        best_j = j;
      }
      const bool passes = d2 <= r2 && std::abs(ps.tangents[i].dot(ts.tangents[j])) > cos30;
      if (passes && (d2 < match_d2 || (d2 == match_d2 && ts.strand[j] < match[i]))) {
        match_d2 = d2;
        match[i] = ts.strand[j];
      }
    }
    EXPECT_FLOAT_EQ(m.nearest_m[i], std::sqrt(best)) << i;
    EXPECT_EQ(m.nearest_index[i], best_j) << i;
    EXPECT_LT(best_j, n) << "a tie goes to the lower index";
  }
  int64_t matched = 0;
  for (int64_t s = 0; s < ps.NumStrands(); ++s) {
    std::vector<int32_t> hits;
    for (int64_t i = ps.offsets[s]; i < ps.offsets[s + 1]; ++i)
      if (match[i] >= 0) hits.push_back(match[i]);
    int64_t most = 0;
    for (int32_t h : hits) most = std::max<int64_t>(most, std::count(hits.begin(), hits.end(), h));
    matched += most;
    EXPECT_FLOAT_EQ(m.best_strand_share[s],
                    static_cast<float>(static_cast<double>(most) /
                                       (ps.offsets[s + 1] - ps.offsets[s])))
        << s;
  }
  EXPECT_GT(matched, 0);
}

}  // namespace
}  // namespace hairlab
