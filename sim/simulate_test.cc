#include "sim/simulate.h"

#include <cmath>
#include <map>
#include <string>

#include <gtest/gtest.h>

#include "core/capture.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/image_io.h"
#include "core/parallel.h"
#include "core/progress.h"
#include "core/truth.h"
#include "sim/mesh.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

namespace fs = std::filesystem;

// A small scene: few short strands, two sensors, few rays per pixel (the
// capture format keeps its full image sizes).
Scene SmallScene() {
  Scene scene;
  SceneOptions& o = scene.options;
  o.name = "small";
  o.seed = 5;
  o.head.mesh_voxel_m = 0.008;
  o.head.body = true;
  o.wig.num_strands = 300;
  o.wig.length_m = 0.08;
  o.wig.wisp_size = 30;
  o.depth.sub_rays = 4;
  o.color.samples_per_pixel = 2;
  o.color.initial_samples = 1;
  o.rig.sensors.resize(2);  // back (reference) and left
  scene.base_dir = testing::SourceDir() / "scenes";
  return scene;
}

std::map<std::string, std::string> ReadTree(const fs::path& root) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file()) files[fs::relative(e.path(), root).string()] = ReadFileBytes(e.path());
  return files;
}

TEST(Simulate, SameSeedGivesByteIdenticalCapturesAtOneAndTwoThreads) {
  SetProgressEnabled(false);
  testing::ScratchDir dir;
  const Scene scene = SmallScene();
  SimulateOptions options;
  options.progress = false;
  SetThreadCount(1);
  const SimulateSummary one = Simulate(scene, dir / "one", options);
  SetThreadCount(2);
  const SimulateSummary two = Simulate(scene, dir / "two", options);
  SetThreadCount(0);
  EXPECT_EQ(one.rays(), two.rays());
  const auto a = ReadTree(dir / "one"), b = ReadTree(dir / "two");
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, bytes] : a) {
    ASSERT_TRUE(b.count(name)) << name;
    EXPECT_TRUE(bytes == b.at(name)) << name << " differs between 1 and 2 threads";
  }
  // What the capture holds.
  for (const char* f : {"capture.json", "back/depth.png", "back/ir.png", "back/color.jpg",
                        "left/depth.png", "preview/back.png", "truth/strands.hair",
                        "truth/strands.json", "truth/rig.json", "truth/visibility.bin",
                        "truth/back/depth.exr", "truth/back/hair_mask.png",
                        "truth/back/orientation.exr", "truth/back/strand_id.exr",
                        "truth/head.obj"})
    EXPECT_TRUE(a.count(f)) << f;
  // The head as rendered, in the world frame: its top near y = 0.12 m, and
  // its body (the torso) reaching far below the neck.
  const TriangleMesh head = ReadMesh(dir / "one" / "truth" / "head.obj", 1.0);
  EXPECT_GT(head.triangles.size(), 1000u);
  EXPECT_NEAR(head.Bounds().max().y(), 0.12, 0.01);
  EXPECT_LT(head.Bounds().min().y(), -0.4);
  // The reader accepts it; the written calibration is the perturbed one.
  const CaptureInfo info = ReadCaptureInfo(dir / "one");
  EXPECT_EQ(info.provenance, "synthetic");
  EXPECT_EQ(info.reference_sensor, "back");
  const RigPoses truth = ReadRigPoses(dir / "one" / "truth" / "rig.json");
  const Sensor& back = info.GetSensor("back");
  const Sensor& left = info.GetSensor("left");
  EXPECT_NEAR(RotationDistance(back.world_from_depth, truth.sensors.at("back").world_from_depth), 0.0, 1e-9);
  EXPECT_NEAR(RotationDistance(left.world_from_depth, truth.sensors.at("left").world_from_depth) * 180 / M_PI,
              1.0, 1e-6);
  EXPECT_NEAR(TranslationDistance(left.world_from_depth, truth.sensors.at("left").world_from_depth) * 1e3,
              10.0, 1e-6);
  EXPECT_NEAR(left.depth_offset_mm, truth.sensors.at("left").depth_offset_mm, 5.0);
  EXPECT_LT(truth.sensors.at("left").depth_offset_mm, -10.0);  // reads ~20 mm too far
  // Depth is there: the head fills part of the back view.
  const SensorFrames frames = ReadSensorFrames(dir / "one", back);
  EXPECT_GT(cv::countNonZero(frames.depth_mm), 5000);
  const TruthStrands ts = ReadTruthStrands(dir / "one" / "truth");
  EXPECT_EQ(ts.strands.NumStrands(), 300);
  const Visibility vis = ReadVisibility(dir / "one" / "truth" / "visibility.bin", ts.strands.NumPoints());
  int64_t seen = 0;
  for (int64_t i = 0; i < ts.strands.NumPoints(); ++i) seen += vis.Sees(i, 0);
  EXPECT_GT(seen, 0);
  EXPECT_LT(seen, ts.strands.NumPoints());
}

TEST(Simulate, MissingExternalFileFailsWithAClearMessage) {
  testing::ScratchDir dir;
  Scene scene = SmallScene();
  scene.options.head.mesh_file = "no/such/head.obj";
  try {
    Simulate(scene, dir / "out");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("head.mesh_file"), std::string::npos) << m;
    EXPECT_NE(m.find("does not exist"), std::string::npos) << m;
  }
  EXPECT_FALSE(fs::exists(dir / "out"));
}

}  // namespace
}  // namespace hairlab
