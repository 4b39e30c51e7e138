// `hairlab info PATH [--json]`: facts about a strand file (strands, points,
// points per strand, bounds, lengths) or a capture folder (sensors, image
// sizes, valid depth, calibration summary, truth and its orientation
// incoherence per sensor, eval/difficulty.h).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <numbers>
#include <string>

#include "core/capture.h"
#include "core/error.h"
#include "core/hair.h"
#include "core/hair_io.h"
#include "core/json_io.h"
#include "core/math.h"
#include "core/units.h"
#include "eval/difficulty.h"
#include "experiments/command.h"

namespace hairlab {
namespace {

namespace fs = std::filesystem;

struct InfoArgs {
  std::string path;
  bool json = false;
  std::string units = "m";
};


Json HairInfo(const fs::path& path, double metres_per_unit) {
  const HairModel hair = ReadHair(path, metres_per_unit);
  const HairStats st = ComputeHairStats(hair);
  Json j = Json::object();
  j["path"] = path.string();
  j["kind"] = "strands";
  j["strands"] = st.strands;
  j["points"] = st.points;
  j["points_per_strand"] = {{"min", st.min_points}, {"mean", st.mean_points}, {"max", st.max_points}};
  if (st.points > 0) {
    const auto& b = st.bounds;
    j["bounds_m"] = {{"min", {b.min().x(), b.min().y(), b.min().z()}},
                     {"max", {b.max().x(), b.max().y(), b.max().z()}}};
  } else {
    j["bounds_m"] = nullptr;
  }
  j["length_m"] = {{"min", st.min_length_m},
                   {"median", st.median_length_m},
                   {"mean", st.mean_length_m},
                   {"max", st.max_length_m},
                   {"total", st.total_length_m}};
  j["has_radius"] = hair.HasRadius();
  j["has_colors"] = hair.HasColors();
  return j;
}

Json CameraSummary(const CameraModel& c) {
  return {{"size", {c.width, c.height}},
          {"fx", c.fx},
          {"fy", c.fy},
          {"cx", c.cx},
          {"cy", c.cy},
          {"distortion", c.DistCoeffs()}};
}

Json CaptureSummary(const fs::path& dir) {
  const CaptureInfo info = ReadCaptureInfo(dir);
  Json j = Json::object();
  j["path"] = dir.string();
  j["kind"] = "capture";
  j["capture_id"] = info.capture_id;
  j["provenance"] = info.provenance;
  j["reference_sensor"] = info.reference_sensor;
  j["has_truth"] = HasTruth(dir);
  j["has_mask"] = false;
  Json sensors = Json::array();
  // The difficulty of the truth (eval/difficulty.h); empty without truth.
  const std::vector<SensorIncoherence> incoherence = CaptureIncoherence(dir);
  const Sensor& ref = info.GetSensor(info.reference_sensor);
  for (const Sensor& s : info.sensors) {
    const SensorFrames frames = ReadSensorFrames(dir, s);
    const DepthStats ds = ComputeDepthStats(frames.depth_mm);
    Json js = Json::object();
    js["name"] = s.name;
    js["depth_size"] = {frames.depth_mm.cols, frames.depth_mm.rows};
    js["color_size"] = {frames.color.cols, frames.color.rows};
    js["has_mask"] = !frames.mask.empty();
    if (!frames.mask.empty()) j["has_mask"] = true;
    js["valid_depth_share"] = ds.valid_share;
    js["median_depth_mm"] = ds.median_mm;
    js["depth_camera"] = CameraSummary(s.depth_camera);
    js["color_camera"] = CameraSummary(s.color_camera);
    js["depth_offset_mm"] = s.depth_offset_mm;
    js["color_from_depth"] = {{"baseline_mm", 1000 * s.color_from_depth.translation.norm()},
                              {"rotation_deg", Degrees(RotationDistance(Rigid3::Identity(),
                                                                    s.color_from_depth))}};
    // Pose relative to the reference sensor (the world frame on a real rig).
    const Rigid3 ref_from_depth = ref.world_from_depth.Inverse() * s.world_from_depth;
    js["pose_from_reference"] = {
        {"distance_m", ref_from_depth.translation.norm()},
        {"rotation_deg", Degrees(RotationDistance(Rigid3::Identity(), ref_from_depth))}};
    js["truth_incoherence_deg"] = nullptr;
    js["truth_hair_pixels"] = nullptr;
    for (const SensorIncoherence& inc : incoherence) {
      if (inc.sensor != s.name) continue;
      if (inc.incoherence.median_deg) js["truth_incoherence_deg"] = *inc.incoherence.median_deg;
      js["truth_hair_pixels"] = inc.incoherence.hair_pixels;
    }
    sensors.push_back(js);
  }
  j["sensors"] = sensors;
  j["source"] = info.source;
  return j;
}

void PrintHair(const Json& j) {
  std::printf("%s: strand file\n", j["path"].get<std::string>().c_str());
  std::printf("  strands            %lld\n", j["strands"].get<long long>());
  std::printf("  points             %lld\n", j["points"].get<long long>());
  const Json& pps = j["points_per_strand"];
  std::printf("  points per strand  min %lld  mean %.2f  max %lld\n", pps["min"].get<long long>(),
              pps["mean"].get<double>(), pps["max"].get<long long>());
  if (!j["bounds_m"].is_null()) {
    const Json& lo = j["bounds_m"]["min"];
    const Json& hi = j["bounds_m"]["max"];
    std::printf("  bounds (m)         [%.4f %.4f %.4f] .. [%.4f %.4f %.4f]\n", lo[0].get<double>(),
                lo[1].get<double>(), lo[2].get<double>(), hi[0].get<double>(),
                hi[1].get<double>(), hi[2].get<double>());
  }
  const Json& len = j["length_m"];
  std::printf("  length (m)         min %.4f  median %.4f  mean %.4f  max %.4f  total %.3f\n",
              len["min"].get<double>(), len["median"].get<double>(), len["mean"].get<double>(),
              len["max"].get<double>(), len["total"].get<double>());
  std::printf("  attributes         radius %s, colors %s\n", j["has_radius"].get<bool>() ? "yes" : "no",
              j["has_colors"].get<bool>() ? "yes" : "no");
}

void PrintCapture(const Json& j) {
  std::printf("%s: capture %s (%s), reference sensor %s, truth %s\n",
              j["path"].get<std::string>().c_str(), j["capture_id"].get<std::string>().c_str(),
              j["provenance"].get<std::string>().c_str(),
              j["reference_sensor"].get<std::string>().c_str(),
              j["has_truth"].get<bool>() ? "yes" : "no");
  for (const Json& s : j["sensors"]) {
    const Json& dc = s["depth_camera"];
    const Json& cc = s["color_camera"];
    std::printf("  %s\n", s["name"].get<std::string>().c_str());
    std::printf("    depth %dx%d  valid %.1f%%  median %.0f mm  offset %+.2f mm%s\n",
                s["depth_size"][0].get<int>(), s["depth_size"][1].get<int>(),
                100 * s["valid_depth_share"].get<double>(), s["median_depth_mm"].get<double>(),
                s["depth_offset_mm"].get<double>(), s["has_mask"].get<bool>() ? "  mask" : "");
    std::printf("    color %dx%d\n", s["color_size"][0].get<int>(), s["color_size"][1].get<int>());
    std::printf("    depth camera  fx %.2f fy %.2f cx %.2f cy %.2f  k1 %.4f k2 %.4f p1 %.4f p2 %.4f k3 %.4f\n",
                dc["fx"].get<double>(), dc["fy"].get<double>(), dc["cx"].get<double>(),
                dc["cy"].get<double>(), dc["distortion"][0].get<double>(),
                dc["distortion"][1].get<double>(), dc["distortion"][2].get<double>(),
                dc["distortion"][3].get<double>(), dc["distortion"][4].get<double>());
    std::printf("    color camera  fx %.2f fy %.2f cx %.2f cy %.2f  k1 %.4f k2 %.4f p1 %.4f p2 %.4f k3 %.4f\n",
                cc["fx"].get<double>(), cc["fy"].get<double>(), cc["cx"].get<double>(),
                cc["cy"].get<double>(), cc["distortion"][0].get<double>(),
                cc["distortion"][1].get<double>(), cc["distortion"][2].get<double>(),
                cc["distortion"][3].get<double>(), cc["distortion"][4].get<double>());
    std::printf("    color_from_depth  baseline %.1f mm, rotation %.2f deg\n",
                s["color_from_depth"]["baseline_mm"].get<double>(),
                s["color_from_depth"]["rotation_deg"].get<double>());
    std::printf("    from reference    %.3f m, %.2f deg\n",
                s["pose_from_reference"]["distance_m"].get<double>(),
                s["pose_from_reference"]["rotation_deg"].get<double>());
    if (!s["truth_hair_pixels"].is_null()) {
      const Json& inc = s["truth_incoherence_deg"];
      char value[32] = "-";
      if (!inc.is_null()) std::snprintf(value, sizeof(value), "%.2f", inc.get<double>());
      std::printf("    truth             incoherence %s deg over %lld hair pixels\n", value,
                  s["truth_hair_pixels"].get<long long>());
    }
  }
}

void RunInfo(const InfoArgs& args) {
  const fs::path path = args.path;
  std::error_code ec;
  HAIRLAB_CHECK(fs::exists(path, ec), path.string(), ": no such file or folder");
  Json j;
  if (fs::is_directory(path, ec)) {
    j = CaptureSummary(path);
  } else {
    j = HairInfo(path, MetresPerUnit(args.units, "--units"));
  }
  if (args.json) {
    std::printf("%s\n", j.dump(2).c_str());
  } else if (j["kind"] == "capture") {
    PrintCapture(j);
  } else {
    PrintHair(j);
  }
}

void SetupInfo(CLI::App* app) {
  auto args = std::make_shared<InfoArgs>();
  app->add_option("path", args->path, "a strand file (.hair .data .ply .bin .tfx) or a capture folder")
      ->required();
  app->add_flag("--json", args->json, "print machine-readable JSON (strand file: strands, points, ...)");
  app->add_option("--units", args->units, "unit of a strand file: m, cm or mm (default m)");
  app->callback([args] { RunInfo(*args); });
}

}  // namespace
}  // namespace hairlab

HAIRLAB_REGISTER_COMMAND(info, "facts about a strand file or a capture folder", hairlab::SetupInfo);
