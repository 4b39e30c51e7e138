#include "eval/sweep.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "core/error.h"
#include "core/fs.h"
#include "core/log.h"
#include "core/progress.h"
#include "eval/difficulty.h"

extern char** environ;

namespace fs = std::filesystem;

namespace hairlab {
namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// An exclusive advisory lock on a file, released on destruction.
class FileLock {
 public:
  explicit FileLock(const fs::path& path) {
    if (path.has_parent_path()) fs::create_directories(path.parent_path());
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) Fail(path.string(), ": cannot open for locking: ", std::strerror(errno));
    while (::flock(fd_, LOCK_EX) != 0) {
      if (errno != EINTR) Fail(path.string(), ": cannot lock: ", std::strerror(errno));
    }
  }
  ~FileLock() {
    if (fd_ >= 0) {
      ::flock(fd_, LOCK_UN);
      ::close(fd_);
    }
  }
  int fd() const { return fd_; }

 private:
  int fd_ = -1;
};

void FlattenInto(const Json& j, const std::string& prefix, Json* out) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it)
      FlattenInto(it.value(), prefix.empty() ? it.key() : prefix + "." + it.key(), out);
  } else {
    (*out)[prefix] = j;
  }
}

std::string TailOfFile(const fs::path& path, size_t bytes) {
  std::error_code ec;
  if (!fs::exists(path, ec)) return "";
  std::string text = ReadFileBytes(path);
  if (text.size() > bytes) text = text.substr(text.size() - bytes);
  // Last non-empty line: the command's error message.
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  const size_t nl = text.rfind('\n');
  return nl == std::string::npos ? text : text.substr(nl + 1);
}

ProcessTimes RunOrFail(const std::vector<std::string>& argv, const fs::path& log,
                       const std::string& what) {
  ProcessTimes times;
  const int code = RunProcess(argv, log, &times);
  if (code != 0) {
    const std::string last = TailOfFile(log, 4000);
    Fail(what, code < 0 ? StrCat(" killed by signal ", -code) : StrCat(" exited with ", code),
         last.empty() ? "" : ": " + last);
  }
  return times;
}

fs::path CaptureRoot(const SweepOptions& options) {
  return options.capture_cache.empty() ? options.out_dir / "captures" : options.capture_cache;
}

// True when every value `part` sets equals the one in `whole` (objects by key,
// arrays element by element, numbers to 1e-9 relative).
bool SubsetMatches(const Json& part, const Json& whole) {
  if (part.is_object()) {
    if (!whole.is_object()) return false;
    for (auto it = part.begin(); it != part.end(); ++it)
      if (!whole.contains(it.key()) || !SubsetMatches(it.value(), whole[it.key()])) return false;
    return true;
  }
  if (part.is_array()) {
    if (!whole.is_array() || whole.size() != part.size()) return false;
    for (size_t i = 0; i < part.size(); ++i)
      if (!SubsetMatches(part[i], whole[i])) return false;
    return true;
  }
  if (part.is_number() && whole.is_number()) {
    const double a = part.get<double>(), b = whole.get<double>();
    return std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(a));
  }
  return part == whole;
}

}  // namespace

void SweepOptions::Check() const {
  if (out_dir.empty()) Fail("--out is required");
  if (jobs < 1 || jobs > 256) Fail("--jobs must be in [1, 256], got ", jobs);
  if (shard_count < 1 || shard_index < 0 || shard_index >= shard_count)
    Fail("--shard must be I/N with 0 <= I < N, got ", shard_index, "/", shard_count);
  if (threads_per_point < 0) Fail("threads per point must be >= 0, got ", threads_per_point);
}

