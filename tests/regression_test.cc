// End-to-end regression (eval/regress.h): a small hardware-free capture (scenes/
// regress_small.json, seed 7) is simulated, reconstructed and evaluated by the
// real `hairlab` executable, and its key metrics must stay within the stored
// baseline's tolerances (results/baselines/regress_small.json). After an
// intended change: `build/hairlab regress --baseline results/baselines/regress_small.json
// --work /tmp/regress --update`, and commit the new baseline with the reason.
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "tests/testing.h"

namespace hairlab {
namespace {

TEST(Regression, SmallCaptureMatchesTheStoredBaseline) {
  testing::ScratchDir work;
  const std::string baseline = (testing::SourceDir() / "results" / "baselines" / "regress_small.json").string();
  std::string output;
  const int code = testing::RunHairlab("regress --quiet --baseline " + baseline + " --work " + work.path().string(),
                                       &output);
  EXPECT_EQ(code, 0) << output;
  EXPECT_NE(output.find("strands.f1.3mm_30deg"), std::string::npos) << output;
  EXPECT_EQ(output.find("MOVED"), std::string::npos) << output;
}

TEST(Regression, AMovedMetricFailsTheRun) {
  // The same run against a baseline whose F1 is far off must fail and say so.
  testing::ScratchDir work;
  const auto scene = testing::SourceDir() / "scenes" / "regress_small.json";
  const auto file = work / "moved.json";
  {
    std::FILE* f = std::fopen(file.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fprintf(f,
                 R"({"format": "hairlab.baseline", "version": 1, "scene": "%s", "seed": 7, "until": "2d",
                     "metrics": {"sensors.back.mask_iou": {"value": 2.0, "tolerance": 0.01}}})",
                 scene.c_str());
    std::fclose(f);
  }
  std::string output;
  const int code = testing::RunHairlab("regress --quiet --baseline " + file.string() + " --work " +
                                           (work / "w").string(),
                                       &output);
  EXPECT_NE(code, 0) << output;
  EXPECT_NE(output.find("MOVED"), std::string::npos) << output;
}

}  // namespace
}  // namespace hairlab
