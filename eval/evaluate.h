// The whole evaluation of a strand file or a reconstruction folder against a
// synthetic capture's truth (`hairlab evaluate`), as the Evaluation
// JSON of docs/formats.md plus a readable table:
//
//   {"format": "hairlab.evaluation", "version": 1, "capture_id": "...",
//    "inputs": {"truth": CAPTURE, "strands": FILE, "units_m": 1} or {"truth", "recon"},
//    "strands":    strand_metrics.h (StrandMetrics::ToJson), when there are strands
//    "null_model": the same keys, for the baseline of null_model.h built with the
//                  prediction's strand count and lengths (beside every strands block)
//    "sensors":    {"<name>": metrics2d.h}, --recon: sensors whose folder holds any
//                  of orientation.exr, mask.png, strands2d.json
//    "alignment":  {"<name>": alignment_metrics.h}, --recon with a rig.json: the
//                  non-reference sensors
//    "details":    counts that qualify the numbers (visible true samples, null
//                  model strands built, orientation pixels compared)}
//
// With --recon the reconstruction's summary.json must record the truth
// capture's capture_id (else Error). Its guides.hair (absent after
// `--until 2d`: then no strands block) is in the reconstruction's world
// frame, which is the one its rig.json's reference sensor defines; when the
// folder has a rig.json, the guides are mapped into the truth's world frame
// through the two reference poses (the identity for a synthetic capture,
// whose reference pose is exact).
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/capture.h"
#include "core/hair.h"
#include "core/json_io.h"
#include "core/truth.h"
#include "eval/null_model.h"
#include "eval/strand_metrics.h"

namespace hairlab {

struct EvaluateOptions {
  StrandMetricsOptions strands;
  NullModelOptions null_model;
  bool sensors = true;               // the 2D metrics of a reconstruction folder
  bool alignment = true;             // the rig errors of a reconstruction folder
  double wisp_cell_mm = 10.0;        // wisps by root grid, for a truth without wisp ids

  template <class V>
  void Fields(V& v) {
    v("strands", strands, "3D strand metrics");
    v("null_model", null_model, "the no-information baseline");
    v("sensors", sensors, "score each sensor's 2D outputs of a reconstruction folder");
    v("alignment", alignment, "score a reconstruction folder's rig.json");
    v("wisp_cell_mm", wisp_cell_mm,
      "cube side clustering true strands into wisps by root, when the truth has no wisp ids");
  }
  void Check() const;
};

// A synthetic capture's truth, loaded once.
struct TruthCapture {
  std::filesystem::path dir;
  CaptureInfo info;
  TruthStrands truth;
  std::vector<int32_t> wisp_of_strand;       // truth.wisp_id, or WispsByRootGrid
  std::vector<uint8_t> visible;              // per true point (any sensor); empty: unknown
  std::vector<TruthSensorImages> images;     // per info.sensors
  std::optional<RigPoses> rig;               // truth/rig.json
  // The true strands resampled and indexed for the strand metrics, shared by
  // every strand set scored against this truth (the prediction, the null
  // model, ...); null when the 3D metrics were switched off at load.
  std::shared_ptr<const StrandMetricsTruth> strand_truth;
};

// Throws Error when the folder has no truth/ or the truth has no strands.
TruthCapture LoadTruthCapture(const std::filesystem::path& dir, const EvaluateOptions& options);

// A process that scores many reconstructions of the same capture (a sweep's
// point worker, experiments/cmd_sweep_worker.cc) loads its truth once: with
// caching on, EvaluateStrandsFile and EvaluateReconstruction keep the last
// truth they loaded and reuse it while the capture folder, its capture.json,
// its truth/strands.hair (size and time) and the options are the same. Off by
// default: one `hairlab evaluate` loads its truth once anyway.
void SetTruthCaching(bool on);
// The truth as LoadTruthCapture gives it, from the cache when caching is on.
std::shared_ptr<const TruthCapture> LoadTruthCaptureCached(const std::filesystem::path& dir,
                                                           const EvaluateOptions& options);

struct EvaluationResult {
  Json json;
  std::string table;
  double seconds = 0;
};

// Scores `pred` (world frame, metres) against the truth: the strands and
// null_model blocks. With `errors_ply` (non-empty), also writes the per-point
// errors of `pred` there (eval/point_errors.h); the JSON is the same either way.
// `null_model_rig` (optional, in the truth's frame) places the null model's
// views instead of the capture's calibration (NullModelOptions::registration).
void EvaluateStrandSet(const HairModel& pred, const TruthCapture& truth,
                       const EvaluateOptions& options, Json* evaluation,
                       const std::filesystem::path& errors_ply = {},
                       const RigPoses* null_model_rig = nullptr);

// `errors_ply`: as for EvaluateStrandSet (the scored file's points, or the
// reconstruction's guides in the truth's frame); an Error when there is
// nothing to score (a reconstruction without guides.hair, strands switched off).
EvaluationResult EvaluateStrandsFile(const std::filesystem::path& capture,
                                     const std::filesystem::path& strands, double metres_per_unit,
                                     const EvaluateOptions& options,
                                     const std::filesystem::path& errors_ply = {});
EvaluationResult EvaluateReconstruction(const std::filesystem::path& capture,
                                        const std::filesystem::path& recon,
                                        const EvaluateOptions& options,
                                        const std::filesystem::path& errors_ply = {});

// The readable table: every metric, its value, and the null model's beside it.
std::string FormatEvaluationTable(const Json& evaluation);

}  // namespace hairlab