std::string SweepSummary::BriefReport() const {
  std::ostringstream os;
  os << "sweep: " << total_points << " points, " << ran << " run (" << failed << " failed), "
     << skipped << " already done, " << captures_simulated << " captures simulated";
  if (captures_failed > 0) os << " (" << captures_failed << " failed)";
  os << ", " << seconds << " s";
  if (ran > 0 && seconds > 0) {
    os << ", " << 60.0 * ran / seconds << " points/min (simulation included), commands "
       << command_seconds / ran << " s wall / " << command_cpu_seconds / ran
       << " s CPU per point, engine overhead " << engine_seconds_per_point << " s/point";
  }
  return os.str();
}

int RunProcess(const std::vector<std::string>& argv, const fs::path& log, ProcessTimes* times) {
  const double start = Now();
  HAIRLAB_CHECK(!argv.empty(), "RunProcess: empty command");
  if (log.has_parent_path()) fs::create_directories(log.parent_path());
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0].c_str(), &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) Fail(argv[0], ": cannot start: ", std::strerror(rc));
  int status = 0;
  struct rusage usage {};
  while (::wait4(pid, &status, 0, &usage) < 0) {
    if (errno != EINTR) Fail(argv[0], ": waitpid failed: ", std::strerror(errno));
  }
  if (times != nullptr) {
    times->wall_seconds = Now() - start;
    times->cpu_seconds = usage.ru_utime.tv_sec + 1e-6 * usage.ru_utime.tv_usec +
                         usage.ru_stime.tv_sec + 1e-6 * usage.ru_stime.tv_usec;
  }
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return -WTERMSIG(status);
  return -1;
}

Json FlattenJson(const Json& nested) {
  Json out = Json::object();
  FlattenInto(nested, "", &out);
  return out;
}

fs::path RowsPath(const SweepOptions& options) {
  if (options.shard_count == 1) return options.out_dir / "rows.jsonl";
  return options.out_dir / "shards" /
         StrCat("rows-", options.shard_index, "-of-", options.shard_count, ".jsonl");
}

std::vector<Json> ReadRows(const fs::path& rows_jsonl) {
  std::vector<Json> rows;
  std::error_code ec;
  if (!fs::exists(rows_jsonl, ec)) return rows;
  const std::string text = ReadFileBytes(rows_jsonl);
  size_t start = 0;
  int64_t line_no = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    const bool complete = end != std::string::npos;
    if (!complete) end = text.size();
    ++line_no;
    const std::string line = text.substr(start, end - start);
    start = end + 1;
    if (line.empty()) continue;
    try {
      Json row = Json::parse(line);
      if (!complete || !row.is_object() || !row.contains("config_hash"))
        throw std::runtime_error("torn");
      rows.push_back(std::move(row));
    } catch (const std::exception&) {
      LogWarning(rows_jsonl.string(), ":", line_no,
                 ": skipping an incomplete row (a sweep was killed mid-write)");
    }
  }
  return rows;
}

void AppendRow(const fs::path& rows_jsonl, const Json& row) {
  std::string line = row.dump() + "\n";
  FileLock lock(rows_jsonl.string() + ".lock");
  // Read-write: the torn-line check below reads the last byte.
  const int fd = ::open(rows_jsonl.c_str(), O_RDWR | O_APPEND | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) Fail(rows_jsonl.string(), ": cannot open for appending: ", std::strerror(errno));
  struct stat st;
  if (::fstat(fd, &st) == 0 && st.st_size > 0) {
    // A torn last line from a killed writer: start ours on a fresh line.
    char last = '\n';
    if (::pread(fd, &last, 1, st.st_size - 1) == 1 && last != '\n') line = "\n" + line;
  }
  size_t done = 0;
  while (done < line.size()) {
    const ssize_t n = ::write(fd, line.data() + done, line.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      ::close(fd);
      Fail(rows_jsonl.string(), ": write failed: ", std::strerror(errno));
    }
    done += static_cast<size_t>(n);
  }
  ::fsync(fd);
  ::close(fd);
}

