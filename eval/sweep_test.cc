#include "eval/sweep.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <map>
#include <set>
#include <thread>

#include "core/error.h"
#include "core/fs.h"
#include "eval/report.h"
#include "tests/testing.h"

namespace fs = std::filesystem;

namespace hairlab {
namespace {

// A runner that computes a known "metric" from the options, in-process.
class FakeRunner : public PointRunner {
 public:
  std::atomic<int> captures{0}, points{0};
  int sleep_ms = 0;
  fs::path EnsureCapture(const SweepPoint& p, const Study&, const SweepOptions& o) override {
    ++captures;
    const fs::path dir = o.out_dir / "captures" / p.capture_key;
    fs::create_directories(dir);
    AtomicWriteFile(dir / "capture.json", "{}");
    return dir;
  }
  Json RunPoint(const SweepPoint& p, const Study&, const fs::path&, const fs::path&,
                const SweepOptions&) override {
    ++points;
    if (sleep_ms) std::this_thread::sleep_for(std::chrono::milliseconds(sleep_ms));
    const double a = p.options.value("connect3d.a", 0.0);
    if (a < 0) Fail("a negative a is not allowed");
    Json r;
    r["metrics"] = FlattenJson(Json::parse(R"({"strands": {"f1": {"2mm_20deg": 0}}})"));
    r["metrics"]["strands.f1.2mm_20deg"] = a * 0.1 + static_cast<double>(p.seed);
    return r;
  }
};

struct StudyFixture {
  testing::ScratchDir dir;
  fs::path study_file;
  explicit StudyFixture(const std::string& axes_json, const std::string& extra = "") {
    AtomicWriteFile(dir / "scenes" / "tiny.json", R"({"wig": {"count": 10}})");
    AtomicWriteFile(dir / "base.json", R"({"connect3d": {"g": 0.5}})");
    study_file = dir / "study.json";
    AtomicWriteFile(study_file, R"({"scenes": ["scenes/tiny.json"], "seeds": [1, 2],
                                    "base_config": "base.json", "axes": )" +
                                    axes_json + extra + "}");
  }
};

TEST(Study, GridExpansionAndRanges) {
  StudyFixture f(R"({"connect3d.a": [1, 5], "connect3d.b": {"from": 10, "to": 40, "step": 10},
                     "scene.wig.count": [10, 20]})");
  const Study study = ReadStudy(f.study_file);
  EXPECT_EQ(study.axes[1].values.size(), 4u);
  const auto points = ExpandStudy(study);
  EXPECT_EQ(points.size(), 2u * 2 * 4 * 2);  // seeds x a x b x scene axis
  std::set<std::string> hashes, captures;
  for (const auto& p : points) {
    hashes.insert(p.config_hash);
    captures.insert(p.capture_key);
    EXPECT_FALSE(p.options.contains("scene.wig.count"));
    EXPECT_TRUE(p.scene_options.contains("wig.count"));
  }
  EXPECT_EQ(hashes.size(), points.size());  // unique per point
  EXPECT_EQ(captures.size(), 2u * 2);       // seeds x scene axis: simulated once each
  EXPECT_EQ(points[0].ReconSets(study)[0], "connect3d.a=1");
}

TEST(Study, HashIgnoresAxisOrderButNotValues) {
  StudyFixture f1(R"({"connect3d.a": [1], "connect3d.b": [2]})");
  StudyFixture f2(R"({"connect3d.b": [2], "connect3d.a": [1]})");
  StudyFixture f3(R"({"connect3d.b": [2], "connect3d.a": [1.5]})");
  EXPECT_EQ(ExpandStudy(ReadStudy(f1.study_file))[0].config_hash,
            ExpandStudy(ReadStudy(f2.study_file))[0].config_hash);
  EXPECT_NE(ExpandStudy(ReadStudy(f1.study_file))[0].config_hash,
            ExpandStudy(ReadStudy(f3.study_file))[0].config_hash);
}

TEST(Study, LatinHypercubeFillsEveryStratum) {
  StudyFixture f(R"({})", R"(, "sampling": {"method": "latin_hypercube", "count": 10, "seed": 3,
                     "ranges": {"connect3d.a": [0, 10], "orientation.num_orientations": {"range": [8, 64], "integer": true}}})");
  const auto points = ExpandStudy(ReadStudy(f.study_file));
  ASSERT_EQ(points.size(), 20u);
  std::set<int> strata;
  for (int i = 0; i < 10; ++i) {
    const double a = points[i].options["connect3d.a"].get<double>();
    strata.insert(static_cast<int>(a));  // stratum width 1
    EXPECT_TRUE(points[i].options["orientation.num_orientations"].is_number_integer());
  }
  EXPECT_EQ(strata.size(), 10u);
}

