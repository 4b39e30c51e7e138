#include "eval/regress.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/error.h"
#include "core/options.h"

namespace fs = std::filesystem;

namespace hairlab {

Baseline ReadBaseline(const fs::path& file) {
  const Json j = ReadJsonFile(file);
  const std::string where = file.string();
  if (!j.is_object()) Fail(where, ": expected a JSON object");
  const std::vector<std::string> valid = {"format", "version", "scene", "seed", "set", "until", "metrics"};
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::find(valid.begin(), valid.end(), it.key()) == valid.end()) FailUnknownKey(it.key(), "", valid, where);
  if (j.value("format", "") != "hairlab.baseline") Fail(where, ": 'format' must be \"hairlab.baseline\"");
  if (j.value("version", 0) != 1) Fail(where, ": 'version' must be 1");
  // The run part is a study of one scene and one seed.
  Json study = Json::object();
  study["scenes"] = Json::array({JsonAt(j, "scene", where)});
  study["seeds"] = Json::array({JsonAt(j, "seed", where)});
  if (j.contains("set")) study["set"] = j["set"];
  if (j.contains("until")) study["until"] = j["until"];
  Baseline b;
  b.file = fs::absolute(file);
  b.study = StudyFromJson(study, file);
  const Json& metrics = JsonAt(j, "metrics", where);
  if (!metrics.is_object() || metrics.empty()) Fail(where, ": 'metrics' must be a non-empty object");
  for (auto it = metrics.begin(); it != metrics.end(); ++it) {
    const std::string w = where + ": metrics." + it.key();
    const Json& m = it.value();
    if (!m.is_object() || !m.contains("value") || !m.contains("tolerance"))
      Fail(w, ": expected {\"value\": number or null, \"tolerance\": number}");
    if (!m["value"].is_null() && !m["value"].is_number()) Fail(w, ".value: expected a number or null");
    const double tol = JsonNumber(m["tolerance"], w + ".tolerance");
    if (!(tol >= 0)) Fail(w, ".tolerance must be >= 0, got ", tol);
    b.metrics.push_back({it.key(), m["value"], tol});
  }
  return b;
}

void UpdateBaseline(const Baseline& baseline, const Json& row) {
  Json j = ReadJsonFile(baseline.file);
  for (const auto& m : baseline.metrics) {
    j["metrics"][m.key]["value"] = row.contains(m.key) ? row[m.key] : Json(nullptr);
  }
  WriteJsonFile(baseline.file, j);
}

std::vector<RegressionLine> CompareToBaseline(const Baseline& baseline, const Json& row) {
  std::vector<RegressionLine> lines;
  for (const auto& m : baseline.metrics) {
    RegressionLine line;
    line.key = m.key;
    line.old_value = m.value;
    line.new_value = row.contains(m.key) ? row[m.key] : Json(nullptr);
    line.tolerance = m.tolerance;
    if (line.old_value.is_null() || line.new_value.is_null()) {
      line.moved = line.old_value.is_null() != line.new_value.is_null();
    } else {
      const double delta = line.new_value.get<double>() - line.old_value.get<double>();
      line.moved = !(std::abs(delta) <= m.tolerance);
    }
    lines.push_back(line);
  }
  return lines;
}

std::string FormatRegression(const std::vector<RegressionLine>& lines) {
  std::ostringstream os;
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%-44s %10s %10s %10s %8s  %s\n", "metric", "old", "new", "delta", "tol", "");
  os << buf;
  auto num = [](const Json& v) { return v.is_null() ? std::string("null") : StrCat(v.get<double>()); };
  for (const auto& l : lines) {
    std::string delta = "-";
    if (!l.old_value.is_null() && !l.new_value.is_null())
      delta = StrCat(l.new_value.get<double>() - l.old_value.get<double>());
    std::snprintf(buf, sizeof(buf), "%-44s %10.10s %10.10s %10.10s %8g  %s\n", l.key.c_str(),
                  num(l.old_value).c_str(), num(l.new_value).c_str(), delta.c_str(), l.tolerance,
                  l.moved ? "MOVED" : "ok");
    os << buf;
  }
  return os.str();
}

}  // namespace hairlab
