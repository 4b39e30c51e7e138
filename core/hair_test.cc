#include "core/hair.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "core/error.h"

namespace hairlab {
namespace {

using Eigen::Vector3f;

HairModel TwoStrands() {
  HairModel h;
  const std::vector<Vector3f> a = {{0, 0, 0}, {1, 0, 0}, {1, 2, 0}};
  const std::vector<Vector3f> b = {{-1, -1, -1}, {0, 0, 3}};
  h.AddStrand(a);
  h.AddStrand(b);
  return h;
}

TEST(HairModel, AddStrandBuildsOffsets) {
  const HairModel h = TwoStrands();
  EXPECT_EQ(h.NumStrands(), 2);
  EXPECT_EQ(h.NumPoints(), 5);
  EXPECT_EQ(h.offsets, (std::vector<int64_t>{0, 3, 5}));
  EXPECT_EQ(h.StrandSize(1), 2);
  EXPECT_EQ(h.Strand(1)[0], Vector3f(-1, -1, -1));
  EXPECT_FALSE(h.HasRadius());
  EXPECT_NO_THROW(h.Validate("two"));
}

TEST(HairModel, AttributesMustBeGivenForAllOrNone) {
  HairModel h;
  const std::vector<Vector3f> p = {{0, 0, 0}, {1, 0, 0}};
  const std::vector<float> r = {1, 2};
  h.AddStrand(p, r);
  EXPECT_TRUE(h.HasRadius());
  EXPECT_THROW(h.AddStrand(p), Error);  // radius missing now
  const std::vector<float> wrong = {1};
  EXPECT_THROW(h.AddStrand(p, wrong), Error);
  HairModel other = TwoStrands();
  EXPECT_THROW(h.Append(other), Error);
}

TEST(HairModel, AppendShiftsOffsets) {
  HairModel h = TwoStrands();
  h.Append(TwoStrands());
  EXPECT_EQ(h.offsets, (std::vector<int64_t>{0, 3, 5, 8, 10}));
  EXPECT_EQ(h.Strand(2)[2], Vector3f(1, 2, 0));
  HairModel empty;
  empty.Append(h);
  EXPECT_EQ(empty.offsets, h.offsets);
}

TEST(HairModel, BoundsTransformScale) {
  HairModel h = TwoStrands();
  const Eigen::AlignedBox3f box = h.Bounds();
  EXPECT_EQ(box.min(), Vector3f(-1, -1, -1));
  EXPECT_EQ(box.max(), Vector3f(1, 2, 3));
  EXPECT_TRUE(HairModel().Bounds().isEmpty());

  // 90 degrees about +z, then +10 in x: (1, 0, 0) -> (0, 1, 0) -> (10, 1, 0).
  const Rigid3 t = Rigid3::FromAxisAngle(Eigen::Vector3d(0, 0, std::numbers::pi / 2), {10, 0, 0});
  h.Transform(t);
  EXPECT_LT((h.points[1] - Vector3f(10, 1, 0)).norm(), 1e-6);
  EXPECT_LT((h.points[2] - Vector3f(8, 1, 0)).norm(), 1e-6);
  const double len_before = TwoStrands().TotalLength();
  EXPECT_NEAR(h.TotalLength(), len_before, 1e-5);

  HairModel s = TwoStrands();
  s.radius = {1, 1, 1, 2, 2};
  s.Scale(0.001);
  EXPECT_FLOAT_EQ(s.points[2].y(), 0.002f);
  EXPECT_FLOAT_EQ(s.radius[3], 0.002f);
  EXPECT_NEAR(s.TotalLength(), len_before * 0.001, 1e-9);
}

TEST(HairModel, StrandLengths) {
  const HairModel h = TwoStrands();
  const std::vector<double> len = h.StrandLengths();
  ASSERT_EQ(len.size(), 2u);
  EXPECT_NEAR(len[0], 3.0, 1e-12);
  EXPECT_NEAR(len[1], std::sqrt(1.0 + 1.0 + 16.0), 1e-6);
  EXPECT_NEAR(h.TotalLength(), len[0] + len[1], 1e-12);
}

TEST(HairModel, ValidateCatchesNanAndBadOffsets) {
  HairModel h = TwoStrands();
  h.points[3].y() = std::numeric_limits<float>::quiet_NaN();
  try {
    h.Validate("model.hair");
    FAIL() << "NaN not caught";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("model.hair"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("point 3"), std::string::npos) << e.what();
  }
  h = TwoStrands();
  h.points[0].x() = std::numeric_limits<float>::infinity();
  EXPECT_THROW(h.Validate("x"), Error);

  h = TwoStrands();
  h.offsets = {0, 4, 3, 5};  // decreasing
  EXPECT_THROW(h.Validate("x"), Error);
  h.offsets = {1, 3, 5};  // does not start at 0
  EXPECT_THROW(h.Validate("x"), Error);
  h.offsets = {0, 3, 6};  // past the points
  EXPECT_THROW(h.Validate("x"), Error);
  h.offsets = {0, 3};  // short of the points
  EXPECT_THROW(h.Validate("x"), Error);
  h.offsets = {};
  EXPECT_THROW(h.Validate("x"), Error);
  h = TwoStrands();
  h.radius = {1, 2};  // wrong size
  EXPECT_THROW(h.Validate("x"), Error);
  h.radius = {1, 2, -1, 1, 1};  // negative
  EXPECT_THROW(h.Validate("x"), Error);
  h = TwoStrands();
  h.colors.assign(4, Vector3f::Zero());
  EXPECT_THROW(h.Validate("x"), Error);
}

TEST(Resample, StraightTenCentimetresAtOneMillimetre) {
  HairModel h;
  // An uneven polyline along +x, 10 cm long.
  const std::vector<Vector3f> p = {{0, 0, 0}, {0.0137f, 0, 0}, {0.05f, 0, 0}, {0.1f, 0, 0}};
  const std::vector<float> r = {1.0f, 1.137f, 1.5f, 2.0f};  // linear in x: 1 + 10 x
  h.AddStrand(p, r);
  const HairModel out = ResampleByArcLength(h, 0.001);
  ASSERT_EQ(out.NumStrands(), 1);
  ASSERT_EQ(out.NumPoints(), 101);
  ASSERT_TRUE(out.HasRadius());
  for (int k = 0; k < 101; ++k) {
    EXPECT_NEAR(out.points[k].x(), 0.001 * k, 1e-7) << k;
    EXPECT_EQ(out.points[k].y(), 0.0f);
    EXPECT_NEAR(out.radius[k], 1.0 + 10.0 * 0.001 * k, 1e-5) << k;
  }
  for (int k = 1; k < 101; ++k)
    EXPECT_NEAR((out.points[k] - out.points[k - 1]).norm(), 0.001, 1e-7) << k;
}

TEST(Resample, LastIntervalShorterAndShortStrands) {
  HairModel h;
  h.AddStrand(std::vector<Vector3f>{{0, 0, 0}, {0, 0.0105f, 0}});       // 10.5 mm
  h.AddStrand(std::vector<Vector3f>{{0, 0, 0}, {0, 0, 0.0004f}});       // shorter than a step
  h.AddStrand(std::vector<Vector3f>{{5, 5, 5}});                        // single point: dropped
  h.AddStrand(std::vector<Vector3f>{{1, 1, 1}, {1, 1, 1}, {1, 1, 1}});  // zero length
  const HairModel out = ResampleByArcLength(h, 0.001);
  ASSERT_EQ(out.NumStrands(), 3);
  ASSERT_EQ(out.StrandSize(0), 12);  // 0, 1, ..., 10 mm and the end at 10.5 mm
  EXPECT_NEAR(out.Strand(0)[10].y(), 0.010, 1e-7);
  EXPECT_NEAR(out.Strand(0)[11].y(), 0.0105, 1e-7);
  ASSERT_EQ(out.StrandSize(1), 2);
  EXPECT_EQ(out.Strand(1)[1], Vector3f(0, 0, 0.0004f));
  EXPECT_EQ(out.StrandSize(2), 2);
  EXPECT_THROW(ResampleByArcLength(h, 0.0), Error);
  EXPECT_THROW(ResampleByArcLength(h, -1.0), Error);
  EXPECT_THROW(ResampleByArcLength(h, std::nan("")), Error);
}

TEST(Resample, CircleArc) {
  // A quarter circle of radius 5 cm as a fine polyline (sag 1.5e-8 m).
  const double r = 0.05;
  const int n = 1000;
  std::vector<Vector3f> p;
  for (int i = 0; i < n; ++i) {
    const double a = std::numbers::pi / 2 * i / (n - 1);
    p.emplace_back(static_cast<float>(r * std::cos(a)), static_cast<float>(r * std::sin(a)), 0.f);
  }
  HairModel h;
  h.AddStrand(p);
  const double step = 0.002;
  const HairModel out = ResampleByArcLength(h, step);
  const double arc = h.TotalLength();
  EXPECT_NEAR(arc, r * std::numbers::pi / 2, 1e-6);
  // floor(78.54 mm / 2 mm) = 39 steps, plus the end point.
  ASSERT_EQ(out.NumPoints(), static_cast<int64_t>(std::floor(arc / step)) + 2);
  const double chord = 2 * r * std::sin(step / (2 * r));
  for (int64_t k = 0; k < out.NumPoints(); ++k) {
    EXPECT_NEAR(out.points[k].cast<double>().norm(), r, 1e-6) << k;
    if (k > 0 && k + 1 < out.NumPoints()) {
      EXPECT_NEAR((out.points[k] - out.points[k - 1]).cast<double>().norm(), chord, 1e-6) << k;
    }
  }
  EXPECT_EQ(out.points.back(), p.back());
}

TEST(StrandTangents, StraightBentAndDegenerate) {
  std::vector<Vector3f> t;
  StrandTangents(std::vector<Vector3f>{{0, 0, 0}, {2, 0, 0}, {5, 0, 0}}, &t);
  ASSERT_EQ(t.size(), 3u);
  for (const Vector3f& v : t) EXPECT_LT((v - Vector3f(1, 0, 0)).norm(), 1e-6);
  StrandTangents(std::vector<Vector3f>{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}}, &t);
  EXPECT_LT((t[0] - Vector3f(1, 0, 0)).norm(), 1e-6);
  EXPECT_LT((t[1] - Vector3f(1, 1, 0).normalized()).norm(), 1e-6);
  EXPECT_LT((t[2] - Vector3f(0, 1, 0)).norm(), 1e-6);
  StrandTangents(std::vector<Vector3f>{{3, 3, 3}}, &t);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0], Vector3f::Zero());
  StrandTangents(std::vector<Vector3f>{{3, 3, 3}, {3, 3, 3}}, &t);
  EXPECT_EQ(t[1], Vector3f::Zero());
}