// A repository in miniature: scenes/, experiments/splits/, experiments/studies/.
struct SplitFixture {
  testing::ScratchDir dir;
  fs::path studies;
  SplitFixture() {
    for (const char* name : {"a", "b", "c"})
      AtomicWriteFile(dir / "scenes" / (std::string(name) + ".json"),
                      StrCat(R"({"wig": {"count": )", name[0] - 'a' + 10, "}}"));
    AtomicWriteFile(dir / "experiments" / "splits" / "tune.json",
                    R"({"format": "hairlab.split", "version": 1, "name": "tune",
                        "scene_dir": "../../scenes", "scenes": ["a", "b"]})");
    AtomicWriteFile(dir / "experiments" / "splits" / "test.json",
                    R"({"name": "test", "scene_dir": "../../scenes", "scenes": ["c"]})");
    AtomicWriteFile(dir / "configs" / "paper.json", R"({"connect3d": {"g": 0.25}})");
    AtomicWriteFile(dir / "configs" / "other.json", R"({"connect3d": {"g": 0.75}})");
    studies = dir / "experiments" / "studies";
  }
  Study Read(const std::string& body) {
    AtomicWriteFile(studies / "study.json", body);
    return ReadStudy(studies / "study.json");
  }
};

TEST(Study, SplitsNameTheirScenesAndTagEveryPoint) {
  SplitFixture f;
  const Study study = f.Read(R"({"splits": ["tune", "test"], "seeds": [1, 2]})");
  ASSERT_EQ(study.scenes.size(), 3u);
  EXPECT_EQ(study.scenes[2], fs::weakly_canonical(f.dir / "scenes" / "c.json"));
  const auto points = ExpandStudy(study);
  ASSERT_EQ(points.size(), 6u);
  EXPECT_EQ(points[0].split, "tune");
  EXPECT_EQ(points[3].split, "tune");
  EXPECT_EQ(points[4].split, "test");
  EXPECT_EQ(points[4].scene.filename(), "c.json");
  // The same scenes listed by file give the same points (hashes) as by split.
  const Study listed = f.Read(R"({"scenes": ["../../scenes/a.json", "../../scenes/b.json",
                                            "../../scenes/c.json"], "seeds": [1, 2]})");
  const auto same = ExpandStudy(listed);
  for (size_t i = 0; i < points.size(); ++i) {
    EXPECT_EQ(same[i].config_hash, points[i].config_hash);
    EXPECT_TRUE(same[i].split.empty());
  }
  // A split by path.
  EXPECT_EQ(f.Read(R"({"splits": ["../splits/test.json"], "seeds": [1]})").scenes.size(), 1u);
}

