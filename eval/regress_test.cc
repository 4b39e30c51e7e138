#include "eval/regress.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/fs.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

TEST(Regress, MovedMetricsAreFlagged) {
  testing::ScratchDir dir;
  AtomicWriteFile(dir / "scene.json", "{}");
  AtomicWriteFile(dir / "b.json", R"({"format": "hairlab.baseline", "version": 1, "scene": "scene.json",
    "seed": 7, "metrics": {"a": {"value": 0.5, "tolerance": 0.02}, "b": {"value": null, "tolerance": 0},
                           "c": {"value": 1.0, "tolerance": 0.1}}})");
  const Baseline b = ReadBaseline(dir / "b.json");
  ASSERT_EQ(b.metrics.size(), 3u);
  const Json row = Json::parse(R"({"a": 0.515, "b": 0.3, "c": 1.2})");
  const auto lines = CompareToBaseline(b, row);
  EXPECT_FALSE(lines[0].moved);  // within 0.02
  EXPECT_TRUE(lines[1].moved);   // null -> number
  EXPECT_TRUE(lines[2].moved);   // 0.2 > 0.1
  EXPECT_NE(FormatRegression(lines).find("MOVED"), std::string::npos);
  UpdateBaseline(b, row);
  const auto after = CompareToBaseline(ReadBaseline(dir / "b.json"), row);
  for (const auto& l : after) EXPECT_FALSE(l.moved) << l.key;
}

TEST(Regress, BadBaselineFilesAreErrors) {
  testing::ScratchDir dir;
  AtomicWriteFile(dir / "scene.json", "{}");
  AtomicWriteFile(dir / "b.json", R"({"format": "hairlab.baseline", "version": 1, "scene": "scene.json",
    "seed": 7, "metrics": {"a": {"value": "x", "tolerance": 0.02}}})");
  EXPECT_THROW(ReadBaseline(dir / "b.json"), Error);
  AtomicWriteFile(dir / "b.json", R"({"format": "hairlab.baseline", "version": 1, "scene": "scene.json",
    "seed": 7, "metric": {}})");
  EXPECT_THROW(ReadBaseline(dir / "b.json"), Error);
}

}  // namespace
}  // namespace hairlab
