#include "eval/strand_metrics.h"

#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/parallel.h"
#include "core/rng.h"

namespace hairlab {
namespace {

constexpr double kPi = std::numbers::pi;

// A sparse wig: a 5 x 5 grid of strands 20 mm apart in x and z (farther than
// every threshold), each hanging down -y for `length` metres and bending in
// the x-y plane on an arc of radius 0.2 m, sampled every `spacing` metres.
HairModel SparseCurves(double spacing = 0.5e-3, double length = 0.1, double bend_radius = 0.2) {
  HairModel hair;
  for (int i = 0; i < 5; ++i) {
    for (int j = 0; j < 5; ++j) {
      const Eigen::Vector3d root(0.02 * i, 0.0, 0.02 * j);
      const int n = static_cast<int>(std::round(length / spacing));
      std::vector<Eigen::Vector3f> pts;
      for (int k = 0; k <= n; ++k) {
        const double a = (length * k / n) / bend_radius;  // arc angle
        const Eigen::Vector3d p =
            root + Eigen::Vector3d(bend_radius * (1 - std::cos(a)), -bend_radius * std::sin(a), 0);
        pts.push_back(p.cast<float>());
      }
      hair.AddStrand(pts);
    }
  }
  return hair;
}

// Straight vertical strands on the same grid.
HairModel SparseLines(double length = 0.1) {
  HairModel hair;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) {
      std::vector<Eigen::Vector3f> pts;
      for (int k = 0; k <= 100; ++k)
        pts.emplace_back(0.02f * i, static_cast<float>(-length * k / 100), 0.02f * j);
      hair.AddStrand(pts);
    }
  return hair;
}

HairModel Shifted(HairModel hair, const Eigen::Vector3f& d) {
  for (auto& p : hair.points) p += d;
  return hair;
}

// Each strand of `hair` cut into pieces of `pieces` equal point runs
// (neighbouring pieces share their cut point).
HairModel CutInto(const HairModel& hair, int pieces) {
  HairModel out;
  for (int64_t s = 0; s < hair.NumStrands(); ++s) {
    auto strand = hair.Strand(s);
    const int64_t n = strand.size();
    for (int p = 0; p < pieces; ++p) {
      const int64_t a = (n - 1) * p / pieces, b = (n - 1) * (p + 1) / pieces;
      out.AddStrand(strand.subspan(a, b - a + 1));
    }
  }
  return out;
}

void ExpectAll(const StrandMetrics::PerThreshold& values, double expected, const char* what) {
  for (int k = 0; k < kNumThresholds; ++k) {
    ASSERT_TRUE(values[k].has_value()) << what << " " << kMatchThresholds[k].key;
    EXPECT_NEAR(*values[k], expected, 1e-9) << what << " " << kMatchThresholds[k].key;
  }
}

TEST(StrandMetrics, IdenticalSetsScoreOneEverywhere) {
  const HairModel truth = SparseCurves();
  std::vector<uint8_t> visible(truth.NumPoints(), 1);
  const StrandMetrics m = ComputeStrandMetrics(truth, truth, visible);
  ExpectAll(m.precision, 1, "precision");
  ExpectAll(m.recall, 1, "recall");
  ExpectAll(m.recall_visible, 1, "recall_visible");
  ExpectAll(m.f1, 1, "f1");
  ExpectAll(m.f1_visible, 1, "f1_visible");
  ExpectAll(m.directed_precision, 1, "directed precision");
  ExpectAll(m.directed_recall, 1, "directed recall");
  ExpectAll(m.directed_f1, 1, "directed f1");
  EXPECT_NEAR(*m.mean_error_pred_to_true_mm, 0, 1e-6);
  EXPECT_NEAR(*m.mean_error_true_to_pred_mm, 0, 1e-6);
  EXPECT_NEAR(*m.median_error_pred_to_true_mm, 0, 1e-6);
  EXPECT_NEAR(*m.strand_consistency, 1, 1e-9);
  EXPECT_NEAR(*m.true_length_covered, 1, 1e-9);
  EXPECT_EQ(m.pred_strands, 25);
  EXPECT_EQ(m.true_strands, 25);
  EXPECT_EQ(m.true_points, 25 * 101);  // 100 mm at 1 mm: 101 samples a strand
  EXPECT_EQ(m.pred_points, m.true_points);
  EXPECT_NEAR(m.true_mean_length_mm, 100, 1e-3);
}

TEST(StrandMetrics, CopyShiftedBy2p5mmMatchesAt3mmNotAt2mm) {
  const HairModel truth = SparseCurves();
  // Along z: perpendicular to every strand (they bend in the x-y plane).
  const HairModel pred = Shifted(truth, {0, 0, 2.5e-3f});
  const StrandMetrics m = ComputeStrandMetrics(pred, truth, {});
  EXPECT_NEAR(*m.precision[0], 0, 1e-9);
  EXPECT_NEAR(*m.recall[0], 0, 1e-9);
  for (int k = 1; k < kNumThresholds; ++k) {
    EXPECT_NEAR(*m.precision[k], 1, 1e-9) << kMatchThresholds[k].key;
    EXPECT_NEAR(*m.recall[k], 1, 1e-9) << kMatchThresholds[k].key;
    EXPECT_NEAR(*m.directed_f1[k], 1, 1e-9) << kMatchThresholds[k].key;
  }
  EXPECT_NEAR(*m.mean_error_pred_to_true_mm, 2.5, 1e-3);
  EXPECT_NEAR(*m.median_error_true_to_pred_mm, 2.5, 1e-3);
  EXPECT_NEAR(*m.strand_consistency, 1, 1e-9);
  EXPECT_NEAR(*m.true_length_covered, 1, 1e-9);
  // No visibility given: undefined, not 0.
  EXPECT_FALSE(m.recall_visible[1].has_value());
  EXPECT_FALSE(m.f1_visible[1].has_value());
}

TEST(StrandMetrics, TangentsTurnedBy25DegFail20AndPass30) {
  const HairModel truth = SparseLines();
  // Pieces 2 mm long centred every 2 mm on each true line, turned by 25
  // degrees about z: their samples lie within 0.43 mm of the line, all with
  // a 25 degree tangent error, pointing down like the truth.
  const double a = 25.0 * kPi / 180.0;
  const Eigen::Vector3f half(static_cast<float>(1e-3 * std::sin(a)),
                             static_cast<float>(-1e-3 * std::cos(a)), 0);
  HairModel pred;
  for (int64_t s = 0; s < truth.NumStrands(); ++s) {
    const Eigen::Vector3f root = truth.Strand(s)[0];
    for (int c = 1; c < 50; ++c) {
      const Eigen::Vector3f centre = root + Eigen::Vector3f(0, -2e-3f * c, 0);
      const std::vector<Eigen::Vector3f> piece = {centre - half, centre + half};
      pred.AddStrand(piece);
    }
  }
  const StrandMetrics m = ComputeStrandMetrics(pred, truth, {});
  EXPECT_NEAR(*m.precision[0], 0, 1e-9);
  EXPECT_NEAR(*m.recall[0], 0, 1e-9);
  EXPECT_NEAR(*m.directed_precision[0], 0, 1e-9);
  EXPECT_NEAR(*m.precision[1], 1, 1e-9);
  EXPECT_NEAR(*m.directed_precision[1], 1, 1e-9);
  // The true line runs 1 mm past the last piece's end at each side: all
  // within 2 mm, so recall is 1 too.
  EXPECT_NEAR(*m.recall[1], 1, 1e-9);
}

TEST(StrandMetrics, HalfTheStrandsRemovedGivesRecallHalfPrecisionOne) {
  const HairModel truth = SparseCurves();
  HairModel pred;
  for (int64_t s = 0; s < truth.NumStrands(); s += 2) pred.AddStrand(truth.Strand(s));
  // 13 of 25 kept: take one more out to keep exactly half of 24 strands.
  HairModel truth24;
  for (int64_t s = 0; s < 24; ++s) truth24.AddStrand(truth.Strand(s));
  HairModel pred12;
  for (int64_t s = 0; s < 24; s += 2) pred12.AddStrand(truth.Strand(s));
  const StrandMetrics m = ComputeStrandMetrics(pred12, truth24, {});
  for (int k = 0; k < kNumThresholds; ++k) {
    EXPECT_NEAR(*m.recall[k], 0.5, 0.01) << kMatchThresholds[k].key;
    EXPECT_NEAR(*m.precision[k], 1, 1e-9) << kMatchThresholds[k].key;
    EXPECT_NEAR(*m.f1[k], 2 * 0.5 / 1.5, 0.01) << kMatchThresholds[k].key;
  }
  EXPECT_NEAR(*m.strand_consistency, 0.5, 1e-9);
  EXPECT_NEAR(*m.true_length_covered, 0.5, 1e-6);
  EXPECT_NEAR(*m.mean_error_pred_to_true_mm, 0, 1e-6);
  EXPECT_GT(*m.mean_error_true_to_pred_mm, 9.0);  // the dropped half lies >= 20 mm away
}

TEST(StrandMetrics, EveryStrandCutInTwoHalvesConsistency) {
  const HairModel truth = SparseCurves();
  const StrandMetrics m = ComputeStrandMetrics(CutInto(truth, 2), truth, {});
  EXPECT_NEAR(*m.strand_consistency, 0.5, 0.01);
  EXPECT_NEAR(*m.precision[1], 1, 1e-9);
  EXPECT_NEAR(*m.recall[1], 1, 1e-9);
  EXPECT_EQ(m.pred_strands, 50);
  const StrandMetrics m4 = ComputeStrandMetrics(CutInto(truth, 4), truth, {});
  EXPECT_NEAR(*m4.strand_consistency, 0.25, 0.01);
}

TEST(StrandMetrics, SamplingDensityOfTheSameCurvesLeavesScoresUnchanged) {
  const HairModel truth = SparseCurves(0.5e-3);
  const Eigen::Vector3f shift(0, 0, 2.5e-3f);
  const StrandMetrics fine = ComputeStrandMetrics(Shifted(SparseCurves(0.25e-3), shift), truth, {});
  const StrandMetrics coarse = ComputeStrandMetrics(Shifted(SparseCurves(4e-3), shift), truth, {});
  for (int k = 0; k < kNumThresholds; ++k) {
    EXPECT_NEAR(*fine.precision[k], *coarse.precision[k], 0.01) << kMatchThresholds[k].key;
    EXPECT_NEAR(*fine.recall[k], *coarse.recall[k], 0.01) << kMatchThresholds[k].key;
  }
  EXPECT_NEAR(*fine.mean_error_pred_to_true_mm, *coarse.mean_error_pred_to_true_mm, 0.02);
  EXPECT_NEAR(*fine.strand_consistency, *coarse.strand_consistency, 0.01);
  EXPECT_NEAR(static_cast<double>(fine.pred_points), static_cast<double>(coarse.pred_points), 25);
  // And the truth itself at another density scores 1.
  const StrandMetrics self = ComputeStrandMetrics(SparseCurves(4e-3), truth, {});
  EXPECT_NEAR(*self.precision[0], 1, 1e-9);
  EXPECT_NEAR(*self.recall[0], 1, 1e-9);
  EXPECT_LT(*self.mean_error_pred_to_true_mm, 0.05);
}

TEST(StrandMetrics, RecallAgainstAHandMadeVisibility) {
  // Four strands; 0 and 1 seen by some sensor, 2 and 3 not; strand 3 only its
  // upper half seen.
  const HairModel all = SparseLines();
  HairModel truth;
  for (int s = 0; s < 4; ++s) truth.AddStrand(all.Strand(s));
  std::vector<uint8_t> visible(truth.NumPoints(), 0);
  for (int64_t i = truth.offsets[0]; i < truth.offsets[2]; ++i) visible[i] = 1;
  for (int64_t i = truth.offsets[3]; i < truth.offsets[3] + 51; ++i) visible[i] = 4;  // bit 2
  HairModel pred01;  // strands 0 and 1
  pred01.AddStrand(truth.Strand(0));
  pred01.AddStrand(truth.Strand(1));
  StrandMetrics m = ComputeStrandMetrics(pred01, truth, visible);
  EXPECT_NEAR(*m.recall[1], 0.5, 1e-9);
  // Visible: strands 0, 1 (101 samples each) and the upper 51 of strand 3.
  EXPECT_EQ(m.visible_true_points, 101 + 101 + 51);
  EXPECT_NEAR(*m.recall_visible[1], 202.0 / 253.0, 1e-9);
  EXPECT_NEAR(*m.f1_visible[1], 2 * (202.0 / 253.0) / (1 + 202.0 / 253.0), 1e-9);
  HairModel pred23;
  pred23.AddStrand(truth.Strand(2));
  pred23.AddStrand(truth.Strand(3));
  m = ComputeStrandMetrics(pred23, truth, visible);
  EXPECT_NEAR(*m.recall[1], 0.5, 1e-9);
  EXPECT_NEAR(*m.recall_visible[1], 51.0 / 253.0, 1e-9);
}

TEST(StrandMetrics, ReversedStrandsFailOnlyTheDirectedVariant) {
  const HairModel truth = SparseCurves();
  HairModel reversed;
  for (int64_t s = 0; s < truth.NumStrands(); ++s) {
    auto st = truth.Strand(s);
    std::vector<Eigen::Vector3f> pts(st.rbegin(), st.rend());
    reversed.AddStrand(pts);
  }
  const StrandMetrics m = ComputeStrandMetrics(reversed, truth, {});
  ExpectAll(m.precision, 1, "precision");
  ExpectAll(m.recall, 1, "recall");
  ExpectAll(m.directed_precision, 0, "directed precision");
  ExpectAll(m.directed_recall, 0, "directed recall");
}

TEST(StrandMetrics, EmptyPredictionGivesNullsNotZeros) {
  const HairModel truth = SparseCurves();
  const StrandMetrics m = ComputeStrandMetrics(HairModel{}, truth, {});
  EXPECT_FALSE(m.precision[1].has_value());
  EXPECT_FALSE(m.f1[1].has_value());
  EXPECT_FALSE(m.directed_precision[1].has_value());
  EXPECT_NEAR(*m.recall[1], 0, 1e-12);  // defined: no true sample is matched
  EXPECT_FALSE(m.mean_error_pred_to_true_mm.has_value());
  EXPECT_FALSE(m.mean_error_true_to_pred_mm.has_value());
  EXPECT_FALSE(m.median_error_true_to_pred_mm.has_value());
  EXPECT_NEAR(*m.strand_consistency, 0, 1e-12);
  EXPECT_NEAR(*m.true_length_covered, 0, 1e-12);
  const Json j = m.ToJson();
  EXPECT_TRUE(j["precision"]["3mm_30deg"].is_null());
  EXPECT_TRUE(j["f1"]["2mm_20deg"].is_null());
  EXPECT_TRUE(j["recall_visible"]["2mm_20deg"].is_null());
  EXPECT_TRUE(j["mean_error_mm"]["pred_to_true"].is_null());
  EXPECT_EQ(j["recall"]["3mm_30deg"].get<double>(), 0.0);
  EXPECT_EQ(j["counts"]["pred_points"].get<int64_t>(), 0);
}

TEST(StrandMetrics, EmptyTruthIsAnError) {
  EXPECT_THROW(ComputeStrandMetrics(SparseCurves(), HairModel{}, {}), Error);
  HairModel single_points;
  single_points.AddStrand(std::vector<Eigen::Vector3f>{{0, 0, 0}});
  EXPECT_THROW(ComputeStrandMetrics(SparseCurves(), single_points, {}), Error);
}

TEST(StrandMetrics, SamplesAtEqualArcLengthWithUnitTangents) {
  HairModel hair;
  // An L: 10 mm along x then 5.5 mm along -y, given as three points.
  hair.AddStrand(std::vector<Eigen::Vector3f>{{0, 0, 0}, {0.01f, 0, 0}, {0.01f, -0.0055f, 0}});
  std::vector<uint8_t> flags = {1, 2, 3};
  const StrandSamples s = SampleStrands(hair, 1e-3, flags);
  ASSERT_EQ(s.NumPoints(), 17);  // 0..15 mm and the end at 15.5 mm
  EXPECT_NEAR((s.points[16] - Eigen::Vector3f(0.01f, -0.0055f, 0)).norm(), 0, 1e-7);
  EXPECT_NEAR((s.points[12] - Eigen::Vector3f(0.01f, -0.002f, 0)).norm(), 0, 1e-7);
  EXPECT_NEAR(s.tangents[3].x(), 1, 1e-6);
  EXPECT_NEAR(s.tangents[14].y(), -1, 1e-6);
  for (const auto& t : s.tangents) EXPECT_NEAR(t.norm(), 1, 1e-6);
  EXPECT_EQ(s.flag[2], 1);   // 2 mm: nearest input point 0
  EXPECT_EQ(s.flag[8], 2);   // 8 mm: nearest input point 1
  EXPECT_EQ(s.flag[15], 3);  // 15 mm: nearest input point 2 (at 15.5)
  double total = 0;
  for (float w : s.weights) total += w;
  EXPECT_NEAR(total, 0.0155, 1e-7);
}

// Random wandering strands in a 6 cm box: some samples near others, most far.
HairModel RandomWalks(int strands, uint64_t seed) {
  HairModel hair;
  for (int s = 0; s < strands; ++s) {
    Rng rng(seed, {static_cast<uint64_t>(s)});
    auto normal3 = [&rng] {
      return Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()).cast<float>().eval();
    };
    Eigen::Vector3f p =
        Eigen::Vector3d(rng.Uniform(0, 0.06), rng.Uniform(0, 0.06), rng.Uniform(0, 0.06))
            .cast<float>();
    Eigen::Vector3f d = normal3();
    std::vector<Eigen::Vector3f> pts;
    const int n = 20 + static_cast<int>(rng.Uniform(0, 60));
    for (int k = 0; k < n; ++k) {
      pts.push_back(p);
      d = (d.normalized() + 0.3f * normal3()).normalized();
      p += d * static_cast<float>(rng.Uniform(0.3e-3, 1.5e-3));
    }
    hair.AddStrand(pts);
  }
  return hair;
}

