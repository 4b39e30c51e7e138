// Study files: what a parameter sweep runs. A study names scenes,
// seeds, a base reconstruct config and parameter axes over any option of any
// stage, by the same dotted paths as `--set`:
//
//   {
//     "format": "hairlab.study", "version": 1,          (both optional)
//     "name": "cone",                                    (optional; default: file stem)
//     "scenes": ["../scenes/default.json"],              relative to the study file
//     "splits": ["tune"],                                scenes of benchmark splits (below)
//     "seeds": [1, 2, 3],
//     "base_config": "base.json",                        optional reconstruct --config
//     "set": ["icp.enabled=true"],                       optional fixed --set for every point
//     "evaluate_set": ["null_model.enabled=false"],      optional `evaluate --set` for every point
//     "until": "3d",                                     optional: "2d" or "3d" (default)
//     "axes": {                                          the grid: every combination
//       "config": ["default", "../configs/paper.json"],  reconstruct --config files to
//                                                        compare ("default": none)
//       "connect3d.cone_angle_deg": [20, 30, 40],        a value list
//       "connect3d.a": {"from": 1, "to": 9, "step": 2},  a range (inclusive)
//       "connect3d.b": {"from": 10, "to": 80, "count": 8},  evenly spaced
//       "scene.depth.noise_scale": [0.5, 1, 2],          "scene." = a simulator option
//       "scene.calibration.rotation_error_deg+scene.calibration.translation_error_mm":
//           [[0, 0], [1, 10], [2, 20]]                   a linked axis: paths joined by
//     },                                                 '+' take one value list together
//     "design": "grid" | "one_at_a_time",                optional (default "grid")
//     "center": {"connect3d.a": 5},                      one_at_a_time: the centre point
//                                                        (default: each axis's first value)
//     "sampling": {                                      optional: random designs
//       "method": "random" | "latin_hypercube",
//       "count": 20, "seed": 1,
//       "ranges": {"connect3d.g": [0.1, 2.0],
//                  "orientation.num_orientations": {"range": [8, 64], "integer": true}}
//     }
//   }
//
// A split (experiments/splits/<name>.json) lists scene names:
//
//   {"format": "hairlab.split", "version": 1, "name": "tune",
//    "scene_dir": "../../scenes", "scenes": ["default", "wavy", ...]}
//
// scene_dir is relative to the split file; a scene name N is scene_dir/N.json.
// A study's "splits" entry is a split name (found as ../splits/<name>.json
// from the study file) or a path to a split file (ending in .json). A study
// needs "scenes", "splits" or both; a scene listed twice is an error. Each
// point of a split's scene carries the split's name (rows' "split" key), so
// summaries can report tune and test apart. The rule the splits exist for: a
// default may be chosen on tune scenes only; test scenes are reported, never
// tuned on.
//
// The "config" axis compares whole configurations: each value is a
// reconstruct config file (relative to the study file), applied after
// base_config and before "set" and the other axes, or "default" for none.
// A point's options record the value's file stem ("paper") or "default".
// Config files given to `sweep --config` come before everything else.
//
// "one_at_a_time" (for ablations and coefficient slices) runs the centre, then
// each axis's other values with every other axis at the centre: 1 + sum(n_i - 1)
// points per (scene, seed) instead of prod(n_i).
//
// Every key is checked: an unknown one is an error naming the file and the
// valid keys. Points are scenes x seeds x grid x samples, in that fixed order,
// so shard I of N (points with index % N == I) is the same on every machine.
// Axes whose path starts with "scene." are passed to `simulate --set` (without
// the prefix); all others to `reconstruct --set`. Each distinct (scene, seed,
// scene options) capture is simulated once and shared by its points.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/json_io.h"

namespace hairlab {

struct StudyAxis {
  std::string path;  // dotted option path, or several joined by '+' (a linked axis)
  std::vector<Json> values;  // a linked axis: each value a list, one entry per path
};

// The option paths of an axis: "a.b" -> {"a.b"}; a linked axis "a.b+c.d" ->
// {"a.b", "c.d"}, whose values move together (e.g. rotation and translation
// error scaled as one).
std::vector<std::string> LinkedAxisPaths(const std::string& axis);

struct SampledRange {
  std::string path;
  double lo = 0, hi = 0;
  bool integer = false;
};

struct StudySampling {
  std::string method;  // "" (none), "random", "latin_hypercube"
  int count = 0;
  uint64_t seed = 1;
  std::vector<SampledRange> ranges;
};

struct Study {
  std::filesystem::path file;  // absolute path of the study file
  std::string name;
  std::vector<std::filesystem::path> scenes;  // absolute
  std::vector<std::string> scene_splits;      // per scene: its split's name, or empty
  // Config files applied before base_config (sweep --config), absolute.
  std::vector<std::filesystem::path> command_configs;
  std::vector<int64_t> seeds;
  std::filesystem::path base_config;  // absolute, or empty
  std::vector<std::string> sets;
  std::vector<std::string> evaluate_sets;
  std::string until = "3d";
  std::vector<StudyAxis> axes;
  std::string design = "grid";   // or "one_at_a_time"
  Json center = Json::object();  // one_at_a_time: axis path -> centre value (every axis)
  StudySampling sampling;

  // What a sweep folder keeps of its study (OUT/study.json) for summaries:
  // name, file, design, centre and the axis paths with their values.
  Json Describe() const;
};

Study ReadStudy(const std::filesystem::path& file);
Study StudyFromJson(const Json& j, const std::filesystem::path& file);

// One point of a sweep: a capture (scene, seed, scene options) and a
// reconstruction config (base config plus `recon_sets`).
struct SweepPoint {
  int64_t index = 0;        // position in the study's fixed order
  std::string config_hash;  // over scene, seed and every option: unique per point
  std::string capture_key;  // shared by points with the same capture
  std::filesystem::path scene;
  int64_t seed = 0;
  Json options = Json::object();        // dotted path -> value (recon), in axis order
  Json scene_options = Json::object();  // dotted path -> value (simulator, without "scene.")
  std::string split;                    // the scene's split, or empty
  std::filesystem::path config_file;    // the "config" axis's file, or empty

  // The reconstruct --config files of the point, in order: the command's,
  // the study's base_config, the "config" axis's.
  std::vector<std::filesystem::path> ConfigFiles(const Study& study) const;

  // "key=value" assignments for --set (values as JSON text).
  std::vector<std::string> ReconSets(const Study& study) const;
  std::vector<std::string> SceneSets() const;
};

std::vector<SweepPoint> ExpandStudy(const Study& study);

// The axis that compares configuration files.
inline constexpr char kConfigAxis[] = "config";

struct Split {
  std::filesystem::path file;  // absolute
  std::string name;
  std::vector<std::string> scene_names;
  std::vector<std::filesystem::path> scenes;  // absolute, one per name
};
Split ReadSplit(const std::filesystem::path& file);

// A 128-bit hex digest of a string (two independent 64-bit hashes); used for
// config hashes and capture keys. Stable across machines and versions.
std::string HashHex(const std::string& bytes);

}  // namespace hairlab
