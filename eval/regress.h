// Regression baselines: stored metrics of a small hardware-free
// capture, with tolerances, and the comparison that `hairlab regress` prints.
//
// A baseline file (results/baselines/*.json):
//   {"format": "hairlab.baseline", "version": 1,
//    "scene": "../../scenes/regress_small.json",   relative to the baseline file
//    "seed": 7,
//    "set": ["orientation.continuous=true"],       optional reconstruct --set
//    "until": "3d",                                optional
//    "metrics": {"strands.f1.2mm_20deg": {"value": 0.41, "tolerance": 0.03}, ...}}
//
// Running a baseline is a one-point sweep (eval/sweep.h): the same simulate ->
// reconstruct -> evaluate processes, the same row. A metric has moved when
// |new - old| > tolerance, or when one of the two is null and the other not.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/json_io.h"
#include "eval/study.h"

namespace hairlab {

struct BaselineMetric {
  std::string key;  // flattened evaluation key
  Json value;       // number or null
  double tolerance = 0;
};

struct Baseline {
  std::filesystem::path file;
  Study study;  // one scene, one seed
  std::vector<BaselineMetric> metrics;
};

Baseline ReadBaseline(const std::filesystem::path& file);
// Writes `baseline` with the values of `row` (tolerances kept).
void UpdateBaseline(const Baseline& baseline, const Json& row);

struct RegressionLine {
  std::string key;
  Json old_value, new_value;
  double tolerance = 0;
  bool moved = false;
};

std::vector<RegressionLine> CompareToBaseline(const Baseline& baseline, const Json& row);
// A table: key, old, new, delta, tolerance, "ok" or "MOVED".
std::string FormatRegression(const std::vector<RegressionLine>& lines);

}  // namespace hairlab