// The nearest distances (searched with a radius carried along each strand,
// point_matcher.cc) and the matches agree with brute force.
// SampleStrands fills its samples in parallel: the samples, with the
// skipped strands left out of the offsets, must not depend on the thread count.
TEST(StrandMetrics, SamplesAreTheSameAtOneAndTwoThreadsAndSkipDegenerateStrands) {
  HairModel hair;
  std::vector<uint8_t> flags;
  for (int s = 0; s < 600; ++s) {
    Rng rng(5, {static_cast<uint64_t>(s)});
    std::vector<Eigen::Vector3f> pts;
    const int n = s % 97 == 0 ? 1 : 2 + static_cast<int>(rng.UniformInt(40));
    Eigen::Vector3f p(rng.Uniform(-0.1, 0.1), rng.Uniform(-0.1, 0.1), rng.Uniform(-0.1, 0.1));
    for (int k = 0; k < n; ++k) {
      pts.push_back(p);
      // Strand 5 has zero length; the others take uneven steps of 0-3 mm.
      if (s != 5)
        p += Eigen::Vector3f(rng.Uniform(-1e-3, 1e-3), -rng.Uniform(0, 2e-3),
                             rng.Uniform(-1e-3, 1e-3));
    }
    hair.AddStrand(pts);
    for (int k = 0; k < n; ++k) flags.push_back(static_cast<uint8_t>(rng.UniformInt(2)));
  }
  SetThreadCount(1);
  const StrandSamples one = SampleStrands(hair, 1e-3, flags);
  SetThreadCount(2);
  const StrandSamples two = SampleStrands(hair, 1e-3, flags);
  SetThreadCount(0);
  // Strands 0, 97, ... (one point) and 5 (zero length) are skipped.
  const int64_t skipped = 1 + (599 / 97 + 1);
  EXPECT_EQ(one.NumStrands(), 600 - skipped);
  ASSERT_EQ(one.NumPoints(), two.NumPoints());
  EXPECT_EQ(one.offsets, two.offsets);
  EXPECT_EQ(one.strand, two.strand);
  EXPECT_EQ(one.flag, two.flag);
  for (int64_t i = 0; i < one.NumPoints(); ++i) {
    ASSERT_EQ(one.points[i], two.points[i]) << i;
    ASSERT_EQ(one.tangents[i], two.tangents[i]) << i;
    ASSERT_EQ(one.weights[i], two.weights[i]) << i;
  }
  for (int64_t s = 0; s < one.NumStrands(); ++s) {
    const int32_t input = one.strand[one.offsets[s]];
    EXPECT_NE(input % 97, 0);
    EXPECT_NE(input, 5);
    for (int64_t i = one.offsets[s]; i < one.offsets[s + 1]; ++i) EXPECT_EQ(one.strand[i], input);
  }
}

