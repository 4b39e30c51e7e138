#include "eval/study.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.h"
#include "core/fs.h"
#include "core/options.h"
#include "core/rng.h"
#include "core/simulator_version.h"

namespace fs = std::filesystem;

namespace hairlab {
namespace {

void CheckKeys(const Json& object, const std::vector<std::string>& valid, const std::string& path,
               const std::string& where) {
  if (!object.is_object())
    Fail(where, ": '", path.empty() ? "the study" : path, "' must be an object");
  for (auto it = object.begin(); it != object.end(); ++it) {
    if (std::find(valid.begin(), valid.end(), it.key()) == valid.end())
      FailUnknownKey(it.key(), path, valid, where);
  }
}

fs::path Resolve(const fs::path& base_dir, const std::string& p) {
  const fs::path path(p);
  return fs::weakly_canonical(path.is_absolute() ? path : base_dir / path);
}

std::vector<Json> AxisValues(const Json& spec, const std::string& path, const std::string& where) {
  const std::string name = "axes." + path;
  if (spec.is_array()) {
    if (spec.empty()) Fail(where, ": '", name, "' has no values");
    return std::vector<Json>(spec.begin(), spec.end());
  }
  if (!spec.is_object())
    Fail(where, ": '", name,
         "' must be a list of values or {\"from\", \"to\", \"step\"|\"count\"}");
  CheckKeys(spec, {"from", "to", "step", "count"}, name, where);
  const double from =
      JsonNumber(JsonAt(spec, "from", where + " " + name), where + " " + name + ".from");
  const double to = JsonNumber(JsonAt(spec, "to", where + " " + name), where + " " + name + ".to");
  const bool integers = spec["from"].is_number_integer() && spec["to"].is_number_integer() &&
                        (!spec.contains("step") || spec["step"].is_number_integer());
  std::vector<Json> values;
  if (spec.contains("step") == spec.contains("count"))
    Fail(where, ": '", name, "' needs exactly one of \"step\" and \"count\"");
  if (spec.contains("step")) {
    const double step = JsonNumber(spec["step"], where + " " + name + ".step");
    if (!(step > 0)) Fail(where, ": '", name, ".step' must be positive, got ", step);
    const double n = std::floor((to - from) / step + 1e-9) + 1;
    if (!(n >= 1 && n <= 100000))
      Fail(where, ": '", name, "' gives ", n, " values; expected 1..100000");
    for (int64_t i = 0; i < static_cast<int64_t>(n); ++i) {
      const double v = from + i * step;
      values.push_back(integers ? Json(static_cast<int64_t>(std::llround(v))) : Json(v));
    }
  } else {
    const int64_t count = JsonInt(spec["count"], where + " " + name + ".count");
    if (count < 1 || count > 100000)
      Fail(where, ": '", name, ".count' must be in [1, 100000], got ", count);
    for (int64_t i = 0; i < count; ++i) {
      const double v = count == 1 ? from : from + (to - from) * i / (count - 1);
      values.push_back(Json(v));
    }
  }
  return values;
}

void SortedDump(const Json& j, std::string* out) {
  // Canonical text: object keys sorted, so the hash does not depend on the
  // order a study lists its axes in.
  if (j.is_object()) {
    std::vector<std::string> keys;
    for (auto it = j.begin(); it != j.end(); ++it) keys.push_back(it.key());
    std::sort(keys.begin(), keys.end());
    *out += "{";
    for (size_t i = 0; i < keys.size(); ++i) {
      if (i) *out += ",";
      *out += Json(keys[i]).dump();
      *out += ":";
      SortedDump(j[keys[i]], out);
    }
    *out += "}";
  } else if (j.is_array()) {
    *out += "[";
    for (size_t i = 0; i < j.size(); ++i) {
      if (i) *out += ",";
      SortedDump(j[i], out);
    }
    *out += "]";
  } else {
    *out += j.dump();
  }
}

std::string Canonical(const Json& j) {
  std::string s;
  SortedDump(j, &s);
  return s;
}

// The file of a "config" axis value ("default": none).
fs::path ConfigAxisFile(const Study& study, const Json& value) {
  const std::string v = value.get<std::string>();
  if (v == "default") return {};
  return Resolve(study.file.parent_path(), v);
}

std::string ConfigAxisName(const Json& value) {
  const std::string v = value.get<std::string>();
  return v == "default" ? v : fs::path(v).stem().string();
}

// The canonical text of config files, for hashes (a changed file is a new point).
Json ConfigTexts(const std::vector<fs::path>& files) {
  Json texts = Json::array();
  for (const auto& f : files) texts.push_back(Canonical(ReadJsonFile(f)));
  return texts;
}

}  // namespace

Split ReadSplit(const fs::path& file) {
  const std::string where = file.string();
  const Json j = ReadJsonFile(file);
  CheckKeys(j, {"format", "version", "name", "scene_dir", "scenes"}, "", where);
  if (j.contains("format") && j["format"] != "hairlab.split")
    Fail(where, ": 'format' must be \"hairlab.split\", got ", j["format"].dump());
  if (j.contains("version") && j["version"] != 1)
    Fail(where, ": 'version' ", j["version"].dump(),
         " is not supported (this hairlab reads version 1)");
  Split split;
  split.file = fs::absolute(file);
  split.name = j.contains("name") ? JsonString(j["name"], where + ": name") : file.stem().string();
  const fs::path dir = Resolve(split.file.parent_path(),
                               JsonString(JsonAt(j, "scene_dir", where), where + ": scene_dir"));
  const Json& scenes = JsonAt(j, "scenes", where);
  if (!scenes.is_array() || scenes.empty())
    Fail(where, ": 'scenes' must be a non-empty list of scene names");
  for (size_t i = 0; i < scenes.size(); ++i) {
    const std::string name = JsonString(scenes[i], StrCat(where, ": scenes[", i, "]"));
    if (name.empty() || name.find('/') != std::string::npos)
      Fail(where, ": scenes[", i, "] '", name, "' is not a scene name (scene_dir/NAME.json)");
    if (std::find(split.scene_names.begin(), split.scene_names.end(), name) !=
        split.scene_names.end())
      Fail(where, ": scene '", name, "' is listed twice");
    split.scene_names.push_back(name);
    split.scenes.push_back(dir / (name + ".json"));
  }
  return split;
}

std::vector<fs::path> SweepPoint::ConfigFiles(const Study& study) const {
  std::vector<fs::path> files = study.command_configs;
  if (!study.base_config.empty()) files.push_back(study.base_config);
  if (!config_file.empty()) files.push_back(config_file);
  return files;
}

std::vector<std::string> LinkedAxisPaths(const std::string& axis) {
  std::vector<std::string> paths;
  size_t start = 0;
  for (size_t plus; (plus = axis.find('+', start)) != std::string::npos; start = plus + 1)
    paths.push_back(axis.substr(start, plus - start));
  paths.push_back(axis.substr(start));
  return paths;
}

std::string HashHex(const std::string& bytes) {
  uint64_t fnv = 0xcbf29ce484222325ull;
  for (unsigned char c : bytes) fnv = (fnv ^ c) * 0x100000001b3ull;
  uint64_t mixed = 0x8f1bbcdcbfa53e0bull;
  for (size_t i = 0; i < bytes.size(); i += 8) {
    uint64_t word = 0;
    for (size_t k = 0; k < 8 && i + k < bytes.size(); ++k)
      word |= static_cast<uint64_t>(static_cast<unsigned char>(bytes[i + k])) << (8 * k);
    mixed = MixSeed(mixed, {word, i});
  }
  mixed = MixSeed(mixed, {bytes.size()});
  char text[33];
  std::snprintf(text, sizeof(text), "%016llx%016llx", static_cast<unsigned long long>(fnv),
                static_cast<unsigned long long>(mixed));
  return text;
}

Study StudyFromJson(const Json& j, const fs::path& file) {
  const std::string where = file.string();
  CheckKeys(j,
            {"format", "version", "name", "scenes", "splits", "seeds", "base_config", "set",
             "evaluate_set", "until", "axes", "design", "center", "sampling"},
            "", where);
  if (j.contains("format") && j["format"] != "hairlab.study")
    Fail(where, ": 'format' must be \"hairlab.study\", got ", j["format"].dump());
  if (j.contains("version") && j["version"] != 1)
    Fail(where, ": 'version' ", j["version"].dump(),
         " is not supported (this hairlab reads version 1)");
  Study study;
  study.file = fs::absolute(file);
  const fs::path base = study.file.parent_path();
  study.name = j.contains("name") ? JsonString(j["name"], where + ": name") : file.stem().string();

  if (!j.contains("scenes") && !j.contains("splits"))
    Fail(where, ": needs 'scenes' (scene files) or 'splits' (split names), or both");
  auto add_scene = [&](const fs::path& scene, const std::string& split) {
    if (std::find(study.scenes.begin(), study.scenes.end(), scene) != study.scenes.end())
      Fail(where, ": scene ", scene.string(), " is listed twice",
           split.empty() ? "" : StrCat(" (again in split '", split, "')"));
    study.scenes.push_back(scene);
    study.scene_splits.push_back(split);
  };
  if (j.contains("scenes")) {
    const Json& scenes = j["scenes"];
    if (!scenes.is_array() || scenes.empty())
      Fail(where, ": 'scenes' must be a non-empty list of scene files");
    for (size_t i = 0; i < scenes.size(); ++i)
      add_scene(Resolve(base, JsonString(scenes[i], StrCat(where, ": scenes[", i, "]"))), "");
  }
  if (j.contains("splits")) {
    const Json& splits = j["splits"];
    if (!splits.is_array() || splits.empty())
      Fail(where, ": 'splits' must be a non-empty list of split names (e.g. [\"tune\"])");
    for (size_t i = 0; i < splits.size(); ++i) {
      const std::string name = JsonString(splits[i], StrCat(where, ": splits[", i, "]"));
      const bool is_path = name.size() > 5 && name.substr(name.size() - 5) == ".json";
      const fs::path file = is_path ? Resolve(base, name) : Resolve(base, "../splits/" + name + ".json");
      std::error_code ec;
      if (!fs::is_regular_file(file, ec))
        Fail(where, ": splits[", i, "] '", name, "': no split file ", file.string());
      const Split split = ReadSplit(file);
      for (const auto& scene : split.scenes) add_scene(scene, split.name);
    }
  }

  const Json& seeds = JsonAt(j, "seeds", where);
  if (!seeds.is_array() || seeds.empty())
    Fail(where, ": 'seeds' must be a non-empty list of integers");
  for (size_t i = 0; i < seeds.size(); ++i) {
    const int64_t s = JsonInt(seeds[i], StrCat(where, ": seeds[", i, "]"));
    if (s < 0) Fail(where, ": seeds[", i, "] must be non-negative, got ", s);
    study.seeds.push_back(s);
  }

  if (j.contains("base_config"))
    study.base_config = Resolve(base, JsonString(j["base_config"], where + ": base_config"));
  if (j.contains("set")) {
    if (!j["set"].is_array()) Fail(where, ": 'set' must be a list of \"key=value\" strings");
    for (const auto& s : j["set"]) {
      std::string key, value;
      SplitAssignment(JsonString(s, where + ": set"), &key, &value);
      study.sets.push_back(s.get<std::string>());
    }
  }
  if (j.contains("evaluate_set")) {
    if (!j["evaluate_set"].is_array())
      Fail(where, ": 'evaluate_set' must be a list of \"key=value\" strings");
    for (const auto& s : j["evaluate_set"]) {
      std::string key, value;
      SplitAssignment(JsonString(s, where + ": evaluate_set"), &key, &value);
      study.evaluate_sets.push_back(s.get<std::string>());
    }
  }
  if (j.contains("until")) {
    study.until = JsonString(j["until"], where + ": until");
    if (study.until != "2d" && study.until != "3d")
      Fail(where, ": 'until' must be \"2d\" or \"3d\", got \"", study.until, "\"");
  }
  if (j.contains("axes")) {
    const Json& axes = j["axes"];
    if (!axes.is_object()) Fail(where, ": 'axes' must be an object: dotted path -> values");
    for (auto it = axes.begin(); it != axes.end(); ++it) {
      const std::vector<std::string> paths = LinkedAxisPaths(it.key());
      for (const std::string& path : paths)
        if (path.empty() || path.front() == '.' || path.back() == '.')
          Fail(where, ": axis '", it.key(), "' is not a dotted option path",
               paths.size() > 1 ? " (or several joined by '+')" : "");
      std::vector<Json> values = AxisValues(it.value(), it.key(), where);
      if (it.key() == kConfigAxis) {
        std::vector<std::string> names;
        for (const Json& v : values) {
          if (!v.is_string() || v.get<std::string>().empty())
            Fail(where, ": every value of the axis 'config' must be a config file (relative to "
                        "the study file) or \"default\"; got ", v.dump());
          const std::string name = ConfigAxisName(v);
          if (std::find(names.begin(), names.end(), name) != names.end())
            Fail(where, ": the axis 'config' has two values named '", name,
                 "' (file stems must differ)");
          names.push_back(name);
        }
      } else if (std::find(paths.begin(), paths.end(), kConfigAxis) != paths.end()) {
        Fail(where, ": the axis 'config' cannot be linked with other axes");
      }
      if (paths.size() > 1)
        for (const Json& v : values)
          if (!v.is_array() || v.size() != paths.size())
            Fail(where, ": every value of the linked axis '", it.key(), "' must be a list of ",
                 paths.size(), " values, one per path; got ", v.dump());
      study.axes.push_back({it.key(), std::move(values)});
    }
  }
  if (j.contains("design")) {
    study.design = JsonString(j["design"], where + ": design");
    if (study.design != "grid" && study.design != "one_at_a_time")
      Fail(where, ": 'design' must be \"grid\" or \"one_at_a_time\", got \"", study.design, "\"");
  }
  if (j.contains("center")) {
    if (study.design != "one_at_a_time")
      Fail(where, ": 'center' needs \"design\": \"one_at_a_time\"");
    const Json& c = j["center"];
    if (!c.is_object()) Fail(where, ": 'center' must be an object: axis path -> value");
    for (auto it = c.begin(); it != c.end(); ++it) {
      const auto axis = std::find_if(study.axes.begin(), study.axes.end(),
                                     [&](const StudyAxis& a) { return a.path == it.key(); });
      if (axis == study.axes.end())
        Fail(where, ": 'center." + it.key() + "' is not one of the axes");
      if (std::find(axis->values.begin(), axis->values.end(), it.value()) == axis->values.end())
        Fail(where, ": 'center." + it.key() + "' = ", it.value().dump(),
             " is not one of the axis's values");
      study.center[it.key()] = it.value();
    }
  }
  if (study.design == "one_at_a_time") {
    if (study.axes.empty()) Fail(where, ": 'design' \"one_at_a_time\" needs 'axes'");
    for (const auto& a : study.axes)
      if (!study.center.contains(a.path)) study.center[a.path] = a.values.front();
  }
  if (j.contains("sampling")) {
    const Json& s = j["sampling"];
    CheckKeys(s, {"method", "count", "seed", "ranges"}, "sampling", where);
    study.sampling.method =
        JsonString(JsonAt(s, "method", where + ": sampling"), where + ": sampling.method");
    if (study.sampling.method != "random" && study.sampling.method != "latin_hypercube")
      Fail(where, ": 'sampling.method' must be \"random\" or \"latin_hypercube\", got \"",
           study.sampling.method, "\"");
    study.sampling.count = static_cast<int>(
        JsonInt(JsonAt(s, "count", where + ": sampling"), where + ": sampling.count"));
    if (study.sampling.count < 1 || study.sampling.count > 1000000)
      Fail(where, ": 'sampling.count' must be in [1, 1000000], got ", study.sampling.count);
    if (s.contains("seed"))
      study.sampling.seed = static_cast<uint64_t>(JsonInt(s["seed"], where + ": sampling.seed"));
    const Json& ranges = JsonAt(s, "ranges", where + ": sampling");
    if (!ranges.is_object() || ranges.empty())
      Fail(where, ": 'sampling.ranges' must be a non-empty object");
    for (auto it = ranges.begin(); it != ranges.end(); ++it) {
      SampledRange r;
      r.path = it.key();
      const std::string name = "sampling.ranges." + r.path;
      Json range = it.value();
      if (range.is_object()) {
        CheckKeys(range, {"range", "integer"}, name, where);
        if (range.contains("integer")) {
          if (!range["integer"].is_boolean())
            Fail(where, ": '", name, ".integer' must be true or false");
          r.integer = range["integer"].get<bool>();
        }
        range = JsonAt(range, "range", where + " " + name);
      }
      if (!range.is_array() || range.size() != 2)
        Fail(where, ": '", name, "' must be [lo, hi] or {\"range\": [lo, hi], \"integer\": true}");
      r.lo = JsonNumber(range[0], where + " " + name + "[0]");
      r.hi = JsonNumber(range[1], where + " " + name + "[1]");
      if (!(r.lo <= r.hi))
        Fail(where, ": '", name, "' must have lo <= hi, got [", r.lo, ", ", r.hi, "]");
      for (const auto& axis : study.axes)
        if (axis.path == r.path)
          Fail(where, ": '", r.path, "' is both a grid axis and a sampled range");
      study.sampling.ranges.push_back(r);
    }
  }
  return study;
}

Json Study::Describe() const {
  Json d;
  d["name"] = name;
  d["file"] = file.string();
  d["design"] = design;
  Json splits = Json::array();
  for (const auto& sp : scene_splits)
    if (!sp.empty() && std::find(splits.begin(), splits.end(), Json(sp)) == splits.end())
      splits.push_back(sp);
  d["splits"] = splits;
  d["evaluate_set"] = evaluate_sets;
  d["center"] = center;
  Json axes_json = Json::object();
  for (const auto& a : axes) axes_json[a.path] = a.values;
  d["axes"] = axes_json;
  Json sampled = Json::array();
  for (const auto& r : sampling.ranges) sampled.push_back(r.path);
  d["sampled"] = sampled;
  return d;
}

Study ReadStudy(const fs::path& file) { return StudyFromJson(ReadJsonFile(file), file); }

std::vector<std::string> SweepPoint::ReconSets(const Study& study) const {
  std::vector<std::string> sets = study.sets;
  for (auto it = options.begin(); it != options.end(); ++it)
    if (it.key() != kConfigAxis)
      sets.push_back(it.key() + "=" +
                   (it.value().is_string() ? it.value().get<std::string>() : it.value().dump()));
  return sets;
}

std::vector<std::string> SweepPoint::SceneSets() const {
  std::vector<std::string> sets;
  for (auto it = scene_options.begin(); it != scene_options.end(); ++it)
    sets.push_back(it.key() + "=" +
                   (it.value().is_string() ? it.value().get<std::string>() : it.value().dump()));
  return sets;
}

std::vector<SweepPoint> ExpandStudy(const Study& study) {
  // The samples of the random design, fixed by the sampling seed.
  std::vector<std::vector<Json>> samples;  // [sample][range]
  const auto& sampling = study.sampling;
  if (!sampling.method.empty()) {
    const int n = sampling.count;
    const size_t dims = sampling.ranges.size();
    samples.assign(n, std::vector<Json>(dims));
    for (size_t d = 0; d < dims; ++d) {
      const SampledRange& r = sampling.ranges[d];
      Rng rng(sampling.seed, {d});
      std::vector<int> strata(n);
      std::iota(strata.begin(), strata.end(), 0);
      if (sampling.method == "latin_hypercube") {
        // One sample per stratum in every dimension, strata shuffled per dimension.
        for (int i = n - 1; i > 0; --i) std::swap(strata[i], strata[rng.UniformInt(i + 1)]);
      }
      for (int i = 0; i < n; ++i) {
        const double u =
            sampling.method == "latin_hypercube" ? (strata[i] + rng.Uniform()) / n : rng.Uniform();
        const double v = r.lo + (r.hi - r.lo) * u;
        samples[i][d] =
            r.integer ? Json(static_cast<int64_t>(std::min(r.hi, std::floor(v + 0.5)))) : Json(v);
      }
    }
  } else {
    samples.emplace_back();
  }

  std::string base_config_text;
  if (!study.base_config.empty()) base_config_text = Canonical(ReadJsonFile(study.base_config));

  // The axis values of each design point: [design point][axis] -> value index.
  std::vector<std::vector<size_t>> picks;
  if (study.design == "one_at_a_time") {
    std::vector<size_t> centre(study.axes.size());
    for (size_t a = 0; a < study.axes.size(); ++a) {
      const auto& v = study.axes[a].values;
      centre[a] = static_cast<size_t>(
          std::find(v.begin(), v.end(), study.center[study.axes[a].path]) - v.begin());
    }
    picks.push_back(centre);
    for (size_t a = 0; a < study.axes.size(); ++a) {
      for (size_t i = 0; i < study.axes[a].values.size(); ++i) {
        if (i == centre[a]) continue;
        picks.push_back(centre);
        picks.back()[a] = i;
      }
    }
  } else {
    int64_t grid_size = 1;
    for (const auto& axis : study.axes) {
      grid_size *= static_cast<int64_t>(axis.values.size());
      if (grid_size > 10000000)
        Fail(study.file.string(), ": the study has more than 10 million points");
    }
    for (int64_t g = 0; g < grid_size; ++g) {
      int64_t rest = g;
      // The last axis varies fastest.
      std::vector<size_t> pick(study.axes.size());
      for (size_t a = study.axes.size(); a-- > 0;) {
        pick[a] = static_cast<size_t>(rest % static_cast<int64_t>(study.axes[a].values.size()));
        rest /= static_cast<int64_t>(study.axes[a].values.size());
      }
      picks.push_back(std::move(pick));
    }
  }
  const int64_t grid_size = static_cast<int64_t>(picks.size());
  if (grid_size * static_cast<int64_t>(samples.size() * study.scenes.size() * study.seeds.size()) >
      10000000)
    Fail(study.file.string(), ": the study has more than 10 million points");
  std::vector<SweepPoint> points;
  for (size_t scene_index = 0; scene_index < study.scenes.size(); ++scene_index) {
    const fs::path& scene = study.scenes[scene_index];
    std::error_code ec;
    if (!fs::is_regular_file(scene, ec))
      Fail(study.file.string(), ": scene ", scene.string(), " does not exist",
           study.scene_splits.size() > scene_index && !study.scene_splits[scene_index].empty()
               ? StrCat(" (listed in split '", study.scene_splits[scene_index], "')")
               : "");
    const std::string scene_text = Canonical(ReadJsonFile(scene));
    for (const int64_t seed : study.seeds) {
      for (int64_t g = 0; g < grid_size; ++g) {
        for (const auto& sample : samples) {
          SweepPoint p;
          p.index = static_cast<int64_t>(points.size());
          p.scene = scene;
          p.seed = seed;
          if (scene_index < study.scene_splits.size()) p.split = study.scene_splits[scene_index];
          auto put = [&](const std::string& path, const Json& value) {
            if (path == kConfigAxis) {
              p.options[path] = ConfigAxisName(value);
              p.config_file = ConfigAxisFile(study, value);
            } else if (path.rfind("scene.", 0) == 0)
              p.scene_options[path.substr(6)] = value;
            else
              p.options[path] = value;
          };
          const std::vector<size_t>& pick = picks[g];
          for (size_t a = 0; a < study.axes.size(); ++a) {
            const Json& value = study.axes[a].values[pick[a]];
            const std::vector<std::string> paths = LinkedAxisPaths(study.axes[a].path);
            if (paths.size() == 1) {
              put(paths[0], value);
            } else {
              for (size_t k = 0; k < paths.size(); ++k) put(paths[k], value[k]);
            }
          }
          for (size_t d = 0; d < sample.size(); ++d) put(sampling.ranges[d].path, sample[d]);

          Json capture;
          capture["scene_name"] = scene.filename().string();
          capture["scene"] = scene_text;
          capture["seed"] = seed;
          capture["scene_options"] = p.scene_options;
          capture["simulator_model"] = kSimulatorModelVersion;
          p.capture_key = HashHex(Canonical(capture));
          Json config = capture;
          config["base_config"] = base_config_text;
          config["set"] = study.sets;
          config["options"] = p.options;
          config["until"] = study.until;
          // Only when given, so the hashes of studies without it stay as they were.
          if (!study.evaluate_sets.empty()) config["evaluate_set"] = study.evaluate_sets;
          if (!study.command_configs.empty())
            config["command_configs"] = ConfigTexts(study.command_configs);
          if (!p.config_file.empty()) config["config_file"] = ConfigTexts({p.config_file});
          p.config_hash = HashHex(Canonical(config));
          points.push_back(std::move(p));
        }
      }
    }
  }
  return points;
}

}  // namespace hairlab
