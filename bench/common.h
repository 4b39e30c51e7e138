// What the benchmarks share: the environment variables that point them at a
// capture (HAIRLAB_EVAL_CAPTURE, HAIRLAB_EVAL_RECON) and set their thread
// count (HAIRLAB_BENCH_THREADS), and a scratch folder for the files they write.
#pragma once

#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "core/parallel.h"

namespace hairlab {

// The variable's value, or null when it is unset or empty.
inline const char* EnvOrNull(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? v : nullptr;
}

// HAIRLAB_BENCH_THREADS, else all cores.
inline void SetBenchThreads() {
  const char* t = EnvOrNull("HAIRLAB_BENCH_THREADS");
  SetThreadCount(t != nullptr ? std::atoi(t) : 0);
}

// HAIRLAB_EVAL_CAPTURE and HAIRLAB_EVAL_RECON; false (the benchmark skipped
// with a message naming them) when either is unset.
inline bool CaptureAndRecon(benchmark::State& state, const char** capture, const char** recon) {
  *capture = EnvOrNull("HAIRLAB_EVAL_CAPTURE");
  *recon = EnvOrNull("HAIRLAB_EVAL_RECON");
  if (*capture != nullptr && *recon != nullptr) return true;
  state.SkipWithError("set HAIRLAB_EVAL_CAPTURE and HAIRLAB_EVAL_RECON (a reconstruction of it)");
  return false;
}

// A folder of this process's own under the temporary directory, removed at exit.
inline const std::filesystem::path& BenchScratchDir() {
  static const struct Scratch {
    std::filesystem::path path;
    Scratch()
        : path(std::filesystem::temp_directory_path() /
               ("hairlab-bench-" + std::to_string(::getpid()))) {
      std::filesystem::create_directories(path);
    }
    ~Scratch() {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  } scratch;
  return scratch.path;
}

}  // namespace hairlab
