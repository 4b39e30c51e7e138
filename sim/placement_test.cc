#include "sim/placement.h"

#include <gtest/gtest.h>

#include "tests/testing.h"

namespace hairlab {
namespace {

const Head& ProceduralHead() {
  static const Head head = Head::Build(HeadOptions{}, ".");
  return head;
}

// A strand from the top of the head straight up, its root `lift` above the scalp.
std::vector<Eigen::Vector3f> UpStrand(float x, float lift) {
  const Head& head = ProceduralHead();
  Eigen::Vector3f root(x, head.top_y() + 0.05f, 0.0f);
  for (int it = 0; it < 30; ++it) root -= head.SignedDistance(root) * head.Gradient(root);
  std::vector<Eigen::Vector3f> s;
  for (int k = 0; k < 10; ++k) s.push_back(root + Eigen::Vector3f(0, lift + 0.01f * k, 0));
  return s;
}

TEST(Placement, StrandsOnTheScalpPass) {
  HairModel h;
  for (int i = 0; i < 20; ++i) h.AddStrand(UpStrand(0.002f * i - 0.02f, 0.001f));
  const PlacementStats st = CheckPlacement(ProceduralHead(), h);
  EXPECT_TRUE(st.Ok()) << st.Report();
  EXPECT_EQ(st.roots_on_scalp, 20);
  EXPECT_EQ(st.points_inside, 0);
  EXPECT_NEAR(st.median_root_distance_m, 0.001, 3e-4);
}

TEST(Placement, FloatingRootsAndPointsInsideTheHeadFail) {
  HairModel floating;
  for (int i = 0; i < 20; ++i) floating.AddStrand(UpStrand(0.002f * i - 0.02f, i < 2 ? 0.001f : 0.02f));
  PlacementStats st = CheckPlacement(ProceduralHead(), floating);
  EXPECT_FALSE(st.Ok()) << st.Report();
  EXPECT_EQ(st.roots_on_scalp, 2);
  EXPECT_NEAR(st.RootFraction(), 0.1, 1e-9);

  HairModel dipping;
  for (int i = 0; i < 20; ++i) dipping.AddStrand(UpStrand(0.002f * i - 0.02f, 0.001f));
  std::vector<Eigen::Vector3f> s = UpStrand(0.0f, 0.001f);
  s[4] = ProceduralHead().cranium_centre();  // deep inside
  dipping.AddStrand(s);
  st = CheckPlacement(ProceduralHead(), dipping);
  EXPECT_FALSE(st.Ok()) << st.Report();
  EXPECT_EQ(st.points_inside, 1);
  EXPECT_EQ(st.deepest_strand, 20);
  EXPECT_GT(st.deepest_m, 0.05);
  EXPECT_NE(st.Report().find("1 of 210 points"), std::string::npos) << st.Report();
}

TEST(Placement, TheDefaultSceneIsPlaced) {
  const PlacementStats st = CheckScenePlacement(testing::SourceDir() / "scenes" / "default.json",
                                                {"wig.num_strands=3000"});
  EXPECT_TRUE(st.Ok()) << st.Report();
}

}  // namespace
}  // namespace hairlab

namespace hairlab {
namespace {

// The bundled strand-file scenes, each on the bust its hair was made for, with
// their default children: at least 95 % of the roots within 5 mm of the scalp
// and no point more than 1 mm inside the head.
class StrandFileScenePlacement : public ::testing::TestWithParam<const char*> {};

TEST_P(StrandFileScenePlacement, RootsOnTheScalpAndNothingInsideTheHead) {
  HAIRLAB_REQUIRE_SHARED_DATA();
  const PlacementStats st =
      CheckScenePlacement(testing::SourceDir() / "scenes" / (std::string(GetParam()) + ".json"));
  EXPECT_TRUE(st.Ok()) << GetParam() << ": " << st.Report();
  EXPECT_GE(st.strands, 60000) << GetParam() << ": " << st.Report();
  EXPECT_LE(st.strands, 120000) << GetParam() << ": " << st.Report();
}

INSTANTIATE_TEST_SUITE_P(BundledScenes, StrandFileScenePlacement,
                         ::testing::Values("ruby", "sintel_full", "bangs", "sintel"));

}  // namespace
}  // namespace hairlab