std::string CsvCell(const Json& v) {
  if (v.is_null()) return "";
  std::string s = v.is_string() ? v.get<std::string>() : v.dump();
  if (s.find_first_of(",\"\n") != std::string::npos) {
    std::string q = "\"";
    for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
  }
  return s;
}

void WriteRowsCsv(const fs::path& csv, const std::vector<Json>& rows) {
  const std::vector<std::string> fixed = {"config_hash", "status", "error",
                                          "scene",       "seed",   "seconds"};
  std::vector<std::string> option_cols, metric_cols;
  std::vector<Json> flat;
  for (const auto& row : rows) {
    Json f = Json::object();
    for (auto it = row.begin(); it != row.end(); ++it) {
      if (it.key() == "options" || it.key() == "scene_options") {
        const std::string prefix = it.key() == "options" ? "option:" : "scene_option:";
        for (auto o = it.value().begin(); o != it.value().end(); ++o)
          f[prefix + o.key()] = o.value();
      } else if (it.key() == "timings") {
        for (auto o = it.value().begin(); o != it.value().end(); ++o)
          f["timing:" + o.key()] = o.value();
      } else {
        f[it.key()] = it.value();
      }
    }
    for (auto it = f.begin(); it != f.end(); ++it) {
      const std::string& k = it.key();
      if (std::find(fixed.begin(), fixed.end(), k) != fixed.end()) continue;
      auto& cols = (k.rfind("option:", 0) == 0 || k.rfind("scene_option:", 0) == 0) ? option_cols
                                                                                    : metric_cols;
      if (std::find(cols.begin(), cols.end(), k) == cols.end()) cols.push_back(k);
    }
    flat.push_back(std::move(f));
  }
  std::sort(metric_cols.begin(), metric_cols.end());
  std::vector<std::string> cols = fixed;
  cols.insert(cols.end(), option_cols.begin(), option_cols.end());
  cols.insert(cols.end(), metric_cols.begin(), metric_cols.end());
  std::string out;
  for (size_t c = 0; c < cols.size(); ++c) out += (c ? "," : "") + CsvCell(Json(cols[c]));
  out += "\n";
  for (const auto& f : flat) {
    for (size_t c = 0; c < cols.size(); ++c) {
      if (c) out += ",";
      auto it = f.find(cols[c]);
      if (it != f.end()) out += CsvCell(*it);
    }
    out += "\n";
  }
  AtomicWriteFile(csv, out);
}

fs::path FindReusableCapture(const SweepPoint& point, const fs::path& reuse_dir) {
  std::error_code ec;
  if (reuse_dir.empty() || !point.scene_options.empty()) return {};
  const fs::path dir = reuse_dir / point.scene.stem();
  if (!fs::exists(dir / "capture.json", ec) || !fs::is_directory(dir / "truth", ec)) return {};
  const Json capture = ReadJsonFile(dir / "capture.json");
  if (!capture.contains("source") || !capture["source"].is_object()) return {};
  const Json& source = capture["source"];
  if (!source.contains("seed") || source["seed"] != point.seed || !source.contains("scene_options"))
    return {};
  Json scene = ReadJsonFile(point.scene);
  if (scene.is_object()) scene.erase("seed");
  if (!SubsetMatches(scene, source["scene_options"])) {
    LogWarning((dir / "capture.json").string(), ": its scene options differ from ",
               point.scene.string(), "; simulating instead of reusing it");
    return {};
  }
  return fs::absolute(dir);
}

PointWorker::PointWorker(const fs::path& hairlab_binary) {
  int sv[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0)
    Fail("sweep: cannot make a socket for a point worker: ", std::strerror(errno));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  // Requests on its standard input, answers on its standard output.
  posix_spawn_file_actions_adddup2(&actions, sv[1], STDIN_FILENO);
  posix_spawn_file_actions_adddup2(&actions, sv[1], STDOUT_FILENO);
  const std::string binary = hairlab_binary.string();
  std::vector<char*> args = {const_cast<char*>(binary.c_str()), const_cast<char*>("sweep-worker"),
                             nullptr};
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, binary.c_str(), &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(sv[1]);
  if (rc != 0) {
    ::close(sv[0]);
    Fail(binary, ": cannot start a point worker: ", std::strerror(rc));
  }
  pid_ = pid;
  fd_ = sv[0];
}

