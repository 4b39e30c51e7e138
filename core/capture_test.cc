#include "core/capture.h"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/fs.h"
#include "core/image_io.h"
#include "core/strands2d.h"
#include "core/truth.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

namespace fs = std::filesystem;

// A small two-sensor capture: reduced sizes keep the test fast.
CaptureInfo TwoSensorInfo() {
  CaptureInfo info;
  info.capture_id = "test-capture-1";
  info.provenance = "synthetic";
  info.reference_sensor = "back";
  for (const char* name : {"back", "left"}) {
    Sensor s;
    s.name = name;
    s.depth_camera = CameraModel::KinectV2Depth();
    s.color_camera = CameraModel::KinectV2Color();
    // Quarter-size color keeps the JPEG work small.
    s.color_camera.width = 480;
    s.color_camera.height = 270;
    s.color_camera.fx = s.color_camera.fy = 270.3;
    s.color_camera.cx = 239.5;
    s.color_camera.cy = 134.5;
    s.color_from_depth = Rigid3::FromAxisAngle({0.0, 0.017, 0.0}, {-0.052, -0.0005, 0.0009});
    s.depth_offset_mm = std::string(name) == "back" ? -20.25 : 13.5;
    if (std::string(name) == "left") {
      s.world_from_depth = Rigid3::FromAxisAngle({0, 2.1, 0}, {1.1, 0.0, -0.4});
    }
    info.sensors.push_back(s);
  }
  info.source = {{"scene", "unit-test"}, {"seed", 7}};
  return info;
}

SensorFrames MakeFrames(const Sensor& s, int salt) {
  SensorFrames f;
  f.depth_mm.create(s.depth_camera.height, s.depth_camera.width, CV_16UC1);
  f.ir.create(s.depth_camera.height, s.depth_camera.width, CV_16UC1);
  for (int y = 0; y < f.depth_mm.rows; ++y) {
    for (int x = 0; x < f.depth_mm.cols; ++x) {
      // A quarter of the pixels invalid.
      f.depth_mm.at<uint16_t>(y, x) = (x + y + salt) % 4 == 0 ? 0 : 800 + (x * 3 + y + salt) % 1000;
      f.ir.at<uint16_t>(y, x) = (x * 7 + y * 11 + salt) % 20000;
    }
  }
  f.color.create(s.color_camera.height, s.color_camera.width, CV_8UC3);
  f.color.setTo(cv::Scalar(30 + salt, 90, 160));
  cv::rectangle(f.color, {100, 50}, {300, 200}, cv::Scalar(200, 20, 70), cv::FILLED);
  f.mask = cv::Mat::zeros(s.color_camera.height, s.color_camera.width, CV_8UC1);
  cv::rectangle(f.mask, {100, 50}, {300, 200}, cv::Scalar(255), cv::FILLED);
  return f;
}

void WriteCapture(const fs::path& dir, const CaptureInfo& info, bool with_mask = true) {
  CaptureWriter writer(dir);
  for (size_t i = 0; i < info.sensors.size(); ++i) {
    SensorFrames f = MakeFrames(info.sensors[i], static_cast<int>(i));
    if (!with_mask || i == 1) f.mask.release();
    writer.WriteFrames(info.sensors[i].name, f);
    writer.WritePreview(info.sensors[i].name, f.color);
  }
  writer.Commit(info);
}

std::map<std::string, std::string> FolderBytes(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) out[fs::relative(e.path(), dir).string()] = ReadFileBytes(e.path());
  }
  return out;
}

