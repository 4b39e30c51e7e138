// A progress bar on stderr for long work, with rate and time left. Quiet when
// stderr is not a terminal (logs and CI stay clean) or when SetProgressEnabled(false).
// Add() is thread-safe and cheap; the bar redraws at most 10 times a second.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace hairlab {

void SetProgressEnabled(bool enabled);

class Progress {
 public:
  Progress(std::string label, int64_t total);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void Add(int64_t n = 1);
  void Finish();

 private:
  void Draw(bool final_line);

  std::string label_;
  int64_t total_;
  std::atomic<int64_t> done_{0};
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
  std::mutex mutex_;
  bool enabled_;
  bool finished_ = false;
};

}  // namespace hairlab