TEST(Study, BadSplitsNameTheProblem) {
  SplitFixture f;
  auto expect_error = [&](const std::string& body, const std::string& needle) {
    try {
      ExpandStudy(f.Read(body));
      ADD_FAILURE() << "no error for " << body;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error(R"({"splits": ["nope"], "seeds": [1]})", "no split file");
  expect_error(R"({"splits": ["tune", "tune"], "seeds": [1]})", "listed twice");
  expect_error(R"({"scenes": ["../../scenes/a.json"], "splits": ["tune"], "seeds": [1]})",
               "listed twice");
  expect_error(R"({"seeds": [1]})", "'splits'");
  AtomicWriteFile(f.dir / "experiments" / "splits" / "bad.json",
                  R"({"scene_dir": "../../scenes", "scenes": ["a", "missing"]})");
  expect_error(R"({"splits": ["bad"], "seeds": [1]})", "listed in split 'bad'");
  AtomicWriteFile(f.dir / "experiments" / "splits" / "typo.json",
                  R"({"scene_dir": "../../scenes", "scene": ["a"]})");
  expect_error(R"({"splits": ["typo"], "seeds": [1]})", "unknown option 'scene'");
}

TEST(Study, ConfigAxisComparesConfigFilesAfterTheCommandsAndBase) {
  SplitFixture f;
  AtomicWriteFile(f.studies / "base.json", R"({"connect3d": {"a": 2}})");
  Study study = f.Read(R"({"splits": ["test"], "seeds": [1], "base_config": "base.json",
                           "axes": {"config": ["default", "../../configs/paper.json"],
                                    "connect3d.b": [10, 20]}})");
  study.command_configs = {f.dir / "configs" / "other.json"};
  const auto points = ExpandStudy(study);
  ASSERT_EQ(points.size(), 4u);
  EXPECT_EQ(points[0].options["config"], "default");
  EXPECT_EQ(points[2].options["config"], "paper");
  EXPECT_TRUE(points[0].config_file.empty());
  const auto files = points[2].ConfigFiles(study);
  ASSERT_EQ(files.size(), 3u);
  EXPECT_EQ(files[0], f.dir / "configs" / "other.json");
  EXPECT_EQ(files[1].filename(), "base.json");
  EXPECT_EQ(files[2].filename(), "paper.json");
  EXPECT_EQ(points[0].ConfigFiles(study).size(), 2u);
  // The axis is not an option for --set.
  EXPECT_EQ(points[2].ReconSets(study), std::vector<std::string>{"connect3d.b=10"});
  // A config file's contents are part of the hash, as are the command's configs.
  const std::string before = points[2].config_hash;
  AtomicWriteFile(f.dir / "configs" / "paper.json", R"({"connect3d": {"g": 0.3}})");
  EXPECT_NE(ExpandStudy(study)[2].config_hash, before);
  EXPECT_EQ(ExpandStudy(study)[0].config_hash, points[0].config_hash);
  study.command_configs.clear();
  EXPECT_NE(ExpandStudy(study)[0].config_hash, points[0].config_hash);
  // Two values with one name, and a linked config axis, are errors.
  EXPECT_THROW(f.Read(R"({"splits": ["test"], "seeds": [1], "axes": {"config":
                         ["../../configs/paper.json", "../splits/paper.json"]}})"),
               Error);
  EXPECT_THROW(f.Read(R"({"splits": ["test"], "seeds": [1], "axes": {"config+connect3d.a":
                         [["default", 1]]}})"),
               Error);
}

