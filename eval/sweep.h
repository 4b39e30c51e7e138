// The sweep engine: runs every point of a study through the `hairlab`
// subcommands (`hairlab simulate` a process per capture; a point's
// `reconstruct` and `evaluate` in its job's `hairlab sweep-worker`, or a
// process per command; a crash costs one point, and Slurm runs the very same
// thing), and appends one JSON row a point to DIR/rows.jsonl (plus
// DIR/rows.csv, rewritten from it).
//
// Guarantees:
// - Resumable: a re-run skips points whose config_hash already has a row.
// - Killed at any moment (SIGKILL included) it loses nothing and duplicates
//   nothing: a row is appended with one write() under an exclusive flock and
//   fsync'ed; a point without a row is simply run again; a torn last line (a
//   crash mid-write) is ignored by the reader and fenced off by the next
//   append; each point writes into its own folder, rebuilt from scratch.
// - A point that fails is recorded with status "failed" and its error; the
//   sweep goes on. Each (scene, seed, scene options) capture is simulated once
//   (under a file lock, so parallel shards do not race) and reused.
// - Shard I of N runs the points with index % N == I and writes
//   DIR/shards/rows-I-of-N.jsonl; MergeSweep() combines shards into DIR/rows.jsonl.
//
// Row: {"config_hash", "status", "error", "scene", "seed", "options" (dotted ->
// value), "scene_options", "seconds", "timings" (per command), and every key
// of the evaluation JSON flattened to dotted paths ("strands.f1.2mm_20deg")}.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "core/json_io.h"
#include "eval/study.h"

namespace hairlab {

struct SweepOptions {
  std::filesystem::path out_dir;
  int jobs = 1;         // points run at once
  int shard_index = 0;  // this process runs shard I of N
  int shard_count = 1;
  int threads_per_point = 0;             // 0: the machine's cores divided among the jobs
  bool retry_failed = false;             // re-run points recorded as failed
  bool keep_outputs = false;             // keep each point's reconstruction folder
  std::filesystem::path hairlab_binary;  // the executable the points run
  // Where simulated captures live, one folder per capture_key; empty: OUT/captures.
  // Studies sharing one cache simulate a (scene, seed, scene options) capture once.
  std::filesystem::path capture_cache;
  // A read-only folder of existing captures (e.g. shared captures simulated
  // beforehand): DIR/<scene file stem>/capture.json is used, instead of
  // simulating, for a point without scene options whose seed equals the
  // capture's source seed and whose scene file agrees with the capture's
  // recorded scene options (every key the scene file sets, "seed" aside).
  std::filesystem::path reuse_captures;
  // Simulate the captures this shard's points need, then stop without running
  // a point (pre-simulating on a cluster, or before timing the points alone).
  bool captures_only = false;
  // Each job runs its points' commands in one `hairlab sweep-worker` process
  // (experiments/cmd_sweep_worker.cc) that outlives its points, so that what
  // the points of a capture share (the evaluation's truth) is loaded once; a
  // worker that crashes fails its point and is replaced. False: a process per
  // command, as on a cluster node that runs one point.
  bool point_workers = true;

