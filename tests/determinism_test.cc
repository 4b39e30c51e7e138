// The house rule "the same seed gives the same outputs at any thread count",
// checked end to end on the reconstruction: a tiny simulated capture is
// reconstructed with 1 and with 2 threads, and every file of the two output
// folders must be byte-identical except summary.json (it holds the timings).
// (The simulator's own 1-vs-2-thread test is sim/simulate_test.cc.) This
// caught GrabCut drawing from OpenCV's per-thread random state in the mask.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>

#include "tests/testing.h"

namespace hairlab {
namespace {

namespace fs = std::filesystem;

std::string Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(Determinism, ReconstructionIsTheSameAtOneAndTwoThreads) {
  testing::ScratchDir work;
  const fs::path scene = testing::SourceDir() / "tests" / "slurm" / "tiny_scene.json";
  std::string output;
  ASSERT_EQ(testing::RunHairlab("simulate --quiet --scene " + scene.string() + " --out " +
                                    (work / "capture").string(),
                                &output),
            0)
      << output;
  for (const char* threads : {"1", "2"}) {
    ASSERT_EQ(testing::RunHairlab("reconstruct --quiet --no-figures --capture " +
                                      (work / "capture").string() + " --out " +
                                      (work / (std::string("t") + threads)).string() +
                                      " --threads " + threads,
                                  &output),
              0)
        << output;
  }
  int compared = 0;
  for (const auto& entry : fs::recursive_directory_iterator(work / "t1")) {
    if (!entry.is_regular_file() || entry.path().filename() == "summary.json") continue;
    const fs::path other = work / "t2" / fs::relative(entry.path(), work / "t1");
    ASSERT_TRUE(fs::exists(other)) << other << " is missing";
    EXPECT_TRUE(Slurp(entry.path()) == Slurp(other))
        << fs::relative(entry.path(), work / "t1") << " differs between 1 and 2 threads";
    ++compared;
  }
  EXPECT_GE(compared, 10);  // guides, strands, rig, clouds and the per-sensor 2D outputs
}

}  // namespace
}  // namespace hairlab
