#include "eval/evaluate.h"

#include <chrono>
#include <cstdio>
#include <exception>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>

#include "core/error.h"
#include "core/fs.h"
#include "core/hair_io.h"
#include "core/image_io.h"
#include "core/log.h"
#include "core/options.h"
#include "core/parallel.h"
#include "core/strands2d.h"
#include "eval/alignment_metrics.h"
#include "eval/metrics2d.h"
#include "eval/point_errors.h"

namespace hairlab {

namespace fs = std::filesystem;

void EvaluateOptions::Check() const {
  HAIRLAB_CHECK(wisp_cell_mm > 0 && wisp_cell_mm <= 1000, "wisp_cell_mm must be in (0, 1000], got ",
                wisp_cell_mm);
}

TruthCapture LoadTruthCapture(const fs::path& dir, const EvaluateOptions& options) {
  TruthCapture t;
  t.dir = dir;
  t.info = ReadCaptureInfo(dir);
  HAIRLAB_CHECK(HasTruth(dir), dir.string(),
                ": the capture has no truth/ folder (only a synthetic capture can be scored)");
  const fs::path truth_dir = dir / "truth";
  t.truth = ReadTruthStrands(truth_dir);
  HAIRLAB_CHECK(t.truth.strands.NumStrands() > 0, (truth_dir / "strands.hair").string(),
                ": the truth has no strands: nothing to score against");
  bool any_wisp = false;
  for (int32_t w : t.truth.wisp_id) any_wisp = any_wisp || w >= 0;
  t.wisp_of_strand = any_wisp ? t.truth.wisp_id
                              : WispsByRootGrid(t.truth.strands, options.wisp_cell_mm);
  const fs::path vis_path = truth_dir / "visibility.bin";
  const bool has_visibility = fs::exists(vis_path);
  if (!has_visibility)
    LogWarning(vis_path.string(), " is absent: recall_visible and f1_visible are null");
  // Independent work side by side: task 0 reads the visibility and prepares
  // the strand metrics' truth (resampling and indexing 9M samples),
  // the others decode the sensors' truth images.
  // Exceptions are carried out of the workers.
  const int64_t num_sensors = static_cast<int64_t>(t.info.sensors.size());
  t.images.resize(num_sensors);
  std::vector<std::exception_ptr> errors(num_sensors + 1);
  ParallelFor(0, num_sensors + 1, [&](int64_t task) {
    try {
      if (task == 0) {
        if (has_visibility) {
          const Visibility vis = ReadVisibility(vis_path, t.truth.strands.NumPoints());
          t.visible.resize(vis.mask.size());
          for (size_t i = 0; i < vis.mask.size(); ++i) t.visible[i] = vis.mask[i] != 0;
        }
        if (options.strands.enabled)
          t.strand_truth = std::make_shared<const StrandMetricsTruth>(t.truth.strands, t.visible,
                                                                      options.strands);
      } else {
        t.images[task - 1] = ReadTruthSensor(truth_dir, t.info.sensors[task - 1]);
      }
    } catch (...) {
      errors[task] = std::current_exception();
    }
  });
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
  if (fs::exists(truth_dir / "rig.json")) t.rig = ReadRigPoses(truth_dir / "rig.json");
  return t;
}

namespace {

std::mutex g_truth_mutex;
bool g_truth_caching = false;
std::string g_truth_key;
std::shared_ptr<const TruthCapture> g_truth;

// What a cached truth must match: the folder, its capture.json, the truth
// strands' size and time, and the options.
std::string TruthKey(const fs::path& dir, const EvaluateOptions& options) {
  const fs::path strands = dir / "truth" / "strands.hair";
  std::error_code ec;
  const auto size = fs::file_size(strands, ec);
  const auto time = fs::last_write_time(strands, ec).time_since_epoch().count();
  return StrCat(fs::absolute(dir).lexically_normal().string(), "\n", ReadFileBytes(dir / "capture.json"),
                "\n", size, " ", time, "\n", OptionsToJson(options).dump());
}

}  // namespace

void SetTruthCaching(bool on) {
  std::lock_guard<std::mutex> lock(g_truth_mutex);
  g_truth_caching = on;
  if (!on) g_truth.reset(), g_truth_key.clear();
}

std::shared_ptr<const TruthCapture> LoadTruthCaptureCached(const fs::path& dir,
                                                           const EvaluateOptions& options) {
  std::unique_lock<std::mutex> lock(g_truth_mutex);
  if (!g_truth_caching) {
    lock.unlock();
    return std::make_shared<const TruthCapture>(LoadTruthCapture(dir, options));
  }
  const std::string key = TruthKey(dir, options);
  if (g_truth && key == g_truth_key) return g_truth;
  g_truth.reset();  // one truth at a time: they are large
  g_truth = std::make_shared<const TruthCapture>(LoadTruthCapture(dir, options));
  g_truth_key = key;
  return g_truth;
}

void EvaluateStrandSet(const HairModel& pred, const TruthCapture& truth,
                       const EvaluateOptions& options, Json* evaluation,
                       const fs::path& errors_ply, const RigPoses* null_model_rig) {
  HAIRLAB_CHECK(errors_ply.empty() || options.strands.enabled, "--errors ", errors_ply.string(),
                ": the strand metrics are switched off (strands.enabled=false)");
  if (!options.strands.enabled) return;
  // No reference into *evaluation is held across insertions: ordered_json
  // keeps its members in a vector, and adding a key may move them all.
  if (!(*evaluation)["details"].is_object()) (*evaluation)["details"] = Json::object();
  // The truth prepared at load, unless it was prepared with another step.
  std::shared_ptr<const StrandMetricsTruth> prepared = truth.strand_truth;
  if (!prepared || prepared->resample_step_mm() != options.strands.resample_step_mm)
    prepared = std::make_shared<const StrandMetricsTruth>(truth.truth.strands, truth.visible,
                                                          options.strands);
  // The prediction's metrics side by side with building the null model (its
  // per-view preparation is sequential), then the null model scored. The two
  // scorings do not overlap: each is parallel inside, and each holds a few
  // per-sample arrays over the truth's samples (a 100k-strand truth has 30M).
  const bool null_model = options.null_model.enabled;
  StrandMetrics m, nm;
  NullModelSummary ns;
  HairModel null_hair;
  std::exception_ptr errors[2];
  ParallelFor(0, null_model ? 2 : 1, [&](int64_t task) {
    try {
      if (task == 0) {
        m = ComputeStrandMetrics(pred, *prepared, options.strands);
        return;
      }
      std::vector<NullModelView> views;
      std::vector<Sensor> sensors = truth.info.sensors;
      if (null_model_rig != nullptr)
        ApplyRigPoses(*null_model_rig, &sensors, "the reconstruction's rig.json");
      for (size_t i = 0; i < sensors.size(); ++i) {
        const Sensor& s = sensors[i];
        // Only the depth frame: ReadSensorFrames would decode the color, IR
        // and mask images too, for nothing.
        views.push_back({s, ReadPng16(truth.dir / s.name / "depth.png",
                                      ExpectedSize{s.depth_camera.width, s.depth_camera.height}),
                         truth.images[i].hair_mask});
      }
      null_hair = BuildNullModel(views, pred.StrandLengths(), options.null_model, &ns);
    } catch (...) {
      errors[task] = std::current_exception();
    }
  });
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
  if (null_model) nm = ComputeStrandMetrics(null_hair, *prepared, options.strands);
  LogInfo(m.BriefReport());
  if (!errors_ply.empty()) {
    const auto t0 = std::chrono::steady_clock::now();
    WritePointErrors(errors_ply, ComputePointErrors(pred, *prepared));
    LogInfo("wrote the per-point errors of ", pred.NumPoints(), " points to ", errors_ply.string(),
            " (", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
            " s)");
  }
  (*evaluation)["strands"] = m.ToJson();
  (*evaluation)["details"]["visible_true_points"] =
      m.visible_true_points >= 0 ? Json(m.visible_true_points) : Json(nullptr);
  if (!null_model) return;
  LogInfo(ns.BriefReport());
  (*evaluation)["null_model"] = nm.ToJson();
  (*evaluation)["details"]["null_model"] = {{"strands_asked", ns.strands_asked},
                           {"strands_built", ns.strands_built},
                           {"length_asked_m", ns.length_asked_m},
                           {"length_built_m", ns.length_built_m},
                           {"hair_depth_pixels", ns.hair_pixels},
                           {"seed", options.null_model.seed},
                           {"registration", null_model_rig != nullptr ? "recon" : "capture"}};
}

namespace {

Json Header(const TruthCapture& truth) {
  Json j = Json::object();
  j["format"] = "hairlab.evaluation";
  j["version"] = 1;
  j["capture_id"] = truth.info.capture_id;
  return j;
}

}  // namespace

EvaluationResult EvaluateStrandsFile(const fs::path& capture, const fs::path& strands,
                                     double metres_per_unit, const EvaluateOptions& options,
                                     const fs::path& errors_ply) {
  CheckOptions(options);
  const auto start = std::chrono::steady_clock::now();
  const std::shared_ptr<const TruthCapture> loaded = LoadTruthCaptureCached(capture, options);
  const TruthCapture& truth = *loaded;
  const HairModel pred = ReadHair(strands, metres_per_unit);
  EvaluationResult r;
  r.json = Header(truth);
  r.json["inputs"] = {{"truth", capture.string()},
                      {"strands", strands.string()},
                      {"units_m", metres_per_unit}};
  EvaluateStrandSet(pred, truth, options, &r.json, errors_ply);
  r.table = FormatEvaluationTable(r.json);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

EvaluationResult EvaluateReconstruction(const fs::path& capture, const fs::path& recon,
                                        const EvaluateOptions& options,
                                        const fs::path& errors_ply) {
  CheckOptions(options);
  const auto start = std::chrono::steady_clock::now();
  HAIRLAB_CHECK(fs::is_directory(recon), recon.string(), ": not a folder (expected a reconstruction folder)");
  const fs::path summary_path = recon / "summary.json";
  HAIRLAB_CHECK(fs::exists(summary_path), summary_path.string(),
                ": missing (expected a reconstruction folder written by `hairlab reconstruct`)");
  const Json summary = ReadJsonFile(summary_path);
  const std::string recon_capture_id =
      JsonString(JsonAt(summary, "capture_id", summary_path.string()),
                 summary_path.string() + ": capture_id");
  const std::shared_ptr<const TruthCapture> loaded = LoadTruthCaptureCached(capture, options);
  const TruthCapture& truth = *loaded;
  HAIRLAB_CHECK(recon_capture_id == truth.info.capture_id, recon.string(),
                ": this reconstruction is of capture '", recon_capture_id, "', not of '",
                truth.info.capture_id, "' (", capture.string(), ")");
  EvaluationResult r;
  r.json = Header(truth);
  r.json["inputs"] = {{"truth", capture.string()}, {"recon", recon.string()}};
  std::optional<RigPoses> est_rig;
  if (fs::exists(recon / "rig.json")) est_rig = ReadRigPoses(recon / "rig.json");
  const std::string& reference = truth.info.reference_sensor;

  // The strands block and each sensor's 2D metrics are independent: task 0
  // scores the guides, task 1 + i sensor i; the JSON is assembled in order
  // afterwards. Exceptions are carried out of the workers.
  const int64_t num_sensors = static_cast<int64_t>(truth.info.sensors.size());
  std::vector<std::optional<SensorMetrics2D>> sensor_metrics(num_sensors);
  std::vector<std::exception_ptr> errors(num_sensors + 1);
  ParallelFor(0, options.sensors ? num_sensors + 1 : 1, [&](int64_t task) {
    try {
      if (task == 0) {
        const fs::path guides = recon / "guides.hair";
        if (!fs::exists(guides)) {
          HAIRLAB_CHECK(errors_ply.empty(), "--errors ", errors_ply.string(), ": ", guides.string(),
                        " is absent (a 2D-only reconstruction): no guides to write errors for");
          LogInfo(guides.string(), " is absent (a 2D-only reconstruction): no strands block");
          return;
        }
        HairModel pred = ReadHair(guides);
        Rigid3 truth_from_recon = Rigid3::Identity();
        if (est_rig && truth.rig) {
          const auto e = est_rig->sensors.find(reference);
          const auto t = truth.rig->sensors.find(reference);
          HAIRLAB_CHECK(e != est_rig->sensors.end(), (recon / "rig.json").string(),
                        ": no pose for the reference sensor '", reference, "'");
          if (t != truth.rig->sensors.end()) {
            truth_from_recon = t->second.world_from_depth * e->second.world_from_depth.Inverse();
            if (RotationDistance(truth_from_recon, Rigid3::Identity()) > 1e-9 ||
                truth_from_recon.translation.norm() > 1e-9)
              pred.Transform(truth_from_recon);
          }
        }
        // The null model placed by the reconstruction's registration, in the
        // truth's frame as the prediction (NullModelOptions::registration).
        std::optional<RigPoses> null_rig;
        if (est_rig && options.null_model.registration == "recon") {
          null_rig = *est_rig;
          for (auto& [name, pose] : null_rig->sensors)
            pose.world_from_depth = truth_from_recon * pose.world_from_depth;
        }
        EvaluateStrandSet(pred, truth, options, &r.json, errors_ply,
                          null_rig ? &*null_rig : nullptr);
        return;
      }
      const int64_t i = task - 1;
      const Sensor& s = truth.info.sensors[i];
      const fs::path dir = recon / s.name;
      const ExpectedSize color{s.color_camera.width, s.color_camera.height};
      SensorPrediction2D pred;
      bool any = false;
      if (fs::exists(dir / "orientation.exr")) {
        pred.orientation = ReadExr(dir / "orientation.exr", color);
        HAIRLAB_CHECK(pred.orientation.channels() == 1, (dir / "orientation.exr").string(),
                      ": expected one channel, got ", pred.orientation.channels());
        any = true;
      }
      if (fs::exists(dir / "mask.png")) {
        pred.mask = ReadMask8(dir / "mask.png", color);
        any = true;
      }
      Strands2D s2;
      if (fs::exists(dir / "strands2d.json")) {
        s2 = ReadStrands2D(dir / "strands2d.json");
        pred.strands2d = &s2;
        any = true;
      }
      if (any) sensor_metrics[i] = ComputeSensorMetrics2D(pred, truth.images[i], truth.wisp_of_strand);
    } catch (...) {
      errors[task] = std::current_exception();
    }
  });
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);

  if (options.sensors) {
    Json sensors = Json::object();
    Json pixels = Json::object();
    for (int64_t i = 0; i < num_sensors; ++i) {
      if (!sensor_metrics[i]) continue;
      const std::string& name = truth.info.sensors[i].name;
      sensors[name] = sensor_metrics[i]->ToJson();
      pixels[name] = sensor_metrics[i]->orientation_pixels;
    }
    if (!sensors.empty()) {
      r.json["sensors"] = sensors;
      r.json["details"]["orientation_pixels"] = pixels;
    }
  }
  if (options.alignment && est_rig) {
    HAIRLAB_CHECK(truth.rig.has_value(), (capture / "truth" / "rig.json").string(),
                  ": missing (needed to score the reconstruction's rig.json)");
    r.json["alignment"] = AlignmentErrorsToJson(
        ComputeAlignmentErrors(*est_rig, *truth.rig, reference, (recon / "rig.json").string()));
  }
  r.table = FormatEvaluationTable(r.json);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

namespace {

std::string FormatValue(const Json& v) {
  if (v.is_null()) return "null";
  if (v.is_number_integer() || v.is_number_unsigned()) return v.dump();
  if (v.is_number()) {
    char buf[32];
    const double d = v.get<double>();
    std::snprintf(buf, sizeof(buf), std::abs(d) >= 1000 ? "%.1f" : "%.4f", d);
    return buf;
  }
  return v.dump();
}

// Leaves of a JSON object as (dotted path, value), in order.
void Flatten(const Json& j, const std::string& prefix, std::vector<std::pair<std::string, Json>>* out) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string path = prefix.empty() ? it.key() : prefix + "." + it.key();
    if (it.value().is_object())
      Flatten(it.value(), path, out);
    else
      out->emplace_back(path, it.value());
  }
}

const Json* Find(const Json& j, const std::string& dotted) {
  const Json* node = &j;
  std::stringstream ss(dotted);
  std::string part;
  while (std::getline(ss, part, '.')) {
    if (!node->is_object() || !node->contains(part)) return nullptr;
    node = &(*node)[part];
  }
  return node;
}

std::string Row(const std::string& name, const std::string& a, const std::string& b = "") {
  char buf[256];
  std::snprintf(buf, sizeof(buf), "  %-46s %12s %12s\n", name.c_str(), a.c_str(), b.c_str());
  return buf;
}

}  // namespace

