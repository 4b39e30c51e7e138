#include "sim/wig_style.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/math.h"
#include "core/parallel.h"
#include "sim/placement.h"
#include "sim/scene.h"
#include "sim/wig.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

const Head& TestHead() {
  static const Head head = Head::Build(HeadOptions{}, ".");
  return head;
}

WigOptions StyledWig(const std::string& kind, int64_t strands) {
  WigOptions o;
  o.num_strands = strands;
  o.wisp_size = 100;
  o.style.kind = kind;
  return o;
}

float LowY(const Head& head) {
  return head.top_y() - static_cast<float>(head.options().hairline_back_m);
}

// Every bundled procedural style scene: at least 95 % of the roots within
// 5 mm of the scalp and no point more than 1 mm inside the head.
class StyleScenePlacement : public ::testing::TestWithParam<const char*> {};

TEST_P(StyleScenePlacement, RootsOnTheScalpAndNothingInsideTheHead) {
  const PlacementStats st = CheckScenePlacement(
      testing::SourceDir() / "scenes" / (std::string(GetParam()) + ".json"),
      {"wig.num_strands=10000"});
  EXPECT_TRUE(st.Ok()) << GetParam() << ": " << st.Report();
  EXPECT_EQ(st.strands, 10000) << GetParam();
}

INSTANTIATE_TEST_SUITE_P(BundledScenes, StyleScenePlacement,
                         ::testing::Values("side_swept", "layered", "ponytail", "messy"));

TEST(WigStyle, EachStyleIsTheSameAtOneAndTwoThreads) {
  for (const char* kind : {"side_swept", "layered", "ponytail", "messy"}) {
    const WigOptions o = StyledWig(kind, 1200);
    SetThreadCount(1);
    const Wig a = GenerateWig(o, TestHead(), 7, ".");
    SetThreadCount(2);
    const Wig b = GenerateWig(o, TestHead(), 7, ".");
    SetThreadCount(0);
    ASSERT_EQ(a.strands.offsets, b.strands.offsets) << kind;
    EXPECT_EQ(a.wisp_id, b.wisp_id) << kind;
    EXPECT_TRUE(a.strands.points == b.strands.points) << kind;
  }
}

TEST(WigStyle, NoneLeavesThePlainWigAsItWas) {
  WigOptions plain;
  plain.num_strands = 800;
  WigOptions none = plain;
  none.style.sweep_length_m = 0.3;  // style options without a style change nothing
  none.style.layer_angle_deg = 60;
  none.style.flyaway_share = 0.5;
  const Wig a = GenerateWig(plain, TestHead(), 3, ".");
  const Wig b = GenerateWig(none, TestHead(), 3, ".");
  EXPECT_TRUE(a.strands.points == b.strands.points);
  const Wig c = GenerateWig(StyledWig("messy", 800), TestHead(), 3, ".");
  EXPECT_FALSE(a.strands.points == c.strands.points);
}

TEST(WigStyle, LayeredLengthsFollowTheLayersTopShortest) {
  WigOptions o = StyledWig("layered", 3000);
  o.style.layer_lengths_m = {0.10, 0.20, 0.30};
  o.style.layer_length_sigma_m = 0.0;
  o.style.layer_jitter = 0.0;
  const Wig wig = GenerateWig(o, TestHead(), 1, ".");
  const StyleField field(o.style, TestHead(), o.parting_x_m, LowY(TestHead()));
  double sum[3] = {0, 0, 0};
  int count[3] = {0, 0, 0};
  const std::vector<double> lengths = wig.strands.StrandLengths();
  for (int64_t i = 0; i < wig.strands.NumStrands(); ++i) {
    const float f = field.HeightShare(wig.strands.Strand(i)[0]);
    const int layer = std::min(2, static_cast<int>((1 - f) * 3));
    sum[layer] += lengths[i];
    ++count[layer];
  }
  for (int l = 0; l < 3; ++l) {
    ASSERT_GT(count[l], 100) << l;
    EXPECT_NEAR(sum[l] / count[l], o.style.layer_lengths_m[l], 0.01) << l;
  }
}