TEST(HairStats, KnownValues) {
  HairModel h;
  h.AddStrand(std::vector<Vector3f>{{0, 0, 0}, {1, 0, 0}});                        // length 1
  h.AddStrand(std::vector<Vector3f>{{0, 0, 0}, {0, 2, 0}, {0, 2, 1}});             // length 3
  h.AddStrand(std::vector<Vector3f>{{0, 0, 0}, {0, 0, 1}, {0, 0, 2}, {0, 0, 4}});  // length 4
  const HairStats st = ComputeHairStats(h);
  EXPECT_EQ(st.strands, 3);
  EXPECT_EQ(st.points, 9);
  EXPECT_EQ(st.min_points, 2);
  EXPECT_EQ(st.max_points, 4);
  EXPECT_DOUBLE_EQ(st.mean_points, 3.0);
  EXPECT_DOUBLE_EQ(st.min_length_m, 1.0);
  EXPECT_DOUBLE_EQ(st.median_length_m, 3.0);
  EXPECT_NEAR(st.mean_length_m, 8.0 / 3.0, 1e-12);
  EXPECT_DOUBLE_EQ(st.max_length_m, 4.0);
  EXPECT_DOUBLE_EQ(st.total_length_m, 8.0);
  EXPECT_EQ(st.bounds.max(), Vector3f(1, 2, 4));
  const HairStats empty = ComputeHairStats(HairModel());
  EXPECT_EQ(empty.strands, 0);
  EXPECT_EQ(empty.points, 0);
}

}  // namespace
}  // namespace hairlab
