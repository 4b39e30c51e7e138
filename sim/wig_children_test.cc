#include "sim/wig_children.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/parallel.h"
#include "sim/placement.h"
#include "sim/strand_file_wig.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

const Head& TestHead() {
  static const Head head = Head::Build(HeadOptions{}, ".");
  return head;
}

// The scalp point above the head in direction `dir` from the cranium centre.
Eigen::Vector3f ScalpAt(const Eigen::Vector3f& dir) {
  const Head& head = TestHead();
  Eigen::Vector3f p = head.cranium_centre() + 0.3f * dir.normalized();
  for (int it = 0; it < 40; ++it) p -= head.SignedDistance(p) * head.Gradient(p);
  return p + 0.0003f * head.Gradient(p);
}

// A straight guide from `root` along `dir`: `n` points over `length`.
std::vector<Eigen::Vector3f> Straight(const Eigen::Vector3f& root, const Eigen::Vector3f& dir,
                                      float length, int n) {
  std::vector<Eigen::Vector3f> s;
  for (int k = 0; k < n; ++k) s.push_back(root + (length * k / (n - 1)) * dir.normalized());
  return s;
}

// Guides rooted over the top of the head, combed outward and down.
HairModel CapOfGuides(int rows, std::vector<int32_t>* layer) {
  HairModel h;
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < rows; ++j) {
      const float a = -0.6f + 1.2f * i / (rows - 1), b = -0.6f + 1.2f * j / (rows - 1);
      const Eigen::Vector3f dir(a, 1.0f, b);
      const Eigen::Vector3f root = ScalpAt(dir);
      std::vector<Eigen::Vector3f> s;
      Eigen::Vector3f p = root;
      const Eigen::Vector3f out = Eigen::Vector3f(a, 0.3f, b).normalized();
      for (int k = 0; k < 16; ++k) {
        s.push_back(p);
        p += 0.015f * (out * std::exp(-0.2f * k) + Eigen::Vector3f(0, -1, 0) * (1 - std::exp(-0.2f * k))).normalized();
      }
      h.AddStrand(s);
      layer->push_back(0);
    }
  return h;
}

TEST(WigChildren, AChildOfTwoParallelGuidesLiesBetweenThemAndIsParallel) {
  // Two parallel guides standing up from the top of the head, 6 mm apart.
  const Eigen::Vector3f up(0, 1, 0);
  const Eigen::Vector3f r0 = ScalpAt(Eigen::Vector3f(-0.02f, 1, 0));
  const Eigen::Vector3f r1 = ScalpAt(Eigen::Vector3f(0.02f, 1, 0));
  HairModel guides;
  guides.AddStrand(Straight(r0, up, 0.1f, 12));
  guides.AddStrand(Straight(r1, up, 0.1f, 12));
  ChildrenOptions o;
  o.per_guide = 20;
  o.noise_m = 0;  // the pure interpolation (and clumping toward the parent)
  std::vector<int64_t> parent;
  const HairModel c = MakeChildren(guides, {0, 0}, o, TestHead(), 3, &parent);
  ASSERT_EQ(c.NumStrands(), 40);
  const Eigen::Vector3f across = (r1 - r0).normalized();
  const float gap = (r1 - r0).norm();
  for (int64_t i = 0; i < c.NumStrands(); ++i) {
    const auto s = c.Strand(i);
    ASSERT_EQ(s.size(), 12u);
    EXPECT_EQ(parent[i], i / 20);
    for (size_t k = 0; k < s.size(); ++k) {
      // Between the two guides' points at the same arc length (along the
      // line joining them, and within 1 mm of that line).
      const Eigen::Vector3f a = guides.Strand(0)[k], b = guides.Strand(1)[k];
      const float u = (s[k] - a).dot(across) / gap;
      EXPECT_GE(u, -0.02f) << "child " << i << " point " << k;
      EXPECT_LE(u, 1.02f) << "child " << i << " point " << k;
      const Eigen::Vector3f on_line = a + u * (b - a);
      EXPECT_LT((s[k] - on_line).norm(), 0.001f) << "child " << i << " point " << k;
    }
    // Parallel to the guides.
    const Eigen::Vector3f d = (s.back() - s.front()).normalized();
    EXPECT_GT(d.dot(up), std::cos(1.0f * 3.14159f / 180)) << "child " << i;
  }
  // With the default per-child noise the children stay nearly parallel (the
  // tip offset, up to 3.75 mm on each axis over 10 cm, turns them by < 3.1 deg).
  o.noise_m = ChildrenOptions{}.noise_m;
  const HairModel noisy = MakeChildren(guides, {0, 0}, o, TestHead(), 3);
  for (int64_t i = 0; i < noisy.NumStrands(); ++i) {
    const auto s = noisy.Strand(i);
    EXPECT_GT((s.back() - s.front()).normalized().dot(up), std::cos(3.1f * 3.14159f / 180));
  }
}

