// What every pipeline stage returns besides its result: its name, wall time
// and counts, and a one-line report (Ceres' Solver::Summary habit). A stage's
// own summary struct may add fields; this is the common part that summary.json,
// the CLI's timing table and sweeps read.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/json_io.h"

namespace hairlab {

struct StageSummary {
  std::string name;
  bool enabled = true;
  double seconds = 0.0;
  std::vector<std::pair<std::string, double>> counts;  // in insertion order

  void Count(const std::string& key, double value) { counts.emplace_back(key, value); }
  // "orientation: 0.132 s, pixels=812345, ..."
  std::string BriefReport() const;
  // {"enabled": true, "seconds": 0.132, "pixels": 812345, ...}
  Json ToJson() const;
};

// Measures wall time from construction to Stop() (or destruction) into summary->seconds.
class StageTimer {
 public:
  explicit StageTimer(StageSummary* summary)
      : summary_(summary), start_(std::chrono::steady_clock::now()) {}
  ~StageTimer() { Stop(); }
  void Stop() {
    if (summary_ == nullptr) return;
    summary_->seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    summary_ = nullptr;
  }

 private:
  StageSummary* summary_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace hairlab
