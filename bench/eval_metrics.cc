// bench_eval_metrics: the 3D strand metrics on dense hair (issue 4: a
// 1M-sample prediction against 1M true samples in at most 2 s on the 2-core
// machine).
//
// The wig is synthetic and dense like real hair: 5000 strands of 200 mm
// rooted on the upper half of a 10 cm sphere, leaving along the scalp normal
// and bending down under gravity over the head; the prediction is the truth
// with 1 mm smooth jitter (eval/perturb.h), so most queries find a match at
// once and many fail only after a full 2 mm search, as in a real evaluation.
//
// With HAIRLAB_EVAL_CAPTURE=<capture folder> the benchmark BM_PerturbedTruth
// also scores that capture's truth against perturbed copies of itself (1 mm
// jitter; 5 % of strands dropped; 3 cm pieces; only its visible runs, the
// ceiling of a surface method) and against the null model
// (eval/null_model.h) of the same strand count and lengths, and prints the
// table to stdout once (issue 4 "Also").
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include <benchmark/benchmark.h>

#include "core/hair.h"
#include "core/json_io.h"
#include "core/rng.h"
#include "eval/evaluate.h"
#include "eval/perturb.h"
#include "eval/strand_metrics.h"

namespace hairlab {
namespace {

HairModel DenseWig(int strands, int points_per_strand, double step_m) {
  HairModel hair;
  hair.Reserve(strands, int64_t{strands} * points_per_strand);
  const double radius = 0.1;
  std::vector<Eigen::Vector3f> pts;
  for (int s = 0; s < strands; ++s) {
    Rng rng(7, {static_cast<uint64_t>(s)});
    // Uniform on the upper half sphere (y > 0.2 R).
    const double y = rng.Uniform(0.2, 1.0);
    const double phi = rng.Uniform(0, 2 * std::numbers::pi);
    const double r = std::sqrt(1 - y * y);
    const Eigen::Vector3d n(r * std::cos(phi), y, r * std::sin(phi));
    Eigen::Vector3d p = n * radius;
    pts.clear();
    const double lift = radius + rng.Uniform(0.002, 0.02);  // hair layer thickness
    for (int k = 0; k < points_per_strand; ++k) {
      pts.push_back(p.cast<float>());
      const double w = std::min(1.0, k * step_m / 0.03);
      Eigen::Vector3d d = (1 - w) * n + w * Eigen::Vector3d(0, -1, 0);
      p += d.normalized() * step_m;
      // Lie on the hair layer around the head, not through it.
      if (p.norm() < lift) p = p.normalized() * lift;
    }
    hair.AddStrand(pts);
  }
  return hair;
}

void BM_StrandMetrics1M(benchmark::State& state) {
  const HairModel truth = DenseWig(5000, 200, 1e-3);
  const HairModel pred = JitterStrands(truth, 1.0, 10.0, 3);
  StrandMetrics m;
  for (auto _ : state) {
    m = ComputeStrandMetrics(pred, truth, {});
    benchmark::DoNotOptimize(m);
  }
  state.counters["pred_points"] = static_cast<double>(m.pred_points);
  state.counters["true_points"] = static_cast<double>(m.true_points);
  state.counters["P_3mm_30deg"] = *m.precision[1];
  state.counters["R_3mm_30deg"] = *m.recall[1];
  state.counters["consistency"] = *m.strand_consistency;
}
BENCHMARK(BM_StrandMetrics1M)->Unit(benchmark::kMillisecond)->Iterations(3);

// The scale table of issue 4 "Also" (see the top of this file).
void BM_PerturbedTruth(benchmark::State& state) {
  const char* dir = std::getenv("HAIRLAB_EVAL_CAPTURE");
  if (dir == nullptr || *dir == '\0') {
    state.SkipWithError("set HAIRLAB_EVAL_CAPTURE to a synthetic capture folder");
    return;
  }
  EvaluateOptions options;
  const TruthCapture truth = LoadTruthCapture(dir, options);
  const HairModel& t = truth.truth.strands;
  struct Column {
    const char* name;
    Json strands;
  };
  std::vector<Column> columns;
  for (auto _ : state) {
    columns.clear();
    Json e = Json::object();
    EvaluateStrandSet(t, truth, options, &e);  // the truth itself, and the null model beside
    columns.push_back({"truth", e["strands"]});
    const Json null_model = e["null_model"];
    options.null_model.enabled = false;
    const std::pair<const char*, HairModel> perturbed[] = {
        {"jitter_1mm", JitterStrands(t, 1.0, 10.0, 11)},
        {"drop_5pct", DropStrands(t, 0.05, 12)},
        {"cut_30mm", CutStrands(t, 30.0)},
        // Every visible true point, exactly: the ceiling of a surface method.
        {"visible_only", truth.visible.empty() ? HairModel() : VisibleRuns(t, truth.visible)},
    };
    for (const auto& [name, hair] : perturbed) {
      Json p = Json::object();
      EvaluateStrandSet(hair, truth, options, &p);
      columns.push_back({name, p["strands"]});
    }
    columns.push_back({"null_model", null_model});
  }
  auto value = [](const Json& block, const std::string& a, const std::string& b) -> std::string {
    const Json& v = b.empty() ? block[a] : block[a][b];
    if (v.is_null()) return "null";
    char buf[32];
    std::snprintf(buf, sizeof(buf), v.is_number_integer() ? "%.0f" : "%.3f", v.get<double>());
    return buf;
  };
  std::printf("\n%-36s", "metric");
  for (const auto& c : columns) std::printf(" %12s", c.name);
  std::printf("\n");
  std::vector<std::pair<std::string, std::string>> rows;
  for (const char* m : {"precision", "recall", "recall_visible", "f1"})
    for (const char* th : {"2mm_20deg", "3mm_30deg", "4mm_40deg", "4mm_90deg"}) rows.push_back({m, th});
  rows.push_back({"mean_error_mm", "pred_to_true"});
  rows.push_back({"mean_error_mm", "true_to_pred"});
  rows.push_back({"median_error_mm", "pred_to_true"});
  rows.push_back({"median_error_mm", "true_to_pred"});
  rows.push_back({"strand_consistency", ""});
  rows.push_back({"true_length_covered", ""});
  rows.push_back({"counts", "pred_strands"});
  rows.push_back({"counts", "pred_points"});
  rows.push_back({"counts", "true_points"});
  for (const auto& [a, b] : rows) {
    std::printf("%-36s", (b.empty() ? a : a + "." + b).c_str());
    for (const auto& c : columns) std::printf(" %12s", value(c.strands, a, b).c_str());
    std::printf("\n");
  }
  std::fflush(stdout);
}
BENCHMARK(BM_PerturbedTruth)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace
}  // namespace hairlab