PointWorker::~PointWorker() {
  if (fd_ >= 0) {
    ::shutdown(fd_, SHUT_WR);  // end of its input: it exits
    ::close(fd_);
    fd_ = -1;
  }
  if (pid_ > 0) {
    int status = 0;
    while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
  }
}

int PointWorker::Died() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  int status = 0;
  while (::waitpid(pid_, &status, 0) < 0) {
    if (errno != EINTR) return -1;
  }
  pid_ = -1;
  if (WIFSIGNALED(status)) return -WTERMSIG(status);
  if (WIFEXITED(status) && WEXITSTATUS(status) != 0) return WEXITSTATUS(status);
  return -1;
}

int PointWorker::Run(const std::vector<std::string>& args, const fs::path& log,
                     ProcessTimes* times) {
  HAIRLAB_CHECK(alive(), "sweep: the point worker has exited");
  const double start = Now();
  Json request = Json::object();
  request["argv"] = args;
  request["log"] = fs::absolute(log).string();
  const std::string line = request.dump() + "\n";
  for (size_t done = 0; done < line.size();) {
    const ssize_t n = ::send(fd_, line.data() + done, line.size() - done, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return Died();
    done += static_cast<size_t>(n);
  }
  std::string answer;
  char buf[4096];
  while (answer.empty() || answer.back() != '\n') {
    const ssize_t n = ::read(fd_, buf, sizeof(buf));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return Died();  // it crashed (or was killed) while running the command
    answer.append(buf, static_cast<size_t>(n));
  }
  const Json a = ParseJson(answer, "sweep: a point worker's answer");
  HAIRLAB_CHECK(a.is_object() && a.contains("code") && a["code"].is_number_integer(),
                "sweep: a point worker answered ", answer);
  if (times != nullptr) {
    times->wall_seconds = Now() - start;
    times->cpu_seconds = a.value("cpu_seconds", 0.0);
  }
  return a["code"].get<int>();
}

struct ProcessPointRunner::Impl {
  std::mutex mutex;
  std::vector<std::unique_ptr<PointWorker>> idle;  // workers between points
  // Per capture folder: its truth's difficulty (eval/difficulty.h), computed once.
  std::map<std::string, std::vector<SensorIncoherence>> incoherence;
};

ProcessPointRunner::ProcessPointRunner() : impl_(std::make_unique<Impl>()) {}
ProcessPointRunner::~ProcessPointRunner() = default;

fs::path ProcessPointRunner::EnsureCapture(const SweepPoint& point, const Study&,
                                           const SweepOptions& options) {
  const fs::path reused = FindReusableCapture(point, options.reuse_captures);
  if (!reused.empty()) return reused;
  const fs::path dir = CaptureRoot(options) / point.capture_key;
  // A lock per capture: shards on other processes (or nodes) wait rather than
  // simulate the same capture twice or replace it under a reader.
  FileLock lock(dir.string() + ".lock");
  std::error_code ec;
  if (fs::exists(dir / "capture.json", ec)) return dir;
  std::vector<std::string> argv = {options.hairlab_binary.string(),
                                   "simulate",
                                   "--scene",
                                   point.scene.string(),
                                   "--out",
                                   dir.string(),
                                   "--seed",
                                   std::to_string(point.seed),
                                   "--quiet"};
  if (options.threads_per_point > 0) {
    argv.push_back("--threads");
    argv.push_back(std::to_string(options.threads_per_point));
  }
  for (const auto& s : point.SceneSets()) {
    argv.push_back("--set");
    argv.push_back(s);
  }
  const fs::path log = CaptureRoot(options) / (point.capture_key + ".log");
  RunOrFail(argv, log, "hairlab simulate");
  return dir;
}

Json ProcessPointRunner::RunPoint(const SweepPoint& point, const Study& study,
                                  const fs::path& capture, const fs::path& point_dir,
                                  const SweepOptions& options) {
  const fs::path recon = point_dir / "recon";
  const fs::path log = point_dir / "log.txt";
  const std::string threads = std::to_string(std::max(1, options.threads_per_point));
  std::vector<std::string> argv = {options.hairlab_binary.string(),
                                   "reconstruct",
                                   "--capture",
                                   capture.string(),
                                   "--out",
                                   recon.string(),
                                   "--until",
                                   study.until,
                                   "--no-figures",
                                   "--quiet",
                                   "--threads",
                                   threads};
  for (const auto& config : point.ConfigFiles(study)) {
    argv.push_back("--config");
    argv.push_back(config.string());
  }
  // The point's folder is scored and deleted: write only what evaluate reads.
  if (!options.keep_outputs) argv.push_back("--metrics-only");
  for (const auto& s : point.ReconSets(study)) {
    argv.push_back("--set");
    argv.push_back(s);
  }
  // A worker of this runner's own for the whole point (both commands), or a
  // process per command.
  std::unique_ptr<PointWorker> worker;
  if (options.point_workers) {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    if (!impl_->idle.empty()) {
      worker = std::move(impl_->idle.back());
      impl_->idle.pop_back();
    }
  }
  if (options.point_workers && !worker) worker = std::make_unique<PointWorker>(options.hairlab_binary);
  auto run = [&](const std::vector<std::string>& command, const std::string& what) {
    if (!worker) return RunOrFail(command, log, what);
    ProcessTimes times;
    const int code =
        worker->Run(std::vector<std::string>(command.begin() + 1, command.end()), log, &times);
    if (code != 0) {
      const std::string last = TailOfFile(log, 4000);
      Fail(what, code < 0 ? StrCat(" killed by signal ", -code) : StrCat(" exited with ", code),
           last.empty() ? "" : ": " + last);
    }
    return times;
  };
  // The worker goes back to the pool when the point is done (failed or not)
  // unless it died.
  struct ReturnWorker {
    Impl* impl;
    std::unique_ptr<PointWorker>* worker;
    ~ReturnWorker() {
      if (!*worker || !(*worker)->alive()) return;
      std::lock_guard<std::mutex> lock(impl->mutex);
      impl->idle.push_back(std::move(*worker));
    }
  } return_worker{impl_.get(), &worker};

  Json timings = Json::object();
  const ProcessTimes recon_times = run(argv, "hairlab reconstruct");
  timings["reconstruct_s"] = recon_times.wall_seconds;
  timings["reconstruct_cpu_s"] = recon_times.cpu_seconds;

  const fs::path eval_json = point_dir / "evaluation.json";
  std::vector<std::string> eval_argv = {options.hairlab_binary.string(),
                                        "evaluate",
                                        "--truth",
                                        capture.string(),
                                        "--recon",
                                        recon.string(),
                                        "--json",
                                        eval_json.string(),
                                        "--threads",
                                        threads,
                                        "--quiet"};
  for (const auto& s : study.evaluate_sets) {
    eval_argv.push_back("--set");
    eval_argv.push_back(s);
  }
  const ProcessTimes eval_times = run(eval_argv, "hairlab evaluate");
  timings["evaluate_s"] = eval_times.wall_seconds;
  timings["evaluate_cpu_s"] = eval_times.cpu_seconds;

  std::error_code ec;
  if (fs::exists(recon / "summary.json", ec)) {
    const Json summary = ReadJsonFile(recon / "summary.json");
    if (summary.contains("compute_seconds"))
      timings["compute_seconds"] = summary["compute_seconds"];
  }
  Json result;
  result["metrics"] = FlattenJson(ReadJsonFile(eval_json));
  // How hard the capture is (eval/difficulty.h), beside the scores it explains.
  std::vector<SensorIncoherence> incoherence;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    auto it = impl_->incoherence.find(capture.string());
    if (it != impl_->incoherence.end()) incoherence = it->second;
  }
  if (incoherence.empty()) {
    incoherence = CaptureIncoherence(capture);
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->incoherence[capture.string()] = incoherence;
  }
  for (const SensorIncoherence& inc : incoherence) {
    const std::string key = "difficulty." + inc.sensor;
    result["metrics"][key + ".truth_incoherence_deg"] =
        inc.incoherence.median_deg ? Json(*inc.incoherence.median_deg) : Json(nullptr);
    result["metrics"][key + ".truth_hair_pixels"] = inc.incoherence.hair_pixels;
  }
  result["timings"] = timings;
  if (!options.keep_outputs) fs::remove_all(recon, ec);
  return result;
}

