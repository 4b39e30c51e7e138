// End to end on a tiny simulated capture: `reconstruct --until 2d` writes
// every 2D output, streamlines2d.json included; summary.json holds each
// stage's typed counts per sensor and summed over sensors, with the keys the
// reconstruction folder format fixes; the deprecated `lift.streamlines.*`
// options still load, with a warning, into `streamlines.*`.
#include <algorithm>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "core/json_io.h"
#include "core/strands2d.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

namespace fs = std::filesystem;

class ReconstructSummary : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    work_ = new testing::ScratchDir;
    const fs::path scene = testing::SourceDir() / "tests" / "slurm" / "tiny_scene.json";
    std::string output;
    ASSERT_EQ(testing::RunHairlab("simulate --quiet --no-preview --scene " + scene.string() +
                                      " --out " + Capture().string(),
                                  &output),
              0)
        << output;
  }
  static void TearDownTestSuite() {
    delete work_;
    work_ = nullptr;
  }
  static fs::path Capture() { return *work_ / "capture"; }
  static fs::path Work() { return work_->path(); }

 private:
  static testing::ScratchDir* work_;
};

testing::ScratchDir* ReconstructSummary::work_ = nullptr;

TEST_F(ReconstructSummary, Until2dWritesTheStreamlinesLikeEvery2dOutput) {
  std::string output;
  const fs::path out = Work() / "r2d";
  ASSERT_EQ(testing::RunHairlab("reconstruct --quiet --no-figures --until 2d --capture " +
                                    Capture().string() + " --out " + out.string(),
                                &output),
            0)
      << output;
  const Json summary = ReadJsonFile(out / "summary.json");
  ASSERT_TRUE(summary["sensors"].is_object());
  int sensors = 0;
  for (const auto& [name, stages] : summary["sensors"].items()) {
    ++sensors;
    for (const char* f : {"orientation.exr", "confidence.exr", "mask.png", "strands2d.json",
                          "streamlines2d.json"})
      EXPECT_TRUE(fs::exists(out / name / f)) << name << "/" << f;
    const Strands2D lines = ReadStrands2D(out / name / "streamlines2d.json");
    EXPECT_EQ(lines.sensor, name);
    EXPECT_TRUE(lines.segments.empty());
    EXPECT_EQ(static_cast<int64_t>(lines.strands.size()),
              stages["streamlines"]["pieces"].get<int64_t>() +
                  stages["streamlines"]["lines"].get<int64_t>())
        << name;
    EXPECT_FALSE(stages.contains("lift")) << "the 3D stages did not run";
  }
  EXPECT_GE(sensors, 1);
  EXPECT_FALSE(fs::exists(out / "guides.hair"));
  EXPECT_EQ(summary["until"], "2d");
  EXPECT_GT(summary["compute_seconds"].get<double>(), 0.0);
}

TEST_F(ReconstructSummary, SummaryHasEveryStagePerSensorAndSummedOverSensors) {
  std::string output;
  const fs::path out = Work() / "r3d";
  // The deprecated path of a streamline option, on the command line.
  ASSERT_EQ(testing::RunHairlab("reconstruct --no-figures --capture " + Capture().string() +
                                    " --out " + out.string() +
                                    " --set lift.streamlines.min_length_px=12",
                                &output),
            0)
      << output;
  EXPECT_NE(output.find("option 'lift.streamlines.min_length_px' is deprecated; use "
                        "'streamlines.min_length_px'"),
            std::string::npos)
      << output;
  const Json config = ReadJsonFile(out / "config.json");
  EXPECT_EQ(config["streamlines"]["min_length_px"], 12.0);
  EXPECT_FALSE(config["lift"].contains("streamlines"));

  const Json summary = ReadJsonFile(out / "summary.json");
  for (const char* key : {"format", "version", "capture_id", "until", "reference_sensor",
                          "sensors", "stages", "counts", "wall_seconds", "compute_seconds",
                          "read_seconds", "write_seconds", "figure_seconds", "total_seconds"})
    EXPECT_TRUE(summary.contains(key)) << key;
  for (const char* key : {"guides", "guide_points", "strands", "strand_points",
                          "guides_before_connection"})
    EXPECT_TRUE(summary["counts"].contains(key)) << key;
  const char* per_sensor[] = {"mask", "orientation", "enhance", "trace", "segments",
                              "grow2d", "streamlines", "cloud", "icp", "lift"};
  const Json& stages = summary["stages"];
  for (const char* stage : per_sensor) {
    ASSERT_TRUE(stages.contains(stage)) << stage;
    EXPECT_TRUE(stages[stage].contains("enabled")) << stage;
    EXPECT_TRUE(stages[stage].contains("seconds")) << stage;
  }
  for (const char* stage : {"merge", "connect3d", "children"})
    EXPECT_TRUE(stages.contains(stage)) << stage;
  // Counts sum over sensors; thresholds keep the largest.
  int64_t points = 0, lines = 0, lifted = 0;
  double ir_max = 0;
  for (const auto& [name, s] : summary["sensors"].items()) {
    points += s["cloud"]["points"].get<int64_t>();
    lines += s["streamlines"]["lines"].get<int64_t>();
    lifted += s["lift"]["strands_out"].get<int64_t>();
    ir_max = std::max(ir_max, s["lift"]["ir_threshold"].get<double>());
  }
  EXPECT_EQ(stages["cloud"]["points"].get<int64_t>(), points);
  EXPECT_EQ(stages["streamlines"]["lines"].get<int64_t>(), lines);
  EXPECT_EQ(stages["lift"]["strands_out"].get<int64_t>(), lifted);
  EXPECT_EQ(stages["merge"]["strands_in"].get<int64_t>(), lifted);
  EXPECT_EQ(stages["lift"]["ir_threshold"].get<double>(), ir_max);
  // compute_seconds is the sum of the stages' wall times.
  const Json& wall = summary["wall_seconds"];
  double compute = 0;
  for (const char* k : {"2d", "cloud", "icp", "lift", "merge", "connect3d", "children"})
    compute += wall[k].get<double>();
  EXPECT_NEAR(summary["compute_seconds"].get<double>(), compute, 1e-9);
}

}  // namespace
}  // namespace hairlab