TEST(StrandMetrics, NearestDistancesAndMatchesEqualBruteForce) {
  const HairModel truth = RandomWalks(120, 3), pred = RandomWalks(40, 4);
  const StrandMetrics m = ComputeStrandMetrics(pred, truth, {});
  const StrandSamples ps = SampleStrands(pred, 1e-3), ts = SampleStrands(truth, 1e-3);
  auto brute = [](const StrandSamples& q, const StrandSamples& t, double* mean_mm,
                  std::array<int64_t, kNumThresholds>* hits) {
    double sum = 0;
    hits->fill(0);
    for (int64_t i = 0; i < q.NumPoints(); ++i) {
      double best = std::numeric_limits<double>::infinity();
      std::array<bool, kNumThresholds> hit{};
      for (int64_t j = 0; j < t.NumPoints(); ++j) {
        const double d = (q.points[i] - t.points[j]).cast<double>().norm();
        best = std::min(best, d);
        const double c = std::abs(q.tangents[i].dot(t.tangents[j]));
        for (int k = 0; k < kNumThresholds; ++k) {
          const double a = kMatchThresholds[k].angle_deg;
          const bool angle_ok = a >= 90 || c > std::cos(a * kPi / 180);
          hit[k] = hit[k] || (d <= kMatchThresholds[k].distance_mm * 1e-3 && angle_ok);
        }
      }
      sum += best;
      for (int k = 0; k < kNumThresholds; ++k) (*hits)[k] += hit[k];
    }
    *mean_mm = 1e3 * sum / q.NumPoints();
  };
  double mean_pt = 0, mean_tp = 0;
  std::array<int64_t, kNumThresholds> pred_hits, true_hits;
  brute(ps, ts, &mean_pt, &pred_hits);
  brute(ts, ps, &mean_tp, &true_hits);
  ASSERT_GT(true_hits[3], 0);
  ASSERT_LT(true_hits[3], ts.NumPoints());  // some true samples far from every prediction
  EXPECT_NEAR(*m.mean_error_pred_to_true_mm, mean_pt, 1e-4);
  EXPECT_NEAR(*m.mean_error_true_to_pred_mm, mean_tp, 1e-4);
  for (int k = 0; k < kNumThresholds; ++k) {
    EXPECT_NEAR(*m.precision[k], static_cast<double>(pred_hits[k]) / ps.NumPoints(), 1e-12);
    EXPECT_NEAR(*m.recall[k], static_cast<double>(true_hits[k]) / ts.NumPoints(), 1e-12);
  }
}

