// Tests of the small core utilities: files, JSON, units.
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/fs.h"
#include "core/json_io.h"
#include "core/parallel.h"
#include "core/units.h"
#include "tests/testing.h"

namespace fs = std::filesystem;

namespace hairlab {
namespace {

TEST(Fs, AtomicWriteLeavesNoTemporaries) {
  testing::ScratchDir dir;
  AtomicWriteFile(dir / "sub" / "a.txt", "hello");
  EXPECT_EQ(ReadFileBytes(dir / "sub" / "a.txt"), "hello");
  AtomicWriteFile(dir / "sub" / "a.txt", "again");
  EXPECT_EQ(ReadFileBytes(dir / "sub" / "a.txt"), "again");
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir / "sub")) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
}

TEST(Fs, FailedWriteKeepsTheOldFile) {
  testing::ScratchDir dir;
  AtomicWriteFile(dir / "a.txt", "old");
  EXPECT_THROW(WriteAtomically(dir / "a.txt",
                               [](const fs::path& tmp) {
                                 std::ofstream(tmp) << "half";
                                 Fail("simulated crash");
                               }),
               Error);
  EXPECT_EQ(ReadFileBytes(dir / "a.txt"), "old");
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir.path())) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
}

TEST(Fs, ReadMissingNamesThePath) {
  try {
    ReadFileBytes("/nonexistent/hairlab/file.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/hairlab/file.json"), std::string::npos);
  }
}

TEST(Fs, StagingDirAppearsOnlyOnCommit) {
  testing::ScratchDir dir;
  const fs::path target = dir / "out";
  {
    StagingDir staging(target);
    AtomicWriteFile(staging.path() / "x.txt", "1");
    EXPECT_FALSE(fs::exists(target));
  }
  EXPECT_FALSE(fs::exists(target));  // no commit: nothing left behind
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir.path())) entries += 1, (void)e;
  EXPECT_EQ(entries, 0);
  {
    StagingDir staging(target);
    AtomicWriteFile(staging.path() / "x.txt", "2");
    staging.Commit();
  }
  EXPECT_EQ(ReadFileBytes(target / "x.txt"), "2");
  {
    StagingDir staging(target);  // replaces the old folder whole
    AtomicWriteFile(staging.path() / "y.txt", "3");
    staging.Commit();
  }
  EXPECT_FALSE(fs::exists(target / "x.txt"));
  EXPECT_EQ(ReadFileBytes(target / "y.txt"), "3");
}

TEST(Json, ParseErrorsNameFileLineAndColumn) {
  try {
    ParseJson("{\n  \"a\": 1,\n  \"b\": ]\n}", "scene.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("scene.json:3:"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ParseJson("", "empty.json"), Error);
}

// A number beyond a double is nlohmann's out_of_range, not a parse_error; it is
// still an Error naming the file (an input of the capture fuzzer, tests/fuzz/).
TEST(Json, NumbersBeyondADoubleAreAnErrorNamingTheFile) {
  for (const char* text : {"[1e999]", "{\"t\": -6.9e418}", "1.5e400"}) {
    try {
      ParseJson(text, "rig.json");
      ADD_FAILURE() << text;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("rig.json: invalid JSON: number overflow"),
                std::string::npos)
          << e.what();
    }
  }
  EXPECT_EQ(ParseJson("[1e308]", "t")[0].get<double>(), 1e308);
}

TEST(Json, IntegersAboveInt64AreRefused) {
  const Json j = ParseJson("[9223372036854775807, 9223372036854775808]", "t");
  EXPECT_EQ(JsonInt(j[0], "t[0]"), 9223372036854775807);
  EXPECT_THROW(JsonInt(j[1], "t[1]"), Error);
}

TEST(Json, WriteIsStable) {
  testing::ScratchDir dir;
  Json j;
  j["z"] = 1;
  j["a"] = {1.5, 2};
  WriteJsonFile(dir / "a.json", j);
  WriteJsonFile(dir / "b.json", ReadJsonFile(dir / "a.json"));
  EXPECT_EQ(ReadFileBytes(dir / "a.json"), ReadFileBytes(dir / "b.json"));
  EXPECT_EQ(ReadFileBytes(dir / "a.json").substr(0, 9), "{\n  \"z\": ");  // insertion order kept
}

TEST(Json, TypedAccessErrors) {
  const Json j = ParseJson(R"({"n": "x", "i": 2.5})", "t");
  EXPECT_THROW(JsonAt(j, "missing", "t"), Error);
  EXPECT_THROW(JsonNumber(j["n"], "t.n"), Error);
  EXPECT_THROW(JsonInt(j["i"], "t.i"), Error);
  EXPECT_EQ(JsonNumber(j["i"], "t.i"), 2.5);
}

TEST(Units, MetresPerUnit) {
  EXPECT_EQ(MetresPerUnit("m"), 1.0);
  EXPECT_EQ(MetresPerUnit("cm"), 0.01);
  EXPECT_EQ(MetresPerUnit("mm"), 0.001);
  try {
    MetresPerUnit("in", "--units");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "--units must be m, cm or mm, got 'in'");
  }
}

// Every task runs beside the caller's own parallel work; Wait() rethrows the
// first failure in start order (not in finishing order) after all have run.
TEST(BackgroundTasks, RunEveryTaskAndRethrowTheFirstFailureInStartOrder) {
  for (int threads : {1, 2}) {
    SetThreadCount(threads);
    std::atomic<int> ran{0};
    BackgroundTasks tasks;
    for (int i = 0; i < 20; ++i) tasks.Run([&] { ++ran; });
    std::atomic<int64_t> sum{0};
    ParallelFor(0, 1000, [&](int64_t i) { sum += i; });
    tasks.Wait();
    EXPECT_EQ(ran, 20);
    EXPECT_EQ(sum, 499500);

    tasks.Run([&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      Fail("first started");
    });
    tasks.Run([] { Fail("second started"); });
    tasks.Run([&] { ++ran; });
    EXPECT_ERROR_HAS(tasks.Wait(), "first started");
    EXPECT_EQ(ran, 21);
    tasks.Wait();  // the errors were reported once
  }
  SetThreadCount(0);
}

TEST(ParallelTasks, RunEveryTaskAndRethrowTheFirstFailureInTaskOrder) {
  std::atomic<int> ran{0};
  EXPECT_ERROR_HAS(ParallelTasks({[&] { ++ran; }, [] { Fail("task 1"); }, [] { Fail("task 2"); },
                                  [&] { ++ran; }}),
                   "task 1");
  EXPECT_EQ(ran, 2);
}

}  // namespace
}  // namespace hairlab
