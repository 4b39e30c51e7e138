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

// The real iai_kinect2 room (a chair, a board, dark clothes, nobody in
// view): no head, so no hair and an empty model, written whole.
TEST(Reconstruct, RealRoomWithoutAHeadGivesAnEmptyModelAndEveryFile) {
  HAIRLAB_REQUIRE_SHARED_DATA();
  const std::filesystem::path rec = testing::SharedDataDir() / "kinect" / "iai_alberttjc";
  if (!std::filesystem::exists(rec / "calib_color.yaml")) GTEST_SKIP() << rec << " is absent";
  for (const char* frame : {"0000", "0001"}) {
    testing::ScratchDir scratch;
    IaiImportOptions io;
    io.recordings.push_back({rec, "kinect0", frame});
    const CaptureInfo info = ImportIai(io, scratch / "capture");
    ReconstructRun run;
    ReconstructOptions options;
    Reconstruct(scratch / "capture", scratch / "recon", options, run);
    const std::filesystem::path out = scratch / "recon";
    for (const char* f :
         {"guides.hair", "strands.hair", "guides.usda", "strands.usda", "guides.ply", "strands.ply",
          "rig.json", "config.json", "summary.json", "clouds/kinect0.ply", "kinect0/strands2d.json",
          "kinect0/streamlines2d.json", "kinect0/orientation.exr", "kinect0/confidence.exr",
          "kinect0/mask.png", "figures/fig6_aligned_clouds.png", "figures/fig9_guides_connection.png",
          "figures/fig10_model.png", "kinect0/figures/fig5_strands.png"})
      EXPECT_TRUE(std::filesystem::exists(out / f)) << frame << ": " << f;
    const Json summary = ReadJsonFile(out / "summary.json");
    EXPECT_EQ(summary["capture_id"], info.capture_id);
    EXPECT_FALSE(summary["head"]["found"].get<bool>()) << summary["head"].dump();
    EXPECT_NE(summary["head"]["reason"].get<std::string>().find("no head"), std::string::npos);
    EXPECT_EQ(summary["sensors"]["kinect0"]["mask"]["pixels"].get<int64_t>(), 0);
    EXPECT_EQ(summary["counts"]["guides"].get<int64_t>(), 0);
    // The empty model reads back as an empty model in every format.
    for (const char* f : {"guides.hair", "strands.hair", "guides.ply", "strands.ply"})
      EXPECT_EQ(ReadHair(out / f).NumStrands(), 0) << f;
    // Re-running from the written config gives the same options.
    ReconstructOptions again;
    OptionsFromJson(ReadJsonFile(out / "config.json"), &again, "config.json");
    EXPECT_EQ(OptionsToJson(again).dump(), OptionsToJson(options).dump());
  }
}

// With the head localisation off, the room is searched as before: the
// ablation still runs through and says so.
TEST(Reconstruct, HeadLocalisationOffSearchesTheWholeForeground) {
  HAIRLAB_REQUIRE_SHARED_DATA();
  const std::filesystem::path rec = testing::SharedDataDir() / "kinect" / "iai_alberttjc";
  if (!std::filesystem::exists(rec / "calib_color.yaml")) GTEST_SKIP() << rec << " is absent";
  testing::ScratchDir scratch;
  IaiImportOptions io;
  io.recordings.push_back({rec, "kinect0", "0000"});
  ImportIai(io, scratch / "capture");
  ReconstructRun run;
  run.figures = false;
  run.metrics_only = true;
  ReconstructOptions options;
  options.stages2d.head.enabled = false;
  Reconstruct(scratch / "capture", scratch / "recon", options, run);
  const Json summary = ReadJsonFile(scratch / "recon" / "summary.json");
  EXPECT_TRUE(summary["head"]["found"].get<bool>());
  EXPECT_NE(summary["head"]["reason"].get<std::string>().find("off"), std::string::npos);
  EXPECT_GT(summary["sensors"]["kinect0"]["mask"]["pixels"].get<int64_t>(), 0);
}

}  // namespace
}  // namespace hairlab