TEST(Study, BadStudiesNameTheProblem) {
  auto expect_error = [](const std::string& body, const std::string& needle) {
    testing::ScratchDir dir;
    AtomicWriteFile(dir / "s.json", R"({"a": 1})");
    AtomicWriteFile(dir / "study.json", body);
    try {
      ExpandStudy(ReadStudy(dir / "study.json"));
      ADD_FAILURE() << "no error for " << body;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error(R"({"scenes": ["s.json"], "seeds": [1], "axis": {}})", "unknown option 'axis'");
  expect_error(R"({"scenes": ["s.json"], "seeds": [1], "axes": {"a": []}})", "has no values");
  expect_error(R"({"scenes": [], "seeds": [1]})", "'scenes'");
  expect_error(R"({"scenes": ["missing.json"], "seeds": [1]})", "missing.json");
  expect_error(R"({"scenes": ["s.json"], "seeds": [1.5]})", "seeds[0]");
  expect_error(R"({"scenes": ["s.json"], "seeds": [1], "axes": {"a": {"from": 1, "to": 2}}})",
               "exactly one");
  expect_error(
      R"({"scenes": ["s.json"], "seeds": [1], "sampling": {"method": "sobol", "count": 2, "ranges": {"a": [0, 1]}}})",
      "sampling.method");
}

SweepOptions Options(const fs::path& out) {
  SweepOptions o;
  o.out_dir = out;
  o.jobs = 2;
  return o;
}

TEST(Sweep, RunsRecordsFailuresAndResumes) {
  StudyFixture f(R"({"connect3d.a": [-1, 2, 4]})");
  const Study study = ReadStudy(f.study_file);
  FakeRunner runner;
  SweepSummary s = RunSweep(study, Options(f.dir / "out"), &runner);
  EXPECT_EQ(s.total_points, 6);
  EXPECT_EQ(s.ran, 6);
  EXPECT_EQ(s.failed, 2);  // a = -1 at both seeds
  EXPECT_EQ(runner.captures.load(), 2);
  auto rows = ReadRows(f.dir / "out" / "rows.jsonl");
  ASSERT_EQ(rows.size(), 6u);
  int failed = 0;
  for (const auto& r : rows) {
    if (r["status"] == "failed") {
      ++failed;
      EXPECT_NE(r["error"].get<std::string>().find("negative"), std::string::npos);
    } else {
      EXPECT_DOUBLE_EQ(r["strands.f1.2mm_20deg"].get<double>(),
                       r["options"]["connect3d.a"].get<double>() * 0.1 + r["seed"].get<double>());
    }
  }
  EXPECT_EQ(failed, 2);
  // Re-run: nothing left to do.
  FakeRunner again;
  s = RunSweep(study, Options(f.dir / "out"), &again);
  EXPECT_EQ(s.ran, 0);
  EXPECT_EQ(s.skipped, 6);
  EXPECT_EQ(again.points.load(), 0);
  // Retrying failed points appends their new rows.
  SweepOptions retry = Options(f.dir / "out");
  retry.retry_failed = true;
  s = RunSweep(study, retry, &again);
  EXPECT_EQ(s.ran, 2);
  const std::string csv = ReadFileBytes(f.dir / "out" / "rows.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "config_hash,status,error,scene,seed,seconds,option:connect3d.a,strands.f1.2mm_20deg,"
            "timing:engine_s");
}

TEST(Sweep, CapturesOnlySimulatesEachCaptureOnceAndRunsNoPoint) {
  StudyFixture f(R"({"connect3d.a": [1, 2], "scene.wig.count": [10, 20]})");
  const Study study = ReadStudy(f.study_file);
  FakeRunner runner;
  SweepOptions o = Options(f.dir / "out");
  o.captures_only = true;
  const SweepSummary s = RunSweep(study, o, &runner);
  EXPECT_EQ(runner.captures.load(), 2 * 2);  // seeds x scene axis, not x a
  EXPECT_EQ(s.captures_simulated, 2 * 2);
  EXPECT_EQ(runner.points.load(), 0);
  EXPECT_EQ(s.ran, 0);
  EXPECT_TRUE(ReadRows(f.dir / "out" / "rows.jsonl").empty());
}

TEST(Sweep, TornLastLineIsIgnoredAndFenced) {
  testing::ScratchDir dir;
  const fs::path rows = dir / "rows.jsonl";
  AppendRow(rows, Json::parse(R"({"config_hash": "a", "status": "ok"})"));
  {
    std::string text = ReadFileBytes(rows) + R"({"config_hash": "b", "sta)";
    AtomicWriteFile(rows, text);
  }
  EXPECT_EQ(ReadRows(rows).size(), 1u);
  AppendRow(rows, Json::parse(R"({"config_hash": "c", "status": "ok"})"));
  const auto back = ReadRows(rows);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1]["config_hash"], "c");
}

TEST(Sweep, ShardsMergeToTheFullRun) {
  StudyFixture f(R"({"connect3d.a": [1, 2, 3, 4, 5]})");
  const Study study = ReadStudy(f.study_file);
  FakeRunner full;
  RunSweep(study, Options(f.dir / "full"), &full);
  for (int i = 0; i < 3; ++i) {
    SweepOptions o = Options(f.dir / "sharded");
    o.shard_index = i;
    o.shard_count = 3;
    FakeRunner r;
    RunSweep(study, o, &r);
  }
  EXPECT_EQ(MergeSweep(f.dir / "sharded"), 10);
  std::map<std::string, double> a, b;
  for (const auto& r : ReadRows(f.dir / "full" / "rows.jsonl"))
    a[r["config_hash"]] = r["strands.f1.2mm_20deg"];
  for (const auto& r : ReadRows(f.dir / "sharded" / "rows.jsonl"))
    b[r["config_hash"]] = r["strands.f1.2mm_20deg"];
  EXPECT_EQ(a, b);
}

TEST(Sweep, SigkillLosesNothingAndDuplicatesNothing) {
  StudyFixture f(R"({"connect3d.a": [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]})");
  const Study study = ReadStudy(f.study_file);
  const fs::path out = f.dir / "out";
  for (int attempt = 0; attempt < 3; ++attempt) {
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      FakeRunner r;
      r.sleep_ms = 40;
      RunSweep(study, Options(out), &r);
      ::_exit(0);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(150 + 70 * attempt));
    ::kill(pid, SIGKILL);
    int status = 0;
    ::waitpid(pid, &status, 0);
  }
  FakeRunner finish;
  RunSweep(study, Options(out), &finish);
  std::multiset<std::string> hashes;
  for (const auto& r : ReadRows(out / "rows.jsonl")) hashes.insert(r["config_hash"]);
  EXPECT_EQ(hashes.size(), 20u);
  std::set<std::string> unique(hashes.begin(), hashes.end());
  EXPECT_EQ(unique.size(), 20u);
  EXPECT_LT(finish.points.load(), 20);  // the killed runs did part of the work
}

