// `hairlab sweep-worker`: runs a sweep's commands one after another in one
// process (eval/sweep.h starts one per job and sends it each point's
// `reconstruct` and `evaluate`), so that what every point of a capture
// shares is loaded once: the evaluation's truth (eval/evaluate.h
// SetTruthCaching) is kept between points. A crash still costs one point:
// the sweep records it and starts a fresh worker.
//
// Protocol, one JSON object a line: the sweep writes {"argv": [the command's
// arguments after "hairlab"], "log": FILE} to the worker's standard input;
// the worker runs them exactly as `hairlab ARGV...` would (RunCommandLine),
// its standard output and error appended to FILE, and answers on its
// original standard output {"code": the exit code, "wall_seconds",
// "cpu_seconds" (user + system of the worker while it ran)}. It exits at the
// end of its input.
#include <fcntl.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/json_io.h"
#include "eval/evaluate.h"
#include "experiments/command.h"

namespace hairlab {
namespace {

double CpuSeconds() {
  struct rusage u {};
  ::getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + 1e-6 * u.ru_utime.tv_usec + u.ru_stime.tv_sec +
         1e-6 * u.ru_stime.tv_usec;
}

void WriteAll(int fd, const std::string& text) {
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) Fail("sweep-worker: cannot answer the sweep: ", std::strerror(errno));
    done += static_cast<size_t>(n);
  }
}

// One request: the command's output goes to its log, then the answer.
std::string Serve(const std::string& line) {
  const Json request = ParseJson(line, "sweep-worker request");
  HAIRLAB_CHECK(request.is_object() && request.contains("argv") && request["argv"].is_array() &&
                    request.contains("log") && request["log"].is_string(),
                "sweep-worker: a request is {\"argv\": [...], \"log\": FILE}, got ", line);
  std::vector<std::string> args = {"hairlab"};
  for (const Json& a : request["argv"]) {
    HAIRLAB_CHECK(a.is_string(), "sweep-worker: argv holds strings only, got ", a.dump());
    args.push_back(a.get<std::string>());
  }
  const std::string log = request["log"].get<std::string>();
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) Fail("sweep-worker: ", log, ": cannot open: ", std::strerror(errno));
  std::fflush(stdout);
  std::fflush(stderr);
  ::dup2(fd, STDOUT_FILENO);
  ::dup2(fd, STDERR_FILENO);
  ::close(fd);
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const auto start = std::chrono::steady_clock::now();
  const double cpu = CpuSeconds();
  const int code = RunCommandLine(static_cast<int>(args.size()), argv.data());
  std::fflush(stdout);
  std::fflush(stderr);
  Json answer = Json::object();
  answer["code"] = code;
  answer["wall_seconds"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  answer["cpu_seconds"] = CpuSeconds() - cpu;
  return answer.dump() + "\n";
}

void RunWorker() {
  // The answers' channel: standard output as it was, before the commands'
  // output is sent to their logs.
  const int answers = ::fcntl(STDOUT_FILENO, F_DUPFD_CLOEXEC, 3);
  if (answers < 0) Fail("sweep-worker: cannot keep its standard output: ", std::strerror(errno));
  SetTruthCaching(true);
  std::string line;
  while (std::getline(std::cin, line)) {
    if (line.empty()) continue;
    WriteAll(answers, Serve(line));
  }
  ::close(answers);
}

void SetupSweepWorker(CLI::App* app) {
  app->footer("Started by `hairlab sweep`; reads requests on standard input (see "
              "experiments/cmd_sweep_worker.cc).");
  app->callback([] { RunWorker(); });
}

}  // namespace

static CommandRegistrar sweep_worker_command(
    "sweep-worker", "run a sweep's point commands in one process (hairlab sweep starts it)",
    SetupSweepWorker);

}  // namespace hairlab