// The share of a ponytail wig's strands that pass within 2 tie radii of the
// tie, and of those whose tip hangs at least 5 cm below it.
struct TieShares {
  double through = 0;
  double below = 0;
};

TieShares PonytailTieShares(const WigOptions& o, const Head& head, uint64_t seed) {
  const Wig wig = GenerateWig(o, head, seed, ".");
  const StyleField field(o.style, head, o.parting_x_m, LowY(head));
  int64_t through = 0, below = 0;
  const int64_t n = wig.strands.NumStrands();
  for (int64_t i = 0; i < n; ++i) {
    const auto s = wig.strands.Strand(i);
    float nearest = 1;
    for (const auto& p : s) nearest = std::min(nearest, (p - field.tie()).norm());
    if (nearest < 2 * o.style.tie_radius_m) ++through;
    if (s.back().y() < field.tie().y() - 0.05f) ++below;
  }
  return {static_cast<double>(through) / n, static_cast<double>(below) / n};
}

TEST(WigStyle, PonytailStrandsPassThroughTheTie) {
  // The bundled scene (its head with the body) and the style's defaults on a
  // plain head, at the scene's fibre length (the front strands need ~25 cm
  // to reach the tie).
  const Scene scene =
      LoadScene(testing::SourceDir() / "scenes" / "ponytail.json", {"wig.num_strands=3000"});
  const Head scene_head = Head::Build(scene.options.head, scene.base_dir);
  WigOptions plain = StyledWig("ponytail", 3000);
  plain.length_m = scene.options.wig.length_m;
  struct Case {
    const char* name;
    WigOptions wig;
    const Head* head;
  };
  for (const Case& c : {Case{"scene", scene.options.wig, &scene_head},
                        Case{"defaults", plain, &TestHead()}}) {
    const TieShares t = PonytailTieShares(c.wig, *c.head, 1);
    EXPECT_GE(t.through, 0.9) << c.name << ": " << t.through << " through the tie";
    EXPECT_GE(t.below, 0.8) << c.name << ": " << t.below << " hang 5 cm below it";
  }
}

// The median angle between a ponytail strand's direction and its nearest
// neighbour's, 1.5-3 cm before the strands reach the tie: where the hand
// gathers them into their slots.
double PonytailConvergenceSpreadDeg(const WigOptions& o) {
  const Wig wig = GenerateWig(o, TestHead(), 1, ".");
  const StyleField field(o.style, TestHead(), o.parting_x_m, LowY(TestHead()));
  std::vector<Eigen::Vector3f> points, tangents;
  for (int64_t i = 0; i < wig.strands.NumStrands(); ++i) {
    const auto s = wig.strands.Strand(i);
    for (size_t k = 1; k < s.size(); ++k) {
      const float d = (s[k] - field.tie()).norm();
      if (d > 0.015f && d < 0.03f && k % 3 == 0) {
        points.push_back(s[k]);
        tangents.push_back((s[k] - s[k - 1]).normalized());
      }
    }
  }
  std::vector<double> angles;
  for (size_t i = 0; i < points.size(); i += 7) {
    float best = 1e9f;
    size_t nearest = i;
    for (size_t j = 0; j < points.size(); ++j) {
      const float d = (points[j] - points[i]).squaredNorm();
      if (j != i && d < best && d > 1e-8f) {
        best = d;
        nearest = j;
      }
    }
    const float c = std::abs(tangents[i].dot(tangents[nearest]));
    angles.push_back(Degrees(std::acos(std::min(1.0f, c))));
  }
  return angles.empty() ? 0 : Median(angles);
}

// Slots given or taken around the band cross the strands on their way in
// (about 6, 9.5 and 11 deg at jitter 0, 45 and 90 on this wig).
TEST(WigStyle, PonytailSlotJitterCrossesTheConvergingStrands) {
  // Strays and wisp turns off: they cross strands everywhere.
  WigOptions o = StyledWig("ponytail", 2000);
  o.length_m = 0.3;
  o.style.stray_share = 0;
  o.style.wisp_turn_deg = 0;
  std::vector<double> spread;
  for (double jitter : {0.0, 45.0, 90.0}) {
    o.style.slot_jitter_deg = jitter;
    spread.push_back(PonytailConvergenceSpreadDeg(o));
  }
  EXPECT_GT(spread[1], spread[0] + 2.0) << "jitter 0: " << spread[0] << " deg, 45: " << spread[1];
  EXPECT_GT(spread[2], spread[1]) << "jitter 45: " << spread[1] << " deg, 90: " << spread[2];
}