TEST(WigChildren, NoChildPointIsInsideTheHead) {
  // Guides that graze the head (they start on the scalp and run tangentially
  // across it, dipping in between their points): their interpolations and
  // noisy children would enter the head without the push-out.
  std::vector<int32_t> layer;
  HairModel guides = CapOfGuides(6, &layer);
  ChildrenOptions o;
  o.per_guide = 30;
  o.noise_m = 0.01;
  const HairModel c = MakeChildren(guides, layer, o, TestHead(), 7);
  ASSERT_EQ(c.NumStrands(), 36 * 30);
  float deepest = 0;
  for (const Eigen::Vector3f& p : c.points) deepest = std::min(deepest, TestHead().SignedDistance(p));
  EXPECT_GE(deepest, 0.0f);
  const PlacementStats st = CheckPlacement(TestHead(), c);
  EXPECT_TRUE(st.Ok()) << st.Report();
  EXPECT_EQ(st.points_inside, 0);
}

TEST(WigChildren, TheCountFollowsTheOption) {
  ChildrenOptions o;
  EXPECT_EQ(ChildrenPerGuide(o, 4867), 17);   // Ruby: 4867 x 18 = 87,606 fibres
  EXPECT_EQ(ChildrenPerGuide(o, 11400), 7);   // Sintel full: 91,200
  EXPECT_EQ(ChildrenPerGuide(o, 100), 899);   // Bangs_100: 90,000
  EXPECT_EQ(ChildrenPerGuide(o, 200000), 0);  // more guides than the target
  o.fibres = 1000;
  EXPECT_EQ(ChildrenPerGuide(o, 36), 27);  // round(1000 / 36) - 1
  o.per_guide = 5;
  EXPECT_EQ(ChildrenPerGuide(o, 36), 5);
  o.enabled = false;
  EXPECT_EQ(ChildrenPerGuide(o, 36), 0);
  std::vector<int32_t> layer;
  const HairModel guides = CapOfGuides(6, &layer);
  for (int64_t per : {0, 1, 9}) {
    ChildrenOptions p;
    p.per_guide = per;
    const HairModel c = MakeChildren(guides, layer, p, TestHead(), 1);
    EXPECT_EQ(c.NumStrands(), 36 * per);
    EXPECT_EQ(c.NumPoints(), 36 * per * 16);
  }
  ChildrenOptions f;
  f.fibres = 36 * 10;
  EXPECT_EQ(MakeChildren(guides, layer, f, TestHead(), 1).NumStrands() + 36, 360);
}

TEST(WigChildren, TheSameSeedGivesTheSameChildrenAtOneAndTwoThreads) {
  std::vector<int32_t> layer;
  const HairModel guides = CapOfGuides(7, &layer);
  ChildrenOptions o;
  o.per_guide = 25;
  HairModel one, two;
  const int threads = ThreadCount();
  SetThreadCount(1);
  one = MakeChildren(guides, layer, o, TestHead(), 11);
  SetThreadCount(2);
  two = MakeChildren(guides, layer, o, TestHead(), 11);
  SetThreadCount(threads);
  ASSERT_EQ(one.offsets, two.offsets);
  ASSERT_EQ(one.points.size(), two.points.size());
  for (size_t k = 0; k < one.points.size(); ++k) ASSERT_EQ(one.points[k], two.points[k]) << k;
  const HairModel other = MakeChildren(guides, layer, o, TestHead(), 12);
  EXPECT_NE(other.points[100], one.points[100]);
}

TEST(WigChildren, ChildrenStayWithinTheirLayer) {
  // Two layers rooted at the same places, one 5 cm long and one 20 cm long:
  // every child has its own layer's length.
  const Eigen::Vector3f up(0, 1, 0);
  HairModel guides;
  std::vector<int32_t> layer;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3f r = ScalpAt(Eigen::Vector3f(-0.03f + 0.02f * i, 1, 0));
    guides.AddStrand(Straight(r, up, 0.05f, 8));
    layer.push_back(0);
    guides.AddStrand(Straight(r + Eigen::Vector3f(0, 0, 0.001f), up, 0.2f, 8));
    layer.push_back(1);
  }
  ChildrenOptions o;
  o.per_guide = 10;
  std::vector<int64_t> parent;
  const HairModel c = MakeChildren(guides, layer, o, TestHead(), 2, &parent);
  const std::vector<double> len = c.StrandLengths();
  for (int64_t i = 0; i < c.NumStrands(); ++i)
    EXPECT_NEAR(len[i], layer[parent[i]] == 0 ? 0.05 : 0.2, 0.01) << i;
}

TEST(WigChildren, OptionsAreChecked) {
  ChildrenOptions o;
  o.clump = 2;
  EXPECT_ERROR_HAS(CheckOptions(o), "clump");
  o = ChildrenOptions{};
  o.parents = 0;
  EXPECT_ERROR_HAS(CheckOptions(o), "parents");
  o = ChildrenOptions{};
  o.noise_m = -1;
  EXPECT_ERROR_HAS(CheckOptions(o), "noise_m");
}

}  // namespace
}  // namespace hairlab
