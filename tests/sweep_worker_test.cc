// `hairlab sweep` with its point workers (one `hairlab sweep-worker` per job,
// the truth loaded once per capture) against a process per command
// (--process-per-command) on a tiny study: the rows hold the same metrics,
// the second point scored by a worker that loaded the truth for the first.
#include <filesystem>
#include <map>
#include <string>

#include <gtest/gtest.h>

#include "core/fs.h"
#include "core/json_io.h"
#include "eval/sweep.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

namespace fs = std::filesystem;

// Each row's metrics (every key but the timings and the reconstruction's
// path, which names the sweep folder), by config_hash.
std::map<std::string, Json> Metrics(const fs::path& sweep) {
  std::map<std::string, Json> out;
  for (Json row : ReadRows(sweep / "rows.jsonl")) {
    for (const char* k : {"seconds", "timings", "inputs.recon"}) row.erase(k);
    out[row["config_hash"].get<std::string>()] = row;
  }
  return out;
}

TEST(SweepWorker, RowsEqualAProcessPerCommand) {
  testing::ScratchDir work;
  const fs::path tiny = testing::SourceDir() / "tests" / "slurm" / "tiny_scene.json";
  AtomicWriteFile(work / "study.json",
                  "{\"format\": \"hairlab.study\", \"version\": 1, \"name\": \"worker\", "
                  "\"scenes\": [\"" + tiny.string() + "\"], \"seeds\": [1], "
                  "\"axes\": {\"connect3d.a\": [5, 20]}}");
  std::string output;
  for (const char* mode : {"workers", "processes"}) {
    const std::string flag = std::string(mode) == "processes" ? " --process-per-command" : "";
    ASSERT_EQ(testing::RunHairlab("sweep --quiet --no-summary --jobs 1 --threads-per-point 1"
                                  " --study " + (work / "study.json").string() +
                                      " --capture-cache " + (work / "captures").string() +
                                      " --out " + (work / mode).string() + flag,
                                  &output),
              0)
        << output;
  }
  const auto workers = Metrics(work / "workers");
  const auto processes = Metrics(work / "processes");
  ASSERT_EQ(workers.size(), 2u);
  ASSERT_EQ(processes.size(), 2u);
  for (const auto& [hash, row] : workers) {
    ASSERT_TRUE(processes.count(hash)) << hash;
    EXPECT_EQ(row["status"], "ok") << row.dump();
    EXPECT_TRUE(row.contains("strands.f1.2mm_20deg"));
    const Json& other = processes.at(hash);
    for (auto it = row.begin(); it != row.end(); ++it)
      EXPECT_EQ(it.value(), other.value(it.key(), Json("absent"))) << hash << " " << it.key();
    EXPECT_EQ(row.size(), other.size()) << hash;
  }
}

}  // namespace
}  // namespace hairlab