SweepSummary RunSweep(const Study& study, const SweepOptions& options, PointRunner* runner) {
  options.Check();
  const double start = Now();
  fs::create_directories(options.out_dir);
  const fs::path rows_path = RowsPath(options);
  fs::create_directories(rows_path.parent_path());

  const std::vector<SweepPoint> all = ExpandStudy(study);
  // What summaries need to know of the study (its design and centre).
  AtomicWriteFile(options.out_dir / "study.json", study.Describe().dump(2) + "\n");
  std::set<std::string> done;
  for (const auto& row : ReadRows(rows_path)) {
    if (options.retry_failed && row.value("status", "") != "ok") continue;
    done.insert(row["config_hash"].get<std::string>());
  }

  SweepSummary summary;
  std::vector<const SweepPoint*> todo;
  for (const auto& p : all) {
    if (p.index % options.shard_count != options.shard_index) continue;
    ++summary.total_points;
    if (done.count(p.config_hash)) {
      ++summary.skipped;
    } else {
      todo.push_back(&p);
    }
  }
  LogInfo("sweep ", study.name, ": ", summary.total_points, " points in this shard, ",
          summary.skipped, " already done, ", todo.size(), " to run with ", options.jobs, " jobs");

  const double setup_seconds = Now() - start;  // expanding the study, reading the rows
  // Captures first, each once; a failed simulation fails its points.
  std::map<std::string, const SweepPoint*> captures;
  for (const auto* p : todo) captures.emplace(p->capture_key, p);
  std::map<std::string, fs::path> capture_dirs;
  std::map<std::string, std::string> capture_errors;
  std::mutex mutex;
  std::atomic<int64_t> simulated{0};
  {
    std::vector<const SweepPoint*> list;
    for (const auto& [key, p] : captures) list.push_back(p);
    std::atomic<size_t> next{0};
    Progress progress("simulate", static_cast<int64_t>(list.size()));
    auto worker = [&] {
      for (size_t i; (i = next++) < list.size();) {
        const SweepPoint* p = list[i];
        try {
          const bool existed = fs::exists(CaptureRoot(options) / p->capture_key / "capture.json") ||
                               !FindReusableCapture(*p, options.reuse_captures).empty();
          const fs::path dir = runner->EnsureCapture(*p, study, options);
          if (!existed) ++simulated;
          std::lock_guard<std::mutex> lock(mutex);
          capture_dirs[p->capture_key] = dir;
        } catch (const std::exception& e) {
          std::lock_guard<std::mutex> lock(mutex);
          capture_errors[p->capture_key] = e.what();
        }
        progress.Add();
      }
    };
    std::vector<std::thread> threads;
    for (int j = 0; j < std::min<int>(options.jobs, std::max<size_t>(1, list.size())); ++j)
      threads.emplace_back(worker);
    for (auto& t : threads) t.join();
  }
  summary.captures_simulated = simulated;
  summary.captures_failed = static_cast<int64_t>(capture_errors.size());
  for (const auto& [key, error] : capture_errors) LogWarning("capture ", key, ": ", error);
  if (options.captures_only) {
    summary.seconds = Now() - start;
    return summary;
  }

  std::atomic<size_t> next{0};
  std::atomic<int64_t> ran{0}, failed{0};
  double point_seconds = 0, command_seconds = 0, command_cpu_seconds = 0, engine_seconds = 0;
  Progress progress("sweep", static_cast<int64_t>(todo.size()));
  auto worker = [&] {
    for (size_t i; (i = next++) < todo.size();) {
      const SweepPoint& p = *todo[i];
      Json row;
      row["config_hash"] = p.config_hash;
      row["status"] = "ok";
      row["error"] = nullptr;
      row["scene"] = p.scene.filename().string();
      if (!p.split.empty()) row["split"] = p.split;
      row["seed"] = p.seed;
      row["options"] = p.options;
      row["scene_options"] = p.scene_options;
      const double t0 = Now();
      try {
        std::string capture_error;
        fs::path capture;
        {
          std::lock_guard<std::mutex> lock(mutex);
          auto e = capture_errors.find(p.capture_key);
          if (e != capture_errors.end()) capture_error = e->second;
          auto d = capture_dirs.find(p.capture_key);
          if (d != capture_dirs.end()) capture = d->second;
        }
        if (!capture_error.empty()) Fail("capture: ", capture_error);
        const fs::path point_dir = options.out_dir / "points" / p.config_hash;
        std::error_code ec;
        fs::remove_all(point_dir, ec);  // a point killed earlier starts clean
        fs::create_directories(point_dir);
        Json result = runner->RunPoint(p, study, capture, point_dir, options);
        row["timings"] = result.value("timings", Json::object());
        for (auto it = result["metrics"].begin(); it != result["metrics"].end(); ++it)
          row[it.key()] = it.value();
      } catch (const std::exception& e) {
        row["status"] = "failed";
        row["error"] = e.what();
        ++failed;
      }
      const double seconds = Now() - t0;
      row["seconds"] = seconds;
      double commands = 0, cpu = 0;
      if (row.contains("timings")) {
        const Json& t = row["timings"];
        commands = t.value("reconstruct_s", 0.0) + t.value("evaluate_s", 0.0);
        cpu = t.value("reconstruct_cpu_s", 0.0) + t.value("evaluate_cpu_s", 0.0);
        // Everything but the commands: the engine's own time for this point
        // (the row's append, after this, is timed into the summary only).
        row["timings"]["engine_s"] = std::max(0.0, seconds - commands);
      }
      const double t_append = Now();
      AppendRow(rows_path, row);
      const double append = Now() - t_append;
      ++ran;
      {
        std::lock_guard<std::mutex> lock(mutex);
        point_seconds += seconds;
        command_seconds += commands;
        command_cpu_seconds += cpu;
        engine_seconds += std::max(0.0, seconds - commands) + append;
      }
      progress.Add();
    }
  };
  std::vector<std::thread> threads;
  for (int j = 0; j < std::min<int>(options.jobs, std::max<size_t>(1, todo.size())); ++j)
    threads.emplace_back(worker);
  for (auto& t : threads) t.join();
  progress.Finish();

  const double t_csv = Now();
  WriteRowsCsv(rows_path.parent_path() / (rows_path.stem().string() + ".csv"), ReadRows(rows_path));
  const double csv_seconds = Now() - t_csv;
  summary.ran = ran;
  summary.failed = failed;
  summary.seconds = Now() - start;
  summary.point_seconds = point_seconds / std::max(1, options.jobs);
  summary.command_seconds = command_seconds;
  summary.command_cpu_seconds = command_cpu_seconds;
  if (ran > 0) {
    summary.engine_seconds_per_point = (engine_seconds + setup_seconds + csv_seconds) / ran;
  }
  return summary;
}

