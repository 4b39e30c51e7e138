#include "bench/embree_calls.h"

#include <vector>

#include <gtest/gtest.h>

#include "sim/embree_scene.h"

namespace hairlab::bench {
namespace {

// One strand along x at y = z = 0, 2 mm thick.
EmbreeScene OneStrand() {
  SceneGeometry g;
  g.fibre_radius_m = 1e-3f;
  const std::vector<Eigen::Vector3f> s0{{0, 0, 0}, {0.2f, 0, 0}};
  g.hair.AddStrand(s0);
  g.strand_ids = {0};
  return EmbreeScene(std::move(g), SceneOptions());
}

// A recording holds the Embree calls made while it was set (the scene's
// packets and single rays alike), and replaying them gives the same hits.
TEST(EmbreeCalls, RecordingReplaysTheSameCalls) {
  const EmbreeScene scene = OneStrand();
  Eigen::Vector3f org[16], dir[16];
  for (int i = 0; i < 16; ++i) {
    org[i] = Eigen::Vector3f(0.02f * i, 0, -1);
    dir[i] = Eigen::Vector3f(0, 0, 1);
  }
  Hit hits[16];
  EmbreeRecording rec;
  SetEmbreeRecording(&rec);
  scene.Intersect16(16, org, dir, 0.0f, hits);
  scene.Intersect(org[0], dir[0]);
  bool occluded[16];
  const float tfar[16] = {2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2};
  scene.Occluded16(3, org, dir, 0.0f, tfar, occluded);
  SetEmbreeRecording(nullptr);
  scene.Intersect(org[1], dir[1]);  // not recorded
  ASSERT_EQ(rec.batches.size(), 3u);
  EXPECT_EQ(rec.rays(), 16 + 1 + 3);
  EXPECT_EQ(rec.batches[2].valid, 0b111);
  int hit_count = 0;
  for (const Hit& h : hits) hit_count += h.Valid();
  EXPECT_EQ(hit_count, 11);  // x = 0, 0.02, ..., 0.2
  // The checksum sums geomIDs (0 for a hit, RTC_INVALID_GEOMETRY_ID = 2^32 - 1
  // for a miss) and the occluded flags (the first three rays all hit).
  const int64_t none = 0xFFFFFFFFll;
  EXPECT_EQ(ReplayEmbreeCalls(rec, true), (16 - hit_count) * none + 0 + 3);
  // Without tracing nothing is hit: every intersection lane is a miss.
  EXPECT_EQ(ReplayEmbreeCalls(rec, false), 17 * none);
}

// Timing counts Embree time only while it is on.
TEST(EmbreeCalls, TimingCountsOnlyWhileOn) {
  const EmbreeScene scene = OneStrand();
  const Eigen::Vector3f org(0.1f, 0, -1), dir(0, 0, 1);
  ResetEmbreeSeconds();
  for (int i = 0; i < 100; ++i) scene.Intersect(org, dir);
  EXPECT_EQ(EmbreeSeconds(), 0.0);
  SetEmbreeTiming(true);
  for (int i = 0; i < 100; ++i) scene.Intersect(org, dir);
  SetEmbreeTiming(false);
  EXPECT_GT(EmbreeSeconds(), 0.0);
  const double on = EmbreeSeconds();
  for (int i = 0; i < 100; ++i) scene.Intersect(org, dir);
  EXPECT_EQ(EmbreeSeconds(), on);
}

}  // namespace
}  // namespace hairlab::bench
