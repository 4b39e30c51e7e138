#include "recon/reconstruct.h"

#include <filesystem>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/hair_io.h"
#include "core/iai_import.h"
#include "core/json_io.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

TEST(Reconstruct, OptionsHaveTheFixedPathsAndRejectUnknownKeys) {
  ReconstructOptions o;
  SetOption(&o, "connect3d.a=7");
  SetOption(&o, "connect3d.b=41");
  SetOption(&o, "connect3d.g=0.25");
  SetOption(&o, "connect3d.cone_angle_deg=40");
  EXPECT_EQ(o.connect3d.a, 7);
  EXPECT_EQ(o.connect3d.b, 41);
  EXPECT_EQ(o.connect3d.g, 0.25);
  EXPECT_EQ(o.connect3d.cone_angle_deg, 40);
  const Json j = OptionsToJson(o);
  EXPECT_TRUE(j.contains("mask"));  // the 2D stages sit at the top level
  EXPECT_TRUE(j.contains("orientation"));
  EXPECT_TRUE(j.contains("icp"));
  EXPECT_THROW(SetOption(&o, "connect3d.alpha=1"), Error);
  // Round trip: the written config re-loads to the same options.
  ReconstructOptions back;
  OptionsFromJson(j, &back, "config.json");
  EXPECT_EQ(OptionsToJson(back).dump(), j.dump());
}

TEST(Reconstruct, DeprecatedLiftStreamlineOptionsLoadIntoTheStreamlineStage) {
  ReconstructOptions o;
  OptionsFromJson(Json::parse(R"({"lift": {"streamlines": {"separation_px": 2.0}, "min_points": 7}})"),
                  &o, "old.json");
  EXPECT_EQ(o.stages2d.streamlines.separation_px, 2.0);
  EXPECT_EQ(o.lift.min_points, 7);
  SetOption(&o, "lift.streamlines.max_turn_deg=15");
  EXPECT_EQ(o.stages2d.streamlines.max_turn_deg, 15.0);
  SetOption(&o, "streamlines.step_px=0.5");
  EXPECT_EQ(o.stages2d.streamlines.step_px, 0.5);
  const Json j = OptionsToJson(o);
  EXPECT_TRUE(j.contains("streamlines"));
  EXPECT_FALSE(j["lift"].contains("streamlines"));
  // The old and the new section together are refused.
  EXPECT_THROW(OptionsFromJson(Json::parse(R"({"lift": {"streamlines": {}}, "streamlines": {}})"),
                               &o, "both.json"),
               Error);
}

TEST(Reconstruct, RealCaptureRunsThrough) {
  HAIRLAB_REQUIRE_SHARED_DATA();
  const std::filesystem::path rec = testing::SharedDataDir() / "kinect" / "iai_alberttjc";
  if (!std::filesystem::exists(rec / "calib_color.yaml")) GTEST_SKIP() << rec << " is absent";
  testing::ScratchDir scratch;
  IaiImportOptions io;
  io.recordings.push_back({rec, "kinect0", "0000"});
  const CaptureInfo info = ImportIai(io, scratch / "capture");
  ReconstructRun run;
  run.figures = false;
  ReconstructOptions options;
  const ReconstructSummary s = Reconstruct(scratch / "capture", scratch / "recon", options, run);
  const std::filesystem::path out = scratch / "recon";
  for (const char* f : {"guides.hair", "strands.hair", "guides.usda", "strands.usda", "guides.ply",
                        "strands.ply", "rig.json", "config.json", "summary.json", "clouds/kinect0.ply",
                        "kinect0/strands2d.json", "kinect0/streamlines2d.json", "kinect0/orientation.exr"})
    EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
  const Json summary = ReadJsonFile(out / "summary.json");
  EXPECT_EQ(summary["capture_id"], info.capture_id);
  EXPECT_GT(summary["compute_seconds"].get<double>(), 0.0);
  const HairModel guides = ReadHair(out / "guides.hair");
  EXPECT_GT(guides.NumStrands(), 0);
  // Guides lie in front of the sensor, at the range of the person (0.5-4.5 m).
  const Eigen::AlignedBox3f b = guides.Bounds();
  EXPECT_GT(b.min().z(), 0.3f);
  EXPECT_LT(b.max().z(), 4.5f);
  // Re-running from the written config gives the same options.
  ReconstructOptions again;
  OptionsFromJson(ReadJsonFile(out / "config.json"), &again, "config.json");
  EXPECT_EQ(OptionsToJson(again).dump(), OptionsToJson(options).dump());
}

}  // namespace
}  // namespace hairlab