TEST(Capture, WriteReadRoundTrip) {
  testing::ScratchDir scratch;
  const fs::path dir = scratch / "cap";
  const CaptureInfo info = TwoSensorInfo();
  WriteCapture(dir, info);
  EXPECT_FALSE(HasTruth(dir));
  const CaptureInfo back = ReadCaptureInfo(dir);
  EXPECT_EQ(back.capture_id, "test-capture-1");
  EXPECT_EQ(back.provenance, "synthetic");
  EXPECT_EQ(back.reference_sensor, "back");
  ASSERT_EQ(back.sensors.size(), 2u);
  EXPECT_EQ(back.SensorIndex("left"), 1);
  EXPECT_EQ(back.SensorIndex("front"), -1);
  EXPECT_THROW(back.GetSensor("front"), Error);
  const Sensor& left = back.GetSensor("left");
  EXPECT_EQ(left.depth_offset_mm, 13.5);
  EXPECT_EQ(left.depth_camera.distortion.k2, -0.2716);
  EXPECT_EQ(left.color_camera.width, 480);
  EXPECT_LT((left.world_from_depth.rotation - info.sensors[1].world_from_depth.rotation).norm(), 1e-15);
  EXPECT_EQ(left.color_from_depth.translation, info.sensors[1].color_from_depth.translation);
  EXPECT_EQ(back.source["seed"], 7);

  const SensorFrames f = ReadSensorFrames(dir, back.GetSensor("back"));
  const SensorFrames expected = MakeFrames(info.sensors[0], 0);
  EXPECT_EQ(cv::norm(f.depth_mm, expected.depth_mm, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(f.ir, expected.ir, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(f.mask, expected.mask, cv::NORM_INF), 0.0);
  EXPECT_LE(cv::norm(f.color, expected.color, cv::NORM_L1) / f.color.total(), 3.0);  // JPEG
  const SensorFrames g = ReadSensorFrames(dir, left);
  EXPECT_TRUE(g.mask.empty());
  EXPECT_TRUE(fs::exists(dir / "preview" / "left.png"));

  // The depth statistics: 3/4 valid by construction.
  const DepthStats ds = ComputeDepthStats(f.depth_mm);
  EXPECT_EQ(ds.total, 512 * 424);
  EXPECT_NEAR(ds.valid_share, 0.75, 1e-3);
}

TEST(Capture, DepthStatsKnownAnswer) {
  cv::Mat d = cv::Mat::zeros(2, 3, CV_16UC1);
  d.at<uint16_t>(0, 0) = 1000;
  d.at<uint16_t>(0, 1) = 3000;
  d.at<uint16_t>(1, 2) = 1200;
  d.at<uint16_t>(1, 0) = 5000;
  const DepthStats s = ComputeDepthStats(d);
  EXPECT_EQ(s.valid, 4);
  EXPECT_DOUBLE_EQ(s.valid_share, 4.0 / 6.0);
  EXPECT_DOUBLE_EQ(s.median_mm, 2100.0);  // (1200 + 3000) / 2
  d.at<uint16_t>(1, 1) = 7;
  EXPECT_DOUBLE_EQ(ComputeDepthStats(d).median_mm, 1200.0);
  EXPECT_EQ(ComputeDepthStats(cv::Mat::zeros(4, 4, CV_16UC1)).median_mm, 0.0);
}

TEST(Capture, SameCaptureTwiceIsByteIdentical) {
  testing::ScratchDir scratch;
  const CaptureInfo info = TwoSensorInfo();
  WriteCapture(scratch / "a", info);
  WriteCapture(scratch / "b", info);
  const auto a = FolderBytes(scratch / "a");
  const auto b = FolderBytes(scratch / "b");
  ASSERT_EQ(a.size(), 10u);  // capture.json, 2 x (depth, ir, color), 1 mask, 2 previews
  EXPECT_TRUE(a == b);
  // Rewriting over an existing capture replaces it whole.
  CaptureInfo other = info;
  other.capture_id = "test-capture-2";
  WriteCapture(scratch / "a", other, /*with_mask=*/false);
  EXPECT_EQ(ReadCaptureInfo(scratch / "a").capture_id, "test-capture-2");
  EXPECT_FALSE(fs::exists(scratch / "a" / "back" / "mask.png"));
}

TEST(Capture, UncommittedWriterLeavesNothing) {
  testing::ScratchDir scratch;
  {
    CaptureWriter writer(scratch / "cap");
    const CaptureInfo info = TwoSensorInfo();
    writer.WriteFrames("back", MakeFrames(info.sensors[0], 0));
    // No Commit: e.g. an exception between.
  }
  EXPECT_FALSE(fs::exists(scratch / "cap"));
  EXPECT_TRUE(fs::is_empty(scratch.path()));
  // Commit checks that the frames match capture.json.
  CaptureWriter writer(scratch / "cap2");
  const CaptureInfo info = TwoSensorInfo();
  writer.WriteFrames("back", MakeFrames(info.sensors[0], 0));
  EXPECT_ERROR_HAS(writer.Commit(info), "sensor 'left' is in capture.json but its frames were not written");
  EXPECT_FALSE(fs::exists(scratch / "cap2"));
}

// Writes capture.json with one edit and expects ReadCaptureInfo to fail with `needle`.
void ExpectBadJson(const fs::path& dir, const std::function<void(Json*)>& edit,
                   const std::string& needle) {
  Json j = CaptureInfoToJson(TwoSensorInfo());
  edit(&j);
  WriteJsonFile(dir / "capture.json", j);
  const std::string message = testing::ErrorOf([&] { ReadCaptureInfo(dir); });
  EXPECT_NE(message.find("capture.json"), std::string::npos) << message;
  EXPECT_NE(message.find(needle), std::string::npos) << "expected '" << needle << "', got '" << message << "'";
}

TEST(Capture, BadCaptureJsonCorpus) {
  testing::ScratchDir scratch;
  const fs::path dir = scratch / "cap";
  WriteCapture(dir, TwoSensorInfo());
  ExpectBadJson(dir, [](Json* j) { (*j)["sensors"][1]["depth_camera"]["fx"] = 0; },
                "capture.json: sensors[1].depth_camera.fx must be positive, got 0");
  ExpectBadJson(dir, [](Json* j) { (*j)["sensors"][0]["color_camera"]["cy"] = nullptr; },
                "sensors[0].color_camera.cy must be a finite number, got null");
  ExpectBadJson(dir, [](Json* j) { (*j)["sensors"][0]["depth_camera"]["distortion"]["k1"] = -1.0; },
                "sensors[0].depth_camera.distortion folds inside the image");
  ExpectBadJson(dir, [](Json* j) { (*j)["version"] = 2; }, "version 2 is not supported");
  ExpectBadJson(dir, [](Json* j) { (*j)["format"] = "hairlab.rig"; }, "format must be");
  ExpectBadJson(dir, [](Json* j) { (*j)["reference_sensor"] = "front"; },
                "reference_sensor \"front\" is not among the sensors");
  ExpectBadJson(dir, [](Json* j) { (*j)["sensors"][1]["name"] = "back"; }, "is used twice");
  ExpectBadJson(dir, [](Json* j) { (*j)["sensors"][1]["name"] = "../x"; }, "may hold only");
  ExpectBadJson(dir, [](Json* j) { (*j)["sensors"][1]["name"] = "truth"; }, "reserved");
  ExpectBadJson(dir, [](Json* j) { (*j)["units"]["depth"] = "m"; }, "units.depth must be \"mm\"");
  ExpectBadJson(dir, [](Json* j) { (*j)["provenance"] = "unknown"; }, "provenance must be");
  ExpectBadJson(dir, [](Json* j) { (*j)["sensors"][0]["depth_offset_mm"] = "20"; },
                "sensors[0].depth_offset_mm must be a finite number");
  ExpectBadJson(dir, [](Json* j) { (*j)["sensors"][0]["depth_offset_mm"] = 1e9; },
                "depth_offset_mm must be finite and below 1000");
  ExpectBadJson(dir, [](Json* j) { (*j)["sensors"][0]["world_from_depth"]["rotation"][1][1] = 3; },
                "sensors[0].world_from_depth.rotation must be orthonormal");
  ExpectBadJson(dir, [](Json* j) { (*j)["sensors"][0]["color_from_depth"].erase("translation_m"); },
                "missing key 'translation_m'");
  ExpectBadJson(dir, [](Json* j) { (*j)["sensors"][0]["depth_offset"] = 1; },
                "unknown key 'depth_offset'");
  ExpectBadJson(dir, [](Json* j) { (*j)["capture"] = 1; }, "unknown key 'capture'");
  ExpectBadJson(dir, [](Json* j) { (*j)["sensors"] = Json::array(); }, "sensors must be a non-empty list");
  ExpectBadJson(dir, [](Json* j) { j->erase("capture_id"); }, "missing key 'capture_id'");
  ExpectBadJson(dir, [](Json* j) { (*j)["sensors"][0]["depth_camera"]["width"] = -512; },
                "sensors[0].depth_camera.width must be in [1, 65536], got -512");

  // Not JSON at all, NaN literal, a number beyond a double, empty, truncated:
  // errors naming capture.json.
  const std::string good = CaptureInfoToJson(TwoSensorInfo()).dump(2);
  for (const std::string& text :
       {std::string(""), std::string("{\"format\": \"hairlab.capture\", \"fx\": NaN}"),
        std::string("{\"format\": \"hairlab.capture\", \"version\": -6.9e418}"),
        good.substr(0, good.size() / 2), std::string("[1, 2")}) {
    AtomicWriteFile(dir / "capture.json", text);
    EXPECT_ERROR_HAS(ReadCaptureInfo(dir), "capture.json");
  }
  fs::remove(dir / "capture.json");
  EXPECT_ERROR_HAS(ReadCaptureInfo(dir), "capture.json: missing");
  EXPECT_ERROR_HAS(ReadCaptureInfo(scratch / "nothing-here"), "no such capture folder");
}

TEST(Capture, BadSensorFilesCorpus) {
  testing::ScratchDir scratch;
  const fs::path dir = scratch / "cap";
  const CaptureInfo info = TwoSensorInfo();
  WriteCapture(dir, info);
  const Sensor& back = info.sensors[0];

  // A missing file is caught when capture.json is read.
  fs::rename(dir / "left" / "ir.png", dir / "ir.png.bak");
  EXPECT_ERROR_HAS(ReadCaptureInfo(dir), "left/ir.png: missing (capture.json lists sensor 'left')");
  fs::rename(dir / "ir.png.bak", dir / "left" / "ir.png");
  fs::rename(dir / "left" / "color.jpg", dir / "color.jpg.bak");
  EXPECT_ERROR_HAS(ReadCaptureInfo(dir), "left: missing color.jpg (or color.png)");
  fs::rename(dir / "color.jpg.bak", dir / "left" / "color.jpg");
  fs::rename(dir / "left", dir / "left.bak");
  EXPECT_ERROR_HAS(ReadCaptureInfo(dir), "left: missing sensor folder");
  fs::rename(dir / "left.bak", dir / "left");
  EXPECT_NO_THROW(ReadCaptureInfo(dir));

  // Wrong size and bit depth.
  const std::string depth_bytes = ReadFileBytes(dir / "back" / "depth.png");
  WritePng(dir / "back" / "depth.png", cv::Mat(480, 640, CV_8UC1, cv::Scalar(9)));
  EXPECT_ERROR_HAS(ReadSensorFrames(dir, back),
                   "back/depth.png: expected 512x424 16-bit grey, got 640x480 8-bit grey");
  WritePng(dir / "back" / "depth.png", cv::Mat(480, 640, CV_16UC1, cv::Scalar(9)));
  EXPECT_ERROR_HAS(ReadSensorFrames(dir, back),
                   "back/depth.png: expected 512x424 16-bit grey, got 640x480 16-bit grey");
  // Truncated and empty.
  AtomicWriteFile(dir / "back" / "depth.png", depth_bytes.substr(0, depth_bytes.size() / 3));
  EXPECT_ERROR_HAS(ReadSensorFrames(dir, back), "back/depth.png: truncated PNG");
  AtomicWriteFile(dir / "back" / "depth.png", depth_bytes);
  EXPECT_NO_THROW(ReadSensorFrames(dir, back));
  WritePng(dir / "back" / "ir.png", cv::Mat(424, 512, CV_8UC3, cv::Scalar(1, 2, 3)));
  EXPECT_ERROR_HAS(ReadSensorFrames(dir, back), "back/ir.png: expected 512x424 16-bit grey, got 512x424 8-bit RGB");
  WritePng(dir / "back" / "ir.png", MakeFrames(back, 0).ir);
  AtomicWriteFile(dir / "back" / "color.jpg", "");
  EXPECT_ERROR_HAS(ReadSensorFrames(dir, back), "back/color.jpg: empty file");
  WriteJpeg(dir / "back" / "color.jpg", cv::Mat(1080, 1920, CV_8UC3, cv::Scalar(0)), 90);
  EXPECT_ERROR_HAS(ReadSensorFrames(dir, back), "back/color.jpg: expected 480x270 8-bit color, got 1920x1080");
  WriteJpeg(dir / "back" / "color.jpg", MakeFrames(back, 0).color, 90);
  WritePng(dir / "back" / "mask.png", cv::Mat(270, 480, CV_16UC1, cv::Scalar(1)));
  EXPECT_ERROR_HAS(ReadSensorFrames(dir, back), "back/mask.png: expected 480x270 8-bit grey, got 480x270 16-bit grey");
  fs::remove(dir / "back" / "mask.png");
  EXPECT_NO_THROW(ReadSensorFrames(dir, back));
  // Both color files: ambiguous.
  WritePng(dir / "back" / "color.png", MakeFrames(back, 0).color);
  EXPECT_ERROR_HAS(ReadSensorFrames(dir, back), "holds both color.png and color.jpg");
}

TEST(Rig, JsonRoundTripAndApply) {
  testing::ScratchDir scratch;
  RigPoses rig;
  rig.reference_sensor = "back";
  rig.sensors["back"].depth_offset_mm = -20.5;
  rig.sensors["left"].world_from_depth = Rigid3::FromAxisAngle({0, 2.0, 0}, {1, 0, -0.5});
  rig.sensors["left"].depth_offset_mm = 3.25;
  rig.sensors["left"].has_color_from_depth = true;
  rig.sensors["left"].color_from_depth = Rigid3::FromAxisAngle({0, 0, 0.01}, {-0.05, 0, 0});
  WriteRigPoses(scratch / "rig.json", rig, Json{{"rms_mm", 1.5}});
  const RigPoses back = ReadRigPoses(scratch / "rig.json");
  EXPECT_EQ(back.reference_sensor, "back");
  EXPECT_EQ(back.sensors.at("left").depth_offset_mm, 3.25);
  EXPECT_TRUE(back.sensors.at("left").has_color_from_depth);
  EXPECT_FALSE(back.sensors.at("back").has_color_from_depth);
  EXPECT_EQ(back.sensors.at("left").world_from_depth.translation,
            rig.sensors["left"].world_from_depth.translation);

  std::vector<Sensor> sensors = TwoSensorInfo().sensors;
  ApplyRigPoses(back, &sensors, "rig.json");
  EXPECT_EQ(sensors[0].depth_offset_mm, -20.5);
  EXPECT_EQ(sensors[1].depth_offset_mm, 3.25);
  EXPECT_EQ(sensors[1].color_from_depth.translation, Eigen::Vector3d(-0.05, 0, 0));
  // color_from_depth kept when the rig has none.
  EXPECT_EQ(sensors[0].color_from_depth.translation, TwoSensorInfo().sensors[0].color_from_depth.translation);
  sensors.push_back(sensors[0]);
  sensors.back().name = "front";
  EXPECT_ERROR_HAS(ApplyRigPoses(back, &sensors, "my_rig.json"),
                   "my_rig.json: the rig has no pose for sensor 'front'");

  Json j = RigPosesToJson(rig);
  j["reference_sensor"] = "top";
  EXPECT_ERROR_HAS(RigPosesFromJson(j, "r.json"), "reference_sensor 'top' is not among the sensors");
  j = RigPosesToJson(rig);
  j["sensors"]["left"]["depth_offset_mm"] = nullptr;
  EXPECT_ERROR_HAS(RigPosesFromJson(j, "r.json"), "r.json: sensors.left.depth_offset_mm");
  j = RigPosesToJson(rig);
  j["sensors"]["left"]["offset"] = 1;
  EXPECT_ERROR_HAS(RigPosesFromJson(j, "r.json"), "unknown key 'offset'");
}

TEST(Truth, StrandsVisibilityAndImages) {
  testing::ScratchDir scratch;
  const fs::path truth = scratch / "truth";
  TruthStrands t;
  for (int s = 0; s < 5; ++s) {
    std::vector<Eigen::Vector3f> pts;
    for (int i = 0; i < 4 + s; ++i) pts.emplace_back(0.01f * s, 0.1f - 0.01f * i, 0.02f * i);
    t.strands.AddStrand(pts);
    t.wisp_id.push_back(s / 2);
  }
  t.extra["curl_radius_m"] = {0.01, 0.02, 0.03, 0.04, 0.05};
  WriteTruthStrands(truth, t);
  const TruthStrands back = ReadTruthStrands(truth);
  EXPECT_EQ(back.strands.NumStrands(), 5);
  EXPECT_EQ(back.strands.NumPoints(), t.strands.NumPoints());
  EXPECT_EQ(back.wisp_id, t.wisp_id);
  EXPECT_EQ(back.extra["curl_radius_m"][4], 0.05);
  EXPECT_LT((back.strands.points[7] - t.strands.points[7]).norm(), 1e-7);
  t.wisp_id.pop_back();
  EXPECT_ERROR_HAS(WriteTruthStrands(truth, t), "4 wisp ids for 5 strands");

  Visibility v;
  v.sensors = {"back", "left", "right"};
  for (int i = 0; i < t.strands.NumPoints(); ++i) v.mask.push_back(static_cast<uint8_t>(i % 8));
  WriteVisibility(truth / "visibility.bin", v);
  const Visibility vb = ReadVisibility(truth / "visibility.bin", t.strands.NumPoints());
  EXPECT_EQ(vb.sensors, v.sensors);
  EXPECT_EQ(vb.mask, v.mask);
  EXPECT_TRUE(vb.Sees(5, 0));
  EXPECT_FALSE(vb.Sees(5, 1));
  EXPECT_TRUE(vb.Sees(5, 2));
  EXPECT_ERROR_HAS(ReadVisibility(truth / "visibility.bin", 3), "points, expected 3");
  const std::string bytes = ReadFileBytes(truth / "visibility.bin");
  AtomicWriteFile(scratch / "trunc.bin", bytes.substr(0, bytes.size() - 3));
  EXPECT_ERROR_HAS(ReadVisibility(scratch / "trunc.bin"), "trunc.bin: header says");
  AtomicWriteFile(scratch / "trunc2.bin", bytes.substr(0, 14));
  EXPECT_ERROR_HAS(ReadVisibility(scratch / "trunc2.bin"), "truncated");
  AtomicWriteFile(scratch / "magic.bin", "HLVIS999" + bytes.substr(8));
  EXPECT_ERROR_HAS(ReadVisibility(scratch / "magic.bin"), "not a visibility file");
  std::string huge = bytes;
  huge[8] = 100;  // 100 sensors
  AtomicWriteFile(scratch / "huge.bin", huge);
  EXPECT_ERROR_HAS(ReadVisibility(scratch / "huge.bin"), "sensor count must be 1 to 8, got 100");
  std::string bits = bytes;
  bits.back() = static_cast<char>(0x80);
  AtomicWriteFile(scratch / "bits.bin", bits);
  EXPECT_ERROR_HAS(ReadVisibility(scratch / "bits.bin"), "bits set beyond the 3 sensors");

  Sensor s = TwoSensorInfo().sensors[0];
  TruthSensorImages im;
  im.depth_m = cv::Mat(424, 512, CV_32FC1, cv::Scalar(1.25));
  im.hair_mask = cv::Mat(270, 480, CV_8UC1, cv::Scalar(255));
  im.orientation = cv::Mat(270, 480, CV_32FC1, cv::Scalar(std::nan("")));
  im.orientation.at<float>(10, 20) = 1.5f;
  im.strand_id = cv::Mat(270, 480, CV_32SC1, cv::Scalar(-1));
  im.strand_id.at<int32_t>(10, 20) = 3;
  WriteTruthSensor(truth, "back", im);
  const TruthSensorImages ib = ReadTruthSensor(truth, s);
  EXPECT_EQ(ib.depth_m.at<float>(100, 100), 1.25f);
  EXPECT_EQ(ib.orientation.at<float>(10, 20), 1.5f);
  EXPECT_TRUE(std::isnan(ib.orientation.at<float>(0, 0)));
  EXPECT_EQ(static_cast<uint32_t>(ib.strand_id.at<int32_t>(0, 0)), kNoStrand);
  EXPECT_EQ(ib.strand_id.at<int32_t>(10, 20), 3);
  s.color_camera.width = 1920;
  s.color_camera.height = 1080;
  EXPECT_ERROR_HAS(ReadTruthSensor(truth, s), "back/hair_mask.png: expected 1920x1080");
}

TEST(Strands2D, RoundTripAndValidation) {
  testing::ScratchDir scratch;
  Strands2D s;
  s.sensor = "back";
  s.image_width = 1920;
  s.image_height = 1080;
  for (int id : {3, 0, 7}) {
    Segment2D seg;
    seg.id = id;
    for (int i = 0; i < 12; ++i) seg.polyline.emplace_back(100.5f + i, 200.25f + 0.1f * id * i);
    for (int k = 0; k < kControlPointsPerSegment; ++k) seg.control_points[k] = seg.polyline[k];
    s.segments.push_back(seg);
  }
  Strand2D st;
  st.id = 0;
  st.segment_ids = {3, 0, 7};
  st.polyline = s.segments[0].polyline;
  s.strands.push_back(st);
  Strand2D single;
  single.id = 1;
  single.segment_ids = {7};
  s.strands.push_back(single);
  EXPECT_EQ(s.NumConnections(), 2);
  WriteStrands2D(scratch / "s.json", s);
  const Strands2D b = ReadStrands2D(scratch / "s.json");
  EXPECT_EQ(b.sensor, "back");
  EXPECT_EQ(b.image_width, 1920);
  ASSERT_EQ(b.segments.size(), 3u);
  EXPECT_EQ(b.segments[2].id, 7);
  EXPECT_EQ(b.segments[2].polyline[5], s.segments[2].polyline[5]);  // floats exact
  EXPECT_EQ(b.segments[1].control_points[9], s.segments[1].control_points[9]);
  EXPECT_EQ(b.strands[0].segment_ids, (std::vector<int>{3, 0, 7}));
  EXPECT_EQ(b.NumConnections(), 2);
  // Short decimal forms in the file.
  EXPECT_NE(ReadFileBytes(scratch / "s.json").find("200.25"), std::string::npos);

  Json j = ReadJsonFile(scratch / "s.json");
  j["strands"][0]["segments"][1] = 42;
  WriteJsonFile(scratch / "bad.json", j);
  EXPECT_ERROR_HAS(ReadStrands2D(scratch / "bad.json"), "bad.json: strands[0].segments[1] = 42 is not a segment id");
  j = ReadJsonFile(scratch / "s.json");
  j["segments"][0]["control_points"].erase(0);
  WriteJsonFile(scratch / "bad.json", j);
  EXPECT_ERROR_HAS(ReadStrands2D(scratch / "bad.json"), "control_points must hold 10 points, got 9");
  j = ReadJsonFile(scratch / "s.json");
  j["segments"][1]["polyline"][0][0] = nullptr;
  WriteJsonFile(scratch / "bad.json", j);
  EXPECT_ERROR_HAS(ReadStrands2D(scratch / "bad.json"), "segments[1].polyline[0] must be [x, y]");
  j = ReadJsonFile(scratch / "s.json");
  j["segments"][1]["id"] = 3;
  WriteJsonFile(scratch / "bad.json", j);
  EXPECT_ERROR_HAS(ReadStrands2D(scratch / "bad.json"), "segment id 3 is used twice");
}

// The file is the text nlohmann's dump(2) gives the same document (built
// here as a JSON tree), for coordinates of every kind: whole, fractional,
// negative, zero and minus zero, tiny and large.
TEST(Strands2D, FileIsTheTextOfTheJsonDocumentItHolds) {
  testing::ScratchDir scratch;
  Strands2D s;
  s.sensor = "left-1";
  s.image_width = 512;
  s.image_height = 424;
  const std::vector<float> values = {878.0f, 0.5f, -3.0f,    0.0f,   -0.0f,  1e-7f,  123456.79f,
                                     1e6f,   -2.25f, 1919.999f, 0.1f, 3e-5f, 65535.5f, 7.0f / 3};
  Segment2D seg;
  seg.id = 4;
  for (size_t i = 0; i + 1 < values.size(); ++i) seg.polyline.emplace_back(values[i], values[i + 1]);
  for (int k = 0; k < kControlPointsPerSegment; ++k) seg.control_points[k] = seg.polyline[k];
  s.segments.push_back(seg);
  Strand2D st;
  st.id = 2;
  st.segment_ids = {4};
  st.polyline = {{values[5], values[6]}};
  s.strands.push_back(st);
  Strand2D empty;
  empty.id = 3;
  s.strands.push_back(empty);
  auto short_float = [](float v) {
    char buf[32];
    *std::to_chars(buf, buf + sizeof(buf), v).ptr = '\0';
    return std::strtod(buf, nullptr);
  };
  auto polyline = [&](const Eigen::Vector2f* p, size_t n) {
    Json j = Json::array();
    for (size_t i = 0; i < n; ++i) j.push_back({short_float(p[i].x()), short_float(p[i].y())});
    return j;
  };
  Json j = Json::object();
  j["format"] = "hairlab.strands2d";
  j["version"] = 1;
  j["sensor"] = s.sensor;
  j["image_size"] = {s.image_width, s.image_height};
  j["segments"] = Json::array();
  for (const auto& g : s.segments)
    j["segments"].push_back({{"id", g.id},
                             {"polyline", polyline(g.polyline.data(), g.polyline.size())},
                             {"control_points", polyline(g.control_points.data(), g.control_points.size())}});
  j["strands"] = Json::array();
  for (const auto& t : s.strands)
    j["strands"].push_back({{"id", t.id},
                            {"segments", t.segment_ids},
                            {"polyline", polyline(t.polyline.data(), t.polyline.size())}});
  WriteStrands2D(scratch / "s.json", s);
  EXPECT_EQ(ReadFileBytes(scratch / "s.json"), j.dump(2) + "\n");

  Strands2D none;
  none.sensor = "back";
  none.image_width = 1920;
  none.image_height = 1080;
  WriteStrands2D(scratch / "none.json", none);
  Json k = Json::object();
  k["format"] = "hairlab.strands2d";
  k["version"] = 1;
  k["sensor"] = "back";
  k["image_size"] = {1920, 1080};
  k["segments"] = Json::array();
  k["strands"] = Json::array();
  EXPECT_EQ(ReadFileBytes(scratch / "none.json"), k.dump(2) + "\n");
}

}  // namespace
}  // namespace hairlab
