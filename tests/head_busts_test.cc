// The head localisation (recon/head.h) on simulated busts that the real
// `hairlab simulate` makes (a procedural head with shoulders and a sweater,
// and, with ../shared/data, the Sintel mesh bust): found in every view with
// the colour turned grey (the detector must not rely on colour), and found
// when one bust view is pasted into the real iai_kinect2 room of frame 0000
// (its depth and colour pixels over the room's where nearer).
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "core/capture.h"
#include "core/iai_import.h"
#include "recon/hair_mask.h"
#include "recon/head.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

// A small bust capture (cheap sampling; few strands), simulated once per scene.
std::filesystem::path SimulateBust(const testing::ScratchDir& dir, const std::string& name,
                                   const std::string& head_json, const std::string& wig_json) {
  const auto scene = dir / (name + ".json");
  std::ofstream(scene) << R"({"name": ")" << name << R"(", "seed": 3, "head": )" << head_json
                       << R"(, "wig": )" << wig_json << R"(,
     "hair": {"albedo_rgb": [0.13, 0.07, 0.036], "ir_reflectance": 0.12},
     "room": {"walls": [{"center_m": [0, 0, 1.0], "normal": [0, 0, -1], "width_m": 5.0, "height_m": 3.5}]},
     "depth": {"sub_rays": 4}, "color": {"samples_per_pixel": 2, "initial_samples": 1}})";
  const auto out = dir / name;
  std::string log;
  const int code = testing::RunHairlab(
      "simulate --scene " + scene.string() + " --out " + out.string() + " --no-preview --no-log", &log);
  EXPECT_EQ(code, 0) << log;
  return out;
}

cv::Mat Grey(const cv::Mat& bgr) {
  cv::Mat g, out;
  cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
  cv::cvtColor(g, out, cv::COLOR_GRAY2BGR);
  return out;
}

void ExpectHeadInEveryGreyView(const std::filesystem::path& capture) {
  const CaptureInfo info = ReadCaptureInfo(capture);
  for (const Sensor& s : info.sensors) {
    SensorFrames f = ReadSensorFrames(capture, s);
    f.color = Grey(f.color);
    HeadSummary sum;
    const HeadLocation h = LocateHead(s, f, HeadLocatorOptions(), &sum);
    EXPECT_TRUE(h.found) << capture.filename() << " " << s.name << ": " << h.reason << " | "
                         << sum.BriefReport();
    // The head sits about 0.8 m from every sensor (the rig's distance).
    if (h.found) EXPECT_NEAR(h.centre_depth.norm(), 0.8, 0.12) << s.name;
  }
}

TEST(HeadBusts, ProceduralBustWithShouldersIsFoundInEveryGreyView) {
  testing::ScratchDir dir;
  const auto cap = SimulateBust(dir, "bust", R"({"body": true})",
                                R"({"num_strands": 6000, "length_m": 0.3, "length_sigma_m": 0.015})");
  ExpectHeadInEveryGreyView(cap);
}

TEST(HeadBusts, SintelMeshBustIsFoundInEveryGreyView) {
  HAIRLAB_REQUIRE_SHARED_DATA();
  const auto data = testing::SharedDataDir();
  if (!std::filesystem::exists(data / "heads" / "sintel.obj")) GTEST_SKIP() << "no sintel.obj";
  testing::ScratchDir dir;
  const auto cap = SimulateBust(
      dir, "sintel",
      R"({"body": true, "mesh_file": ")" + (data / "heads" / "sintel.obj").string() +
          R"(", "mesh_units": "cm", "mesh_translation_m": [0, -0.34, 0]})",
      R"({"strand_file": ")" + (data / "hair" / "sintel_hair.tfx").string() +
          R"(", "strand_units": "cm", "strand_translation_m": [0, -0.34, 0], "wisp_size": 2})");
  ExpectHeadInEveryGreyView(cap);
}

TEST(HeadBusts, ABustPastedIntoTheRealRoomIsFoundAndTheRoomAloneIsNot) {
  HAIRLAB_REQUIRE_SHARED_DATA();
  const auto rec = testing::SharedDataDir() / "kinect" / "iai_alberttjc";
  if (!std::filesystem::exists(rec / "calib_color.yaml")) GTEST_SKIP() << rec << " is absent";
  testing::ScratchDir dir;
  IaiImportOptions io;
  io.recordings.push_back({rec, "kinect0", "0000"});
  const CaptureInfo room_info = ImportIai(io, dir / "room");
  const Sensor& room_sensor = room_info.sensors[0];
  const SensorFrames room = ReadSensorFrames(dir / "room", room_sensor);
  EXPECT_FALSE(LocateHead(room_sensor, room, HeadLocatorOptions()).found);

  const auto cap = SimulateBust(dir, "bust", R"({"body": true})",
                                R"({"num_strands": 6000, "length_m": 0.3, "length_sigma_m": 0.015})");
  const CaptureInfo info = ReadCaptureInfo(cap);
  for (const Sensor& s : info.sensors) {
    const SensorFrames bust = ReadSensorFrames(cap, s);
    SensorFrames f = room;
    f.depth_mm = room.depth_mm.clone();
    f.color = room.color.clone();
    // The subject: the bust's depth pixels nearer than its simulated wall
    // (1.5 m), pasted where nearer than the room; its colour where its depth
    // foreground projects.
    for (int y = 0; y < f.depth_mm.rows; ++y)
      for (int x = 0; x < f.depth_mm.cols; ++x) {
        const uint16_t b = bust.depth_mm.at<uint16_t>(y, x), r = f.depth_mm.at<uint16_t>(y, x);
        if (b > 0 && b < 1500 && (r == 0 || b < r)) f.depth_mm.at<uint16_t>(y, x) = b;
      }
    MaskOptions mo;
    mo.max_depth_m = 1.5;
    const cv::Mat fg = DepthForegroundInColor(s, bust.depth_mm, mo);
    bust.color.copyTo(f.color, fg);
    f.color = Grey(f.color);
    HeadSummary sum;
    const HeadLocation h = LocateHead(room_sensor, f, HeadLocatorOptions(), &sum);
    EXPECT_TRUE(h.found) << s.name << ": " << h.reason << " | " << sum.BriefReport();
    if (h.found) EXPECT_NEAR(h.centre_depth.norm(), 0.8, 0.12) << s.name;
  }
}

}  // namespace
}  // namespace hairlab
