#include "core/options.h"

#include <algorithm>

namespace hairlab {
namespace {

size_t Levenshtein(std::string_view a, std::string_view b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

}  // namespace

std::vector<std::string> ClosestNames(std::string_view wanted,
                                      const std::vector<std::string>& candidates,
                                      size_t max_count) {
  std::vector<std::pair<size_t, std::string>> scored;
  for (const auto& c : candidates) scored.emplace_back(Levenshtein(wanted, c), c);
  std::stable_sort(scored.begin(), scored.end(),
                   [](const auto& x, const auto& y) { return x.first < y.first; });
  std::vector<std::string> out;
  for (size_t i = 0; i < scored.size() && i < max_count; ++i) out.push_back(scored[i].second);
  return out;
}

std::string JoinPath(const std::string& prefix, const std::string& name) {
  return prefix.empty() ? name : prefix + "." + name;
}

void FailUnknownKey(const std::string& key, const std::string& path,
                    const std::vector<std::string>& valid, const std::string& where) {
  std::string list;
  for (const auto& n : ClosestNames(key, valid, valid.size())) list += (list.empty() ? "" : ", ") + n;
  Fail(where, ": unknown option '", JoinPath(path, key), "'; valid keys",
       path.empty() ? "" : " of '" + path + "'", " (closest first): ", list);
}

Json ParseSetValue(const std::string& text) {
  try {
    return Json::parse(text);
  } catch (const nlohmann::json::exception&) {
    // Not JSON, or a number beyond a double (out_of_range, "7e600"): a plain
    // string, which a numeric option then refuses by name.
    return Json(text);
  }
}

std::string JsonTypeName(const Json& value) {
  switch (value.type()) {
    case Json::value_t::null: return "null";
    case Json::value_t::boolean: return "a boolean";
    case Json::value_t::number_integer:
    case Json::value_t::number_unsigned: return "an integer";
    case Json::value_t::number_float: return "a number";
    case Json::value_t::string: return "a string";
    case Json::value_t::array: return "a list";
    case Json::value_t::object: return "an object";
    default: return "a value";
  }
}

void SplitAssignment(const std::string& assignment, std::string* key, std::string* value) {
  const size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    Fail("--set expects dotted.key=value, got '", assignment, "'");
  *key = assignment.substr(0, eq);
  *value = assignment.substr(eq + 1);
}

void SetJsonPath(Json* root, const std::string& dotted, const Json& value, const std::string& where) {
  Json* node = root;
  std::string path;
  size_t start = 0;
  while (true) {
    const size_t dot = dotted.find('.', start);
    const std::string part = dotted.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (part.empty()) Fail(where, ": malformed option path '", dotted, "'");
    if (!node->is_object()) Fail(where, ": option '", path, "' has no sub-options (asked for '", dotted, "')");
    auto it = node->find(part);
    if (it == node->end()) {
      std::vector<std::string> valid;
      for (auto k = node->begin(); k != node->end(); ++k) valid.push_back(k.key());
      FailUnknownKey(part, path, valid, where);
    }
    path = JoinPath(path, part);
    if (dot == std::string::npos) {
      // A plain-string value for a numeric option ("abc") is reported by the
      // typed loader; a JSON-looking value keeps its JSON type.
      // A string option keeps the text as given (--set name=123).
      *it = (it->is_string() && !value.is_string()) ? Json(value.dump()) : value;
      return;
    }
    node = &*it;
    start = dot + 1;
  }
}

}  // namespace hairlab