TEST(Study, LinkedAxisMovesItsPathsTogether) {
  StudyFixture f(
      R"({"scene.calibration.rotation_error_deg+scene.calibration.translation_error_mm":
             [[0, 0], [1, 10], [4, 40]],
          "icp.enabled": [true, false]})");
  const Study study = ReadStudy(f.study_file);
  const auto points = ExpandStudy(study);
  ASSERT_EQ(points.size(), 2u * 3 * 2);  // seeds x linked values x icp, not x 3 again
  EXPECT_EQ(points[2].scene_options,
            Json::parse(R"({"calibration.rotation_error_deg": 1,
                            "calibration.translation_error_mm": 10})"));
  EXPECT_EQ(points[2].options, Json::parse(R"({"icp.enabled": true})"));
  EXPECT_EQ(points[2].capture_key, points[3].capture_key);  // icp does not re-simulate
  EXPECT_NE(points[0].capture_key, points[2].capture_key);
  EXPECT_EQ(LinkedAxisPaths("a.b+c.d"), (std::vector<std::string>{"a.b", "c.d"}));
  EXPECT_EQ(LinkedAxisPaths("a.b"), (std::vector<std::string>{"a.b"}));

  auto expect_error = [](const std::string& axes, const std::string& needle) {
    StudyFixture bad(axes);
    try {
      ReadStudy(bad.study_file);
      ADD_FAILURE() << "no error for " << axes;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error(R"({"connect3d.a+connect3d.b": [[1, 2], [3]]})", "a list of 2 values");
  expect_error(R"({"connect3d.a+connect3d.b": [5]})", "a list of 2 values");
  expect_error(R"({"connect3d.a+": [[1, 2]]})", "joined by '+'");
}

TEST(Study, OneAtATimeVariesEachAxisAloneAroundTheCentre) {
  StudyFixture f(
      R"({"connect3d.a": [0, 5, 20], "connect3d.b": [10, 40], "icp.enabled": [true, false]})",
      R"(, "design": "one_at_a_time", "center": {"connect3d.a": 5, "connect3d.b": 40})");
  const Study study = ReadStudy(f.study_file);
  EXPECT_EQ(study.center["icp.enabled"], true);  // unnamed axes centre on their first value
  const auto points = ExpandStudy(study);
  ASSERT_EQ(points.size(), 2u * (1 + 2 + 1 + 1));  // seeds x (centre + other values)
  EXPECT_EQ(points[0].options,
            Json::parse(R"({"connect3d.a": 5, "connect3d.b": 40, "icp.enabled": true})"));
  EXPECT_EQ(points[1].options,
            Json::parse(R"({"connect3d.a": 0, "connect3d.b": 40, "icp.enabled": true})"));
  EXPECT_EQ(points[3].options,
            Json::parse(R"({"connect3d.a": 5, "connect3d.b": 10, "icp.enabled": true})"));
  EXPECT_EQ(points[4].options,
            Json::parse(R"({"connect3d.a": 5, "connect3d.b": 40, "icp.enabled": false})"));
  // The same configuration hashes the same in a grid: rows are shared between designs.
  StudyFixture g(R"({"connect3d.a": [5], "connect3d.b": [40], "icp.enabled": [true]})");
  EXPECT_EQ(ExpandStudy(ReadStudy(g.study_file))[0].config_hash, points[0].config_hash);

  auto expect_error = [](const std::string& extra, const std::string& needle) {
    StudyFixture bad(R"({"connect3d.a": [0, 5]})", extra);
    try {
      ReadStudy(bad.study_file);
      ADD_FAILURE() << "no error for " << extra;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error(R"(, "design": "one_at_a_time", "center": {"connect3d.a": 7})",
               "not one of the axis's values");
  expect_error(R"(, "design": "one_at_a_time", "center": {"connect3d.q": 0})",
               "not one of the axes");
  expect_error(R"(, "center": {"connect3d.a": 0})", "needs \"design\"");
  expect_error(R"(, "design": "sobol")", "'design'");
}

// Hand-made rows: f1 by (a, b, seed); error = 10 * f1 (lower is better).
std::vector<Json> HandRows() {
  const double f1[2][2][2] = {{{0.1, 0.2}, {0.3, 0.4}},
                              {{0.5, 0.6}, {0.7, 1.0}}};  // [a][b false?][seed]
  std::vector<Json> rows;
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 2; ++b)
      for (int seed = 0; seed < 2; ++seed) {
        Json r;
        r["config_hash"] = StrCat("h", a, b, seed);
        r["status"] = "ok";
        r["scene"] = "tiny.json";
        r["seed"] = seed + 1;
        r["options"] = {{"connect3d.a", a + 1}, {"icp.enabled", b == 0}};
        r["scene_options"] = Json::object();
        r["strands.f1.3mm_30deg"] = f1[a][b][seed];
        r["strands.mean_error_mm.pred_to_true"] = 10 * f1[a][b][seed];
        r["timings"] = {{"reconstruct_s", 2.0 * (seed + 1)}, {"engine_s", 0.01}};
        rows.push_back(r);
      }
  Json failed = rows[0];
  failed["config_hash"] = "failed";
  failed["status"] = "failed";
  failed["seed"] = 3;
  failed["strands.f1.3mm_30deg"] = 100.0;
  rows.push_back(failed);
  return rows;
}

const Json* Effect(const Json& summary, const std::string& factor, const Json& value,
                   const std::string& metric) {
  for (const auto& e : summary["effects"])
    if (e["factor"] == factor && e["value"] == value && e["metric"] == metric) return &e;
  return nullptr;
}

TEST(SweepSummary, MarginalMeansOverSeedsAndBestPoints) {
  const Json s = SummarizeSweepRows(HandRows(), Json(), {});
  EXPECT_EQ(s["ok"], 8);
  EXPECT_EQ(s["failed"], 1);
  EXPECT_EQ(s["seeds"], Json::parse("[1, 2]"));
  EXPECT_EQ(s["metrics"],
            Json::parse(R"(["strands.f1.3mm_30deg", "strands.mean_error_mm.pred_to_true"])"));
  EXPECT_EQ(s["factors"], Json::parse(R"(["connect3d.a", "icp.enabled"])"));
  const std::string f1 = "strands.f1.3mm_30deg";
  // a = 1: per seed (0.1 + 0.3) / 2 = 0.2 and (0.2 + 0.4) / 2 = 0.3.
  const Json* e = Effect(s, "connect3d.a", 1, f1);
  ASSERT_NE(e, nullptr);
  EXPECT_NEAR((*e)["mean"].get<double>(), 0.25, 1e-12);
  EXPECT_NEAR((*e)["sd"].get<double>(), std::sqrt(2 * 0.05 * 0.05), 1e-12);
  EXPECT_EQ((*e)["rows"], 4);
  EXPECT_EQ((*e)["seeds"], 2);
  EXPECT_NEAR((*e)["per_seed"]["2"].get<double>(), 0.3, 1e-12);
  EXPECT_NEAR((*e)["min"].get<double>(), 0.1, 1e-12);
  EXPECT_NEAR((*e)["max"].get<double>(), 0.4, 1e-12);
  e = Effect(s, "connect3d.a", 2, f1);
  ASSERT_NE(e, nullptr);
  EXPECT_NEAR((*e)["mean"].get<double>(), 0.7, 1e-12);
  EXPECT_NEAR((*e)["sd"].get<double>(), std::sqrt(2 * 0.1 * 0.1), 1e-12);
  e = Effect(s, "icp.enabled", false, f1);  // (0.3 + 0.7) / 2, (0.4 + 1.0) / 2
  ASSERT_NE(e, nullptr);
  EXPECT_NEAR((*e)["mean"].get<double>(), 0.6, 1e-12);
  // Best: f1 high, error low; each configuration averaged over its seeds.
  const Json& best_f1 = s["best"][f1];
  ASSERT_EQ(best_f1.size(), 4u);
  EXPECT_EQ(best_f1[0]["label"], "connect3d.a=2, icp.enabled=false");
  EXPECT_NEAR(best_f1[0]["mean"].get<double>(), 0.85, 1e-12);
  EXPECT_NEAR(best_f1[0]["sd"].get<double>(), 0.15 * std::sqrt(2.0), 1e-12);
  EXPECT_EQ(best_f1[1]["label"], "connect3d.a=2, icp.enabled=true");
  const Json& best_err = s["best"]["strands.mean_error_mm.pred_to_true"];
  EXPECT_EQ(best_err[0]["label"], "connect3d.a=1, icp.enabled=true");
  EXPECT_NEAR(best_err[0]["mean"].get<double>(), 1.5, 1e-12);
  EXPECT_TRUE(s["lower_is_better"]["strands.mean_error_mm.pred_to_true"].get<bool>());
  EXPECT_NEAR(s["timings"]["reconstruct_s"].get<double>(), 3.0, 1e-12);
  // A single seed has no spread.
  std::vector<Json> one_seed;
  for (const auto& r : HandRows())
    if (r["seed"] == 1) one_seed.push_back(r);
  EXPECT_TRUE(
      Effect(SummarizeSweepRows(one_seed, Json(), {f1}), "connect3d.a", 1, f1)->at("sd").is_null());
}

TEST(SweepSummary, OneAtATimeEffectsUseOnlyRowsAtTheCentre) {
  // Rows of a centre (a=1, icp on), a=2 and icp off; a=1's effect must not
  // include the icp-off rows.
  std::vector<Json> rows;
  for (const auto& r : HandRows())
    if (r["status"] == "ok" &&
        !(r["options"]["connect3d.a"] == 2 && r["options"]["icp.enabled"] == false))
      rows.push_back(r);
  const Json study =
      Json::parse(R"({"design": "one_at_a_time", "center": {"connect3d.a": 1, "icp.enabled": true},
                                     "axes": {"connect3d.a": [1, 2], "icp.enabled": [true, false]}})");
  const Json s = SummarizeSweepRows(rows, study, {"strands.f1.3mm_30deg"});
  const Json* centre = Effect(s, "connect3d.a", 1, "strands.f1.3mm_30deg");
  ASSERT_NE(centre, nullptr);
  EXPECT_EQ((*centre)["rows"], 2);
  EXPECT_NEAR((*centre)["mean"].get<double>(), 0.15, 1e-12);
  const Json* off = Effect(s, "icp.enabled", false, "strands.f1.3mm_30deg");
  ASSERT_NE(off, nullptr);
  EXPECT_NEAR((*off)["mean"].get<double>(), 0.35, 1e-12);
}

TEST(SweepSummary, WritesMarkdownAndCsvFromRowsJsonl) {
  testing::ScratchDir dir;
  for (const auto& r : HandRows()) AppendRow(dir / "rows.jsonl", r);
  SweepSummaryOptions options;
  options.plots = false;
  const fs::path out = WriteSweepSummary(dir.path(), options);
  const std::string effects = ReadFileBytes(out / "effects.csv");
  EXPECT_EQ(effects.substr(0, effects.find('\n')),
            "factor,value,metric,mean,sd_over_seeds,seeds,rows,min,max,per_seed");
  EXPECT_NE(effects.find("connect3d.a,1,strands.f1.3mm_30deg,0.25,"), std::string::npos) << effects;
  const std::string best = ReadFileBytes(out / "best.csv");
  EXPECT_NE(best.find("strands.f1.3mm_30deg,higher,1,\"connect3d.a=2, icp.enabled=false\",0.85"),
            std::string::npos)
      << best;
  const std::string md = ReadFileBytes(out / "summary.md");
  EXPECT_NE(md.find("| 1 | 0.25 ± 0.07071 |"), std::string::npos) << md;
  EXPECT_NE(md.find("### icp.enabled"), std::string::npos) << md;
  EXPECT_NE(md.find("1 failed"), std::string::npos) << md;
  testing::ScratchDir empty;
  EXPECT_THROW(WriteSweepSummary(empty.path(), options), Error);
}

TEST(Sweep, ReusesAMatchingCaptureOnly) {
  testing::ScratchDir dir;
  AtomicWriteFile(dir / "scenes" / "tiny.json",
                  R"({"name": "tiny", "seed": 9, "wig": {"count": 10}})");
  AtomicWriteFile(dir / "study.json", R"({"scenes": ["scenes/tiny.json"], "seeds": [1, 2],
                                          "axes": {"scene.wig.count": [10], "connect3d.a": [1]}})");
  AtomicWriteFile(dir / "plain.json", R"({"scenes": ["scenes/tiny.json"], "seeds": [1, 2]})");
  AtomicWriteFile(dir / "captures" / "tiny" / "capture.json",
                  R"({"source": {"seed": 1, "scene_options": {"name": "tiny", "seed": 1,
                      "wig": {"count": 10, "length_m": 0.3}}}})");
  fs::create_directories(dir / "captures" / "tiny" / "truth");
  const auto plain = ExpandStudy(ReadStudy(dir / "plain.json"));
  EXPECT_EQ(FindReusableCapture(plain[0], dir / "captures"),
            fs::absolute(dir / "captures" / "tiny"));
  EXPECT_TRUE(FindReusableCapture(plain[1], dir / "captures").empty());  // seed 2
  const auto with_scene_axis = ExpandStudy(ReadStudy(dir / "study.json"));
  EXPECT_TRUE(FindReusableCapture(with_scene_axis[0], dir / "captures").empty());  // scene options
  AtomicWriteFile(dir / "scenes" / "tiny.json", R"({"name": "tiny", "wig": {"count": 11}})");
  EXPECT_TRUE(
      FindReusableCapture(ExpandStudy(ReadStudy(dir / "plain.json"))[0], dir / "captures").empty());
}