  void Check() const;
};

struct SweepSummary {
  int64_t total_points = 0;  // in this shard
  int64_t skipped = 0;       // already had a row
  int64_t ran = 0;
  int64_t failed = 0;
  int64_t captures_simulated = 0;
  int64_t captures_failed = 0;
  double seconds = 0;
  double point_seconds = 0;        // summed wall time of the points, divided by jobs
  double command_seconds = 0;      // summed wall time of the reconstruct/evaluate processes
  double command_cpu_seconds = 0;  // their summed CPU time (user + system, children included)
  // The engine's own time per point run: each point's wall time minus its
  // commands' wall time (folder set-up, process start, reading the evaluation,
  // appending the row), plus the sweep's set-up and final CSV divided among the
  // points. Simulation is not counted (captures are shared).
  double engine_seconds_per_point = 0;
  std::string BriefReport() const;
};

// How a point is run. The default runs hairlab subprocesses; tests and
// in-process drivers supply their own.
class PointRunner {
 public:
  virtual ~PointRunner() = default;
  // Makes sure the point's capture exists (simulating it if needed) and
  // returns its folder. Thread-safe; called once per distinct capture_key.
  virtual std::filesystem::path EnsureCapture(const SweepPoint& point, const Study& study,
                                              const SweepOptions& options) = 0;
  // Runs the point into `point_dir` and returns its row's metrics and timings
  // ({"metrics": {flattened}, "timings": {...}}); throws Error on failure.
  virtual Json RunPoint(const SweepPoint& point, const Study& study,
                        const std::filesystem::path& capture,
                        const std::filesystem::path& point_dir, const SweepOptions& options) = 0;
};

class PointWorker;

// Runs `hairlab simulate`, `hairlab reconstruct` and `hairlab evaluate`
// (the last two in a point worker, see SweepOptions::point_workers).
class ProcessPointRunner : public PointRunner {
 public:
  ProcessPointRunner();
  ~ProcessPointRunner() override;
  std::filesystem::path EnsureCapture(const SweepPoint& point, const Study& study,
                                      const SweepOptions& options) override;
  Json RunPoint(const SweepPoint& point, const Study& study, const std::filesystem::path& capture,
                const std::filesystem::path& point_dir, const SweepOptions& options) override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

SweepSummary RunSweep(const Study& study, const SweepOptions& options, PointRunner* runner);

// Rows files.
std::filesystem::path RowsPath(const SweepOptions& options);
// Parses every complete row; a torn or garbled line is skipped with a warning.
std::vector<Json> ReadRows(const std::filesystem::path& rows_jsonl);
// Appends one row durably (flock + single write + fsync).
void AppendRow(const std::filesystem::path& rows_jsonl, const Json& row);
// One CSV cell (RFC 4180): a string as is, any other value as its JSON, null
// empty; quoted (inner quotes doubled) when it holds a comma, quote or newline.
std::string CsvCell(const Json& value);
// Rewrites `csv` from rows: fixed columns first, then options, then metrics (sorted).
void WriteRowsCsv(const std::filesystem::path& csv, const std::vector<Json>& rows);
// Flattens nested objects into dotted keys ({"a": {"b": 1}} -> {"a.b": 1}).
Json FlattenJson(const Json& nested);

// Combines DIR/rows.jsonl and DIR/shards/*.jsonl into DIR/rows.jsonl and
// DIR/rows.csv, one row per config_hash ("ok" preferred over "failed").
int64_t MergeSweep(const std::filesystem::path& dir);

// Writes DIR/slurm/sweep.sbatch: a job array of `shards` tasks, each running
// this study's shard with `hairlab sweep --shard $SLURM_ARRAY_TASK_ID/N`.
// `extra_args` are appended to each task's `hairlab sweep` command line
// (e.g. {"--seeds", "1,2"}); the capture cache, reused captures and threads
// per point of `options` are passed on. Returns the script's path; `sbatch`
// it, then `hairlab sweep merge --out DIR`.
std::filesystem::path EmitSlurm(const std::filesystem::path& study_file,
                                const SweepOptions& options, int shards,
                                const std::string& extra_sbatch,
                                const std::vector<std::string>& extra_args = {});

// Wall and CPU seconds of a finished child process.
struct ProcessTimes {
  double wall_seconds = 0;
  double cpu_seconds = 0;  // user + system of the child and its waited-for children
};

// Runs argv (argv[0] a path), output appended to `log`; returns the exit code
// (-signal when killed by a signal).
int RunProcess(const std::vector<std::string>& argv, const std::filesystem::path& log,
               ProcessTimes* times = nullptr);

// A `hairlab sweep-worker` process (SweepOptions::point_workers): runs one
// command at a time as `hairlab ARGS...` would, inside the worker.
class PointWorker {
 public:
  explicit PointWorker(const std::filesystem::path& hairlab_binary);
  ~PointWorker();  // ends its input and waits for it
  PointWorker(const PointWorker&) = delete;
  PointWorker& operator=(const PointWorker&) = delete;
  // `args` after "hairlab"; output appended to `log`. Returns the exit code,
  // or -signal (or -1) when the worker died, after which alive() is false.
  int Run(const std::vector<std::string>& args, const std::filesystem::path& log,
          ProcessTimes* times = nullptr);
  bool alive() const { return fd_ >= 0; }

 private:
  int Died();  // reaps the process: -signal, or its exit code
  int pid_ = -1;
  int fd_ = -1;
};

// The capture folder under `reuse_dir` that a point may use instead of
// simulating (see SweepOptions::reuse_captures), or empty.
std::filesystem::path FindReusableCapture(const SweepPoint& point,
                                          const std::filesystem::path& reuse_dir);

}  // namespace hairlab