std::string FormatEvaluationTable(const Json& e) {
  std::string out;
  out += StrCat("evaluation of capture ", e.value("capture_id", std::string("?")), "\n");
  if (e.contains("inputs"))
    for (auto it = e["inputs"].begin(); it != e["inputs"].end(); ++it)
      out += StrCat("  ", it.key(), ": ", FormatValue(it.value()), "\n");
  if (e.contains("strands")) {
    out += "\nstrands (distances in mm)\n";
    out += Row("metric", "value", e.contains("null_model") ? "null model" : "");
    std::vector<std::pair<std::string, Json>> rows;
    Flatten(e["strands"], "", &rows);
    for (const auto& [path, value] : rows) {
      std::string null_value;
      if (e.contains("null_model"))
        if (const Json* n = Find(e["null_model"], path)) null_value = FormatValue(*n);
      out += Row(path, FormatValue(value), null_value);
    }
  }
  if (e.contains("sensors")) {
    out += "\nsensors (2D)\n";
    for (auto it = e["sensors"].begin(); it != e["sensors"].end(); ++it) {
      std::vector<std::pair<std::string, Json>> rows;
      Flatten(it.value(), "", &rows);
      for (const auto& [path, value] : rows) out += Row(it.key() + "." + path, FormatValue(value));
    }
  }
  if (e.contains("alignment")) {
    out += "\nalignment (relative to the reference sensor)\n";
    for (auto it = e["alignment"].begin(); it != e["alignment"].end(); ++it) {
      out += Row(it.key() + ".rotation_error_deg", FormatValue(it.value()["rotation_error_deg"]));
      out += Row(it.key() + ".translation_error_mm", FormatValue(it.value()["translation_error_mm"]));
    }
  }
  return out;
}

}  // namespace hairlab
