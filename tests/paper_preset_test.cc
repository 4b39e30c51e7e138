// configs/paper.json, the paper's configuration: it loads as reconstruct
// options, every key in it is a real option, every value departs from the
// default (a key that repeats the default says nothing), and configs/README.md
// gives a reason for every key.
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/json_io.h"
#include "core/options.h"
#include "recon/reconstruct.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

// Dotted paths of the leaves of a JSON object.
void Leaves(const Json& j, const std::string& prefix, std::vector<std::string>* out) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string path = prefix.empty() ? it.key() : prefix + "." + it.key();
    if (it.value().is_object())
      Leaves(it.value(), path, out);
    else
      out->push_back(path);
  }
}

const Json& At(const Json& j, const std::string& dotted) {
  const Json* node = &j;
  size_t start = 0;
  for (size_t dot; (dot = dotted.find('.', start)) != std::string::npos; start = dot + 1)
    node = &node->at(dotted.substr(start, dot - start));
  return node->at(dotted.substr(start));
}

TEST(PaperPreset, LoadsAndEveryKeyIsARealOptionThatDiffersFromTheDefault) {
  const auto file = testing::SourceDir() / "configs" / "paper.json";
  const Json preset = ReadJsonFile(file);
  ReconstructOptions options;
  ASSERT_NO_THROW(ResolveOptions(&options, {file.string()}, {}));
  CheckOptions(options);
  const Json defaults = OptionsToJson(ReconstructOptions{});
  const Json resolved = OptionsToJson(options);
  std::vector<std::string> keys;
  Leaves(preset, "", &keys);
  ASSERT_GE(keys.size(), 15u);
  for (const std::string& key : keys) {
    EXPECT_EQ(At(resolved, key), At(preset, key)) << key;
    EXPECT_NE(At(defaults, key), At(preset, key)) << key << " repeats the default";
  }
}

TEST(PaperPreset, ReadmeGivesAReasonForEveryKey) {
  const auto dir = testing::SourceDir() / "configs";
  std::ifstream in(dir / "README.md");
  ASSERT_TRUE(in) << (dir / "README.md");
  std::stringstream text;
  text << in.rdbuf();
  std::vector<std::string> keys;
  Leaves(ReadJsonFile(dir / "paper.json"), "", &keys);
  for (const std::string& key : keys)
    EXPECT_NE(text.str().find("`" + key + "`"), std::string::npos) << key << " has no reason";
}

TEST(PaperPreset, TurnsOffWhatThePaperDoesNotDo) {
  ReconstructOptions options;
  ResolveOptions(&options, {(testing::SourceDir() / "configs" / "paper.json").string()}, {});
  EXPECT_EQ(options.stages2d.orientation.downsample, 1);
  EXPECT_EQ(options.stages2d.orientation.pool_sigma_px, 0.0);
  EXPECT_EQ(options.stages2d.trace.max_field_deviation_deg, 0.0);
  EXPECT_FALSE(options.stages2d.grow2d.require_facing);
  EXPECT_EQ(options.stages2d.grow2d.max_gap_angle_deg, 0.0);
  EXPECT_EQ(options.stages2d.grow2d.max_gap_field_deg, 0.0);
  EXPECT_EQ(options.lift.robust_window, 0);
  EXPECT_EQ(options.lift.max_ir_ratio, 0.0);
  EXPECT_FALSE(options.merge.join_extensions);
  EXPECT_FALSE(options.stages2d.mask.refine);
  EXPECT_FALSE(options.stages2d.streamlines.enabled);
  EXPECT_FALSE(options.icp.use_planes);
  EXPECT_EQ(options.icp.trim_fraction, 0.0);
  EXPECT_EQ(options.icp.max_fit_rms_m, 0.0);
}

}  // namespace
}  // namespace hairlab
