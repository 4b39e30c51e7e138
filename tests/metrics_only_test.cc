// `hairlab reconstruct --metrics-only` (what a sweep point writes) against the
// plain command on one tiny simulated capture: it writes exactly the files
// `hairlab evaluate` reads, each byte-identical to the plain folder's, and the
// two folders score the same evaluation JSON.
#include <filesystem>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "core/fs.h"
#include "core/json_io.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

namespace fs = std::filesystem;

std::set<std::string> Files(const fs::path& dir) {
  std::set<std::string> out;
  for (const auto& entry : fs::recursive_directory_iterator(dir))
    if (entry.is_regular_file()) out.insert(fs::relative(entry.path(), dir).string());
  return out;
}

TEST(MetricsOnly, WritesWhatEvaluateReadsAndScoresTheSame) {
  testing::ScratchDir work;
  const fs::path scene = testing::SourceDir() / "tests" / "slurm" / "tiny_scene.json";
  const std::string capture = (work / "capture").string();
  std::string output;
  ASSERT_EQ(testing::RunHairlab("simulate --quiet --scene " + scene.string() + " --out " + capture,
                                &output),
            0)
      << output;
  for (const char* mode : {"all", "metrics"}) {
    const std::string flag = std::string(mode) == "metrics" ? " --metrics-only" : "";
    ASSERT_EQ(testing::RunHairlab("reconstruct --quiet --capture " + capture + " --out " +
                                      (work / mode).string() + flag,
                                  &output),
              0)
        << output;
    ASSERT_EQ(testing::RunHairlab("evaluate --quiet --truth " + capture + " --recon " +
                                      (work / mode).string() + " --json " +
                                      (work / (std::string(mode) + ".json")).string(),
                                  &output),
              0)
        << output;
  }
  const Json info = ReadJsonFile(work / "capture" / "capture.json");
  std::set<std::string> expected = {"summary.json", "config.json", "rig.json", "guides.hair"};
  for (const Json& s : info["sensors"])
    for (const char* f : {"orientation.exr", "mask.png", "strands2d.json"})
      expected.insert((fs::path(s["name"].get<std::string>()) / f).string());
  EXPECT_EQ(Files(work / "metrics"), expected);
  const std::set<std::string> all = Files(work / "all");
  EXPECT_TRUE(all.count("strands.usda") && all.count("figures/fig10_model.png"));
  for (const std::string& f : expected) {
    if (f == "summary.json") continue;  // it holds the timings
    EXPECT_TRUE(ReadFileBytes(work / "metrics" / f) == ReadFileBytes(work / "all" / f)) << f << " differs";
  }
  Json a = ReadJsonFile(work / "all.json"), m = ReadJsonFile(work / "metrics.json");
  a.erase("inputs");
  m.erase("inputs");
  EXPECT_EQ(a.dump(), m.dump());
  EXPECT_TRUE(a.contains("strands") && a.contains("sensors"));
}

}  // namespace
}  // namespace hairlab