TEST(Sweep, EmitSlurmWritesAnArrayJob) {
  testing::ScratchDir dir;
  SweepOptions o = Options(dir / "out");
  o.hairlab_binary = "/usr/bin/true";
  const fs::path script = EmitSlurm(dir / "study.json", o, 4, "--time=01:00:00");
  const std::string text = ReadFileBytes(script);
  EXPECT_NE(text.find("#SBATCH --array=0-3"), std::string::npos);
  EXPECT_NE(text.find("--shard \"${SLURM_ARRAY_TASK_ID}/4\""), std::string::npos);
  EXPECT_NE(text.find("#SBATCH --time=01:00:00"), std::string::npos);
  o.capture_cache = "/cache";
  const std::string with_args =
      ReadFileBytes(EmitSlurm(dir / "study.json", o, 2, "", {"--seeds", "1,2"}));
  EXPECT_NE(with_args.find("'--seeds' '1,2' '--capture-cache' '/cache'"), std::string::npos)
      << with_args;
}

TEST(Sweep, CsvCellsQuoteOnlyWhatNeedsIt) {
  EXPECT_EQ(CsvCell(Json("plain")), "plain");
  EXPECT_EQ(CsvCell(Json(1.5)), "1.5");
  EXPECT_EQ(CsvCell(Json(nullptr)), "");
  EXPECT_EQ(CsvCell(Json("a,b")), "\"a,b\"");
  EXPECT_EQ(CsvCell(Json("say \"hi\"")), "\"say \"\"hi\"\"\"");
  EXPECT_EQ(CsvCell(Json::array({1, 2})), "\"[1,2]\"");
}