// A truth prepared once scores each prediction as a one-off call does.
TEST(StrandMetrics, PreparedTruthGivesTheSameScores) {
  const HairModel truth = SparseCurves();
  std::vector<uint8_t> visible(truth.NumPoints(), 0);
  for (size_t i = 0; i < visible.size(); i += 3) visible[i] = 1;
  const StrandMetricsTruth prepared(truth, visible);
  for (const HairModel& pred : {Shifted(truth, {2.5e-3f, 0, 0}), CutInto(truth, 3)}) {
    const Json once = ComputeStrandMetrics(pred, truth, visible).ToJson();
    const Json shared = ComputeStrandMetrics(pred, prepared).ToJson();
    EXPECT_EQ(once.dump(), shared.dump());
  }
  StrandMetricsOptions other;
  other.resample_step_mm = 2;
  EXPECT_THROW(ComputeStrandMetrics(truth, prepared, other), Error);
}

TEST(StrandMetrics, OptionsAreChecked) {
  StrandMetricsOptions o;
  o.consistency_threshold = "3mm_31deg";
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.resample_step_mm = 0;
  EXPECT_THROW(o.Check(), Error);
  EXPECT_EQ(MatchThresholdIndex("4mm_90deg"), 3);
}

}  // namespace
}  // namespace hairlab