int64_t MergeSweep(const fs::path& dir) {
  std::vector<fs::path> files;
  std::error_code ec;
  if (fs::exists(dir / "rows.jsonl", ec)) files.push_back(dir / "rows.jsonl");
  if (fs::is_directory(dir / "shards", ec)) {
    std::vector<fs::path> shards;
    for (const auto& e : fs::directory_iterator(dir / "shards"))
      if (e.path().extension() == ".jsonl") shards.push_back(e.path());
    std::sort(shards.begin(), shards.end());
    files.insert(files.end(), shards.begin(), shards.end());
  }
  if (files.empty()) Fail(dir.string(), ": no rows.jsonl and no shards/*.jsonl to merge");
  std::map<std::string, Json> by_hash;
  std::vector<std::string> order;
  for (const auto& f : files) {
    for (auto& row : ReadRows(f)) {
      const std::string h = row["config_hash"].get<std::string>();
      auto it = by_hash.find(h);
      if (it == by_hash.end()) {
        order.push_back(h);
        by_hash.emplace(h, std::move(row));
      } else if (it->second.value("status", "") != "ok" && row.value("status", "") == "ok") {
        it->second = std::move(row);
      }
    }
  }
  std::vector<Json> rows;
  std::string text;
  for (const auto& h : order) {
    text += by_hash[h].dump() + "\n";
    rows.push_back(by_hash[h]);
  }
  AtomicWriteFile(dir / "rows.jsonl", text);
  WriteRowsCsv(dir / "rows.csv", rows);
  return static_cast<int64_t>(rows.size());
}