TEST(WigStyle, SideSweptStrandsCrossTheCrownToTheFarSide) {
  WigOptions o = StyledWig("side_swept", 3000);
  o.parting_x_m = 0.045;
  const Wig wig = GenerateWig(o, TestHead(), 1, ".");
  const StyleField field(o.style, TestHead(), o.parting_x_m, LowY(TestHead()));
  double swept_dx = 0, low_dx = 0;
  int swept = 0, low = 0;
  for (int64_t i = 0; i < wig.strands.NumStrands(); ++i) {
    const auto s = wig.strands.Strand(i);
    const float dx = s[s.size() / 2].x() - s[0].x();
    const float f = field.HeightShare(s[0]);
    if (s[0].x() < o.parting_x_m && f > 0.7f) {
      swept_dx += dx;
      ++swept;
    } else if (f < 0.3f) {
      low_dx += std::abs(dx);
      ++low;
    }
  }
  ASSERT_GT(swept, 100);
  ASSERT_GT(low, 100);
  EXPECT_LT(swept_dx / swept, -0.03);        // across the crown toward -x
  EXPECT_LT(low_dx / low, 0.5 * std::abs(swept_dx / swept));  // the hair below falls
}

TEST(WigStyle, MessyFlyawaysAndWispTurns) {
  WigStyleOptions o;
  o.kind = "messy";
  const StyleField field(o, TestHead(), 0.0, LowY(TestHead()));
  ScalpPoint root;
  root.position = Eigen::Vector3f(0, 0.1f, -0.05f);
  int flyaways = 0, strays = 0, other_turns = 0;
  double turn2 = 0;
  const int n = 20000;
  std::vector<float> wisp_turn(n / 100, 100.0f);  // 100: none seen yet
  for (int i = 0; i < n; ++i) {
    const StrandStyle st = field.Draw(1, i, i / 100, root);
    if (st.flyaway) {
      ++flyaways;
      EXPECT_GT(st.lift_rad, 0.5f);
      EXPECT_FALSE(st.stray);
      continue;
    }
    if (st.stray) {
      ++strays;
      continue;
    }
    turn2 += st.wisp_turn_rad * st.wisp_turn_rad;
    // One turn per wisp for all but its flyaways and strays.
    float& t = wisp_turn[i / 100];
    if (t == 100.0f) t = st.wisp_turn_rad;
    if (st.wisp_turn_rad != t) ++other_turns;
  }
  EXPECT_EQ(other_turns, 0);
  EXPECT_NEAR(static_cast<double>(flyaways) / n, o.flyaway_share, 0.01);
  EXPECT_NEAR(static_cast<double>(strays) / (n - flyaways), o.stray_share, 0.015);
  EXPECT_NEAR(std::sqrt(turn2 / (n - flyaways - strays)) * 180 / M_PI, o.wisp_turn_deg, 5.0);
}

TEST(WigStyle, BadOptionsNameTheOption) {
  WigOptions o = StyledWig("curtain", 100);
  try {
    GenerateWig(o, TestHead(), 1, ".");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("style.kind"), std::string::npos) << e.what();
  }
  o.style.kind = "layered";
  o.style.layer_lengths_m.clear();
  EXPECT_THROW(GenerateWig(o, TestHead(), 1, "."), Error);
  o.style.layer_lengths_m = {0.1};
  o.style.tie_radius_m = 0;
  EXPECT_THROW(GenerateWig(o, TestHead(), 1, "."), Error);
  o.style.tie_radius_m = 0.012;
  o.style.slot_jitter_deg = -1;
  EXPECT_THROW(GenerateWig(o, TestHead(), 1, "."), Error);
}

}  // namespace
}  // namespace hairlab
