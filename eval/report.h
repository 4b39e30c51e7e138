// Self-contained HTML reports that open offline in a browser: the metrics
// table (with the null model beside), an interactive 3D view of the guides
// coloured by their per-point errors, the true strands, the child strands,
// the clouds and the head (eval/report_view3d.h), every figure of a reconstruction embedded (as
// JPEG, so the default scene's report stays well under 20 MB; the page says
// so and names the PNGs it came from), the resolved config, the per-stage
// timings; and for a sweep, its rows as a table one can sort by any column,
// the best point per metric, and the summary's plots inline.
//
// Sweep summaries: from DIR/rows.jsonl (and DIR/study.json, the
// study's design), DIR/summary/ gets
//   summary.md   the best points per metric and each parameter's effect
//   best.csv     metric, direction, rank, config, mean, sd_over_seeds, seeds
//   effects.csv  factor, value, metric, mean, sd_over_seeds, seeds, rows, min, max, per_seed
//   plots/*.png  each metric against each parameter (scripts/plot_sweep.py,
//                when python3 with matplotlib is found; skipped with a message otherwise)
// A factor is each option axis, each scene option ("scene.<path>") and, when a
// sweep has several scenes, "scene". Its effect is the marginal mean of each
// metric over the ok rows at each of its values: first averaged per seed, then
// mean and sample standard deviation over the seeds (the spread is the seeds').
// In a one_at_a_time design, a value's rows are those with every other axis at
// the centre. Best points average each configuration over its seeds; errors
// ("error" in the key) are better low, everything else high.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/json_io.h"
#include "eval/report_view3d.h"

namespace hairlab {

struct ReconstructionReportOptions {
  std::filesystem::path errors_ply;  // `hairlab evaluate --errors`: colours the guides
  std::filesystem::path capture;     // true strands and head; empty: the evaluation's inputs.truth
  int jpeg_quality = 85;             // figures re-encoded as JPEG; 85 keeps thin strands legible
  View3dOptions view3d;

  void Check() const;
};

// `evaluation` may be null (no truth): then no metrics table.
void WriteReconstructionReport(const std::filesystem::path& recon_dir, const Json& evaluation,
                               const std::filesystem::path& html,
                               const ReconstructionReportOptions& options = {});

// Reads DIR/rows.jsonl and writes DIR/report.html (with DIR/summary/plots/*.png
// inline when the summary was written).
void WriteSweepReport(const std::filesystem::path& sweep_dir, const std::filesystem::path& html);

// The key metrics a summary shows when none are asked for (those present).
const std::vector<std::string>& DefaultSummaryMetrics();

// The summary's numbers: {"rows", "ok", "failed", "seeds", "design", "factors",
// "metrics", "lower_is_better": {metric: bool},
// "best": {metric: [{"config", "label", "mean", "sd", "seeds"}, ...]} (best first),
// "effects": [{"factor", "value", "metric", "mean", "sd", "seeds", "rows", "min",
//              "max", "per_seed": {"<seed>": mean}}],
// "timings": {key: mean over ok rows}}. `study` is DIR/study.json's content
// (or null: a grid). `metrics` empty: DefaultSummaryMetrics() present in the rows,
// or else every numeric metric.
Json SummarizeSweepRows(const std::vector<Json>& rows, const Json& study,
                        std::vector<std::string> metrics);

struct SweepSummaryOptions {
  std::vector<std::string> metrics;   // empty: see SummarizeSweepRows
  bool plots = true;                  // run scripts/plot_sweep.py if python3 + matplotlib
  std::filesystem::path plot_script;  // empty: found beside the study file's tree, the
                                      // working folder's or the build's source tree
  int best_count = 3;                 // best points per metric in summary.md
};

// Writes DIR/summary/{summary.md, best.csv, effects.csv, plots/}; returns the
// summary's folder. Messages (plots skipped, ...) go to the log.
std::filesystem::path WriteSweepSummary(const std::filesystem::path& sweep_dir,
                                        const SweepSummaryOptions& options);

}  // namespace hairlab
