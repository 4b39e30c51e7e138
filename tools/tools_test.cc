// The diagnostic tools as a user runs them: each explains itself with --help
// and refuses a missing input folder with a message naming it.
#include <string>

#include <gtest/gtest.h>

#include "tests/testing.h"

namespace hairlab {
namespace {

// build/tools/<name>, beside the hairlab executable.
std::filesystem::path Tool(const std::string& name) {
  return testing::HairlabBinary().parent_path() / "tools" / name;
}

TEST(Tools, EveryToolExplainsItselfWithHelp) {
  const struct {
    const char* tool;
    const char* args;
    const char* mentions;
  } cases[] = {{"sim_capture_diff", "--help", "OLD_CAPTURE"},
               {"eval_error_breakdown", "--help", "RECON"},
               {"sim_wisps", "--help", "maskeval"},
               {"sim_wisps", "purity --help", "--grid"},
               {"sim_wisps", "crop --help", "BOX"},
               {"sensor_stats", "--help", "--iai"},
               {"orientation_probe", "--help", "--truth-sigma"}};
  for (const auto& c : cases) {
    std::string output;
    EXPECT_EQ(testing::RunProgram(Tool(c.tool), c.args, &output), 0) << c.tool << " " << output;
    EXPECT_NE(output.find(c.mentions), std::string::npos) << c.tool << " " << c.args << ":\n"
                                                          << output;
  }
}

TEST(Tools, MissingCaptureFolderIsRefusedByName) {
  const std::string missing = "/nonexistent/hairlab_capture";
  for (const std::string& command :
       {"sim_capture_diff " + missing + " " + missing, "eval_error_breakdown " + missing + " .",
        "sim_wisps purity " + missing, "sim_wisps joins " + missing + " .",
        "sensor_stats " + missing, "orientation_probe " + missing}) {
    const std::string tool = command.substr(0, command.find(' '));
    std::string output;
    EXPECT_NE(testing::RunProgram(Tool(tool), command.substr(tool.size() + 1), &output), 0)
        << command;
    EXPECT_NE(output.find(missing), std::string::npos) << command << ":\n" << output;
  }
}

TEST(Tools, SimWispsWithoutASubcommandListsThem) {
  std::string output;
  EXPECT_NE(testing::RunProgram(Tool("sim_wisps"), "", &output), 0);
  EXPECT_NE(output.find("purity"), std::string::npos) << output;
}

}  // namespace
}  // namespace hairlab
