#include "sim/embree_scene.h"

#include <vector>

#include <gtest/gtest.h>

namespace hairlab {
namespace {

// Three strands laid out one after another in the curve buffer (with the NaN
// vertex between two): each hit reports its own true strand, albedo scale and
// tangent, and a ray through where a segment joining two strands would lie
// hits nothing.
TEST(EmbreeScene, CurveHitsReportTheirStrandAndNothingJoinsStrands) {
  SceneOptions options;
  options.hair.albedo_variation = 0.3;
  SceneGeometry g;
  g.fibre_radius_m = 1e-3f;
  const std::vector<Eigen::Vector3f> s0{{0, 0, 0}, {0.1f, 0, 0}, {0.2f, 0, 0}};
  const std::vector<Eigen::Vector3f> s1{{0.2f, 0.05f, 0}, {0.1f, 0.05f, 0}, {0, 0.05f, 0}};
  const std::vector<Eigen::Vector3f> s2{{0, 0.1f, 0}, {0, 0.2f, 0}};
  g.hair.AddStrand(s0);
  g.hair.AddStrand(s1);
  g.hair.AddStrand(s2);
  g.strand_ids = {7, 3, 5};
  const EmbreeScene scene(std::move(g), options);
  EXPECT_EQ(scene.num_curve_segments(), 5);
  const Eigen::Vector3f dir(0, 0, 1);
  struct Case {
    Eigen::Vector3f at;
    int32_t strand;
    Eigen::Vector3f tangent;
  };
  const std::vector<Case> cases{{{0.05f, 0, 0}, 7, {1, 0, 0}},
                                {{0.15f, 0, 0}, 7, {1, 0, 0}},
                                {{0.15f, 0.05f, 0}, 3, {-1, 0, 0}},
                                {{0.05f, 0.05f, 0}, 3, {-1, 0, 0}},
                                {{0, 0.15f, 0}, 5, {0, 1, 0}}};
  for (const Case& c : cases) {
    const Hit hit = scene.Intersect(c.at - dir, dir);
    ASSERT_EQ(hit.surface, Surface::kHair) << c.at.transpose();
    EXPECT_EQ(hit.strand, c.strand);
    EXPECT_NEAR((hit.tangent - c.tangent).norm(), 0, 1e-6);
    EXPECT_EQ(hit.albedo_scale, scene.StrandAlbedoScale(c.strand));
    EXPECT_NEAR(hit.t, 1.0f, 2e-3f);
  }
  // Where the joins of strand 0's end to strand 1's start, and of strand 1's
  // end to strand 2's start, would be.
  for (const Eigen::Vector3f at : {Eigen::Vector3f(0.2f, 0.025f, 0), Eigen::Vector3f(0, 0.075f, 0)})
    EXPECT_FALSE(scene.Intersect(at - dir, dir).Valid()) << at.transpose();
  for (const Eigen::Vector3f at : {Eigen::Vector3f(0.1f, 0.025f, 0), Eigen::Vector3f(0.1f, 0.075f, 0)})
    EXPECT_FALSE(scene.Intersect(at - dir, dir).Valid()) << at.transpose();
}

// A recording holds the calls made while it was set, and replaying them gives
// the same hits.
TEST(EmbreeScene, RayRecordingReplaysTheSameCalls) {
  SceneOptions options;
  SceneGeometry g;
  g.fibre_radius_m = 1e-3f;
  const std::vector<Eigen::Vector3f> s0{{0, 0, 0}, {0.2f, 0, 0}};
  g.hair.AddStrand(s0);
  g.strand_ids = {0};
  const EmbreeScene scene(std::move(g), options);
  Eigen::Vector3f org[16], dir[16];
  for (int i = 0; i < 16; ++i) {
    org[i] = Eigen::Vector3f(0.02f * i, 0, -1);
    dir[i] = Eigen::Vector3f(0, 0, 1);
  }
  Hit hits[16];
  EmbreeScene::RayRecording rec;
  scene.SetRayRecording(&rec);
  scene.Intersect16(16, org, dir, 0.0f, hits);
  scene.Intersect(org[0], dir[0]);
  scene.SetRayRecording(nullptr);
  scene.Intersect(org[1], dir[1]);  // not recorded
  ASSERT_EQ(rec.batches.size(), 2u);
  EXPECT_EQ(rec.rays(), 17);
  int hit_count = 0;
  for (const Hit& h : hits) hit_count += h.Valid();
  EXPECT_EQ(hit_count, 11);  // x = 0, 0.02, ..., 0.2
  // The checksum sums geomIDs: 0 for a hit, RTC_INVALID_GEOMETRY_ID (2^32 - 1) for a miss.
  const int64_t none = 0xFFFFFFFFll;
  EXPECT_EQ(scene.Replay(rec, true), (16 - hit_count) * none + 0);
}

}  // namespace
}  // namespace hairlab