namespace {
std::string ShellQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}
}  // namespace

fs::path EmitSlurm(const fs::path& study_file, const SweepOptions& options, int shards,
                   const std::string& extra_sbatch, const std::vector<std::string>& extra_args) {
  HAIRLAB_CHECK(shards >= 1 && shards <= 100000,
                "--emit-slurm shard count must be in [1, 100000], got ", shards);
  const fs::path out = fs::absolute(options.out_dir);
  const fs::path script = out / "slurm" / "sweep.sbatch";
  std::ostringstream s;
  s << "#!/bin/bash\n"
    << "# Written by `hairlab sweep --emit-slurm`: one array task per shard.\n"
    << "#SBATCH --job-name=hairlab-sweep\n"
    << "#SBATCH --array=0-" << shards - 1 << "\n"
    << "#SBATCH --output=" << (out / "slurm" / "task-%a.log").string() << "\n";
  if (!extra_sbatch.empty()) s << "#SBATCH " << extra_sbatch << "\n";
  std::vector<std::string> args = extra_args;
  if (!options.capture_cache.empty()) {
    args.push_back("--capture-cache");
    args.push_back(fs::absolute(options.capture_cache).string());
  }
  if (!options.reuse_captures.empty()) {
    args.push_back("--reuse-captures");
    args.push_back(fs::absolute(options.reuse_captures).string());
  }
  if (options.threads_per_point > 0) {
    args.push_back("--threads-per-point");
    args.push_back(std::to_string(options.threads_per_point));
  }
  if (!options.point_workers) args.push_back("--process-per-command");
  s << "set -euo pipefail\n"
    << "exec " << ShellQuote(fs::absolute(options.hairlab_binary).string()) << " sweep --study "
    << ShellQuote(fs::absolute(study_file).string()) << " --out " << ShellQuote(out.string())
    << " --shard "
    << "\"${SLURM_ARRAY_TASK_ID}/" << shards << "\" --jobs " << options.jobs;
  for (const auto& a : args) s << " " << ShellQuote(a);
  s << " --quiet\n";
  AtomicWriteFile(script, s.str());
  fs::permissions(script, fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
  return script;
}

}  // namespace hairlab