// A stand-in for `hairlab sweep-worker`: a script that answers each request
// with an exit code, or dies on a request naming "crash".
fs::path FakeWorker(const fs::path& dir) {
  const fs::path script = dir / "fake_hairlab";
  AtomicWriteFile(script, R"(#!/bin/sh
[ "$1" = sweep-worker ] || exit 9
while read -r line; do
  case "$line" in
    *crash*) kill -SEGV $$ ;;
    *fail*) echo "the command failed" >&2; echo '{"code": 1, "wall_seconds": 0, "cpu_seconds": 0}' ;;
    *) echo '{"code": 0, "wall_seconds": 0.1, "cpu_seconds": 0.25}' ;;
  esac
done
)");
  fs::permissions(script, fs::perms::owner_exec, fs::perm_options::add);
  return script;
}

TEST(PointWorker, AnswersEachCommandAndReportsItsDeath) {
  testing::ScratchDir dir;
  PointWorker worker(FakeWorker(dir.path()));
  ProcessTimes times;
  EXPECT_EQ(worker.Run({"reconstruct", "--capture", "x"}, dir / "log.txt", &times), 0);
  EXPECT_DOUBLE_EQ(times.cpu_seconds, 0.25);
  EXPECT_EQ(worker.Run({"evaluate", "fail"}, dir / "log.txt"), 1);
  EXPECT_TRUE(worker.alive());
  EXPECT_EQ(worker.Run({"evaluate", "crash"}, dir / "log.txt"), -SIGSEGV);
  EXPECT_FALSE(worker.alive());
  EXPECT_ERROR_HAS(worker.Run({"evaluate"}, dir / "log.txt"), "the point worker has exited");
}

}  // namespace
}  // namespace hairlab
