#include "core/options.h"

#include <algorithm>

#include "core/log.h"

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

namespace {

// The node at dotted `path` under `root` (nullptr when absent); `parent` and
// `leaf` give where it hangs.
Json* FindPath(Json* root, const std::string& path, Json** parent, std::string* leaf) {
  Json* node = root;
  *parent = nullptr;
  size_t start = 0;
  while (true) {
    const size_t dot = path.find('.', start);
    const std::string part = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (!node->is_object()) return nullptr;
    auto it = node->find(part);
    if (it == node->end()) return nullptr;
    *parent = node;
    *leaf = part;
    if (dot == std::string::npos) return &*it;
    node = &*it;
    start = dot + 1;
  }
}

void WarnRenamed(const std::string& where, const std::string& from, const std::string& to) {
  LogWarning(where, ": option '", from, "' is deprecated; use '", to, "'");
}

}  // namespace

void MoveRenamedOptions(Json* json, const RenamedOption* renamed, size_t count,
                        const std::string& where) {
  if (!json->is_object()) return;  // the typed loader reports it
  for (size_t i = 0; i < count; ++i) {
    Json* parent = nullptr;
    std::string leaf;
    Json* old_node = FindPath(json, renamed[i].from, &parent, &leaf);
    if (old_node == nullptr) continue;
    Json value = *old_node;
    parent->erase(leaf);
    Json* new_parent = nullptr;
    std::string new_leaf;
    if (FindPath(json, renamed[i].to, &new_parent, &new_leaf) != nullptr)
      Fail(where, ": options '", renamed[i].from, "' (deprecated) and '", renamed[i].to,
           "' are both given; keep '", renamed[i].to, "'");
    WarnRenamed(where, renamed[i].from, renamed[i].to);
    // Create the new path's parents as objects.
    Json* node = json;
    const std::string to = renamed[i].to;
    size_t start = 0;
    while (true) {
      const size_t dot = to.find('.', start);
      const std::string part = to.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
      if (dot == std::string::npos) {
        (*node)[part] = value;
        break;
      }
      if (!node->contains(part)) (*node)[part] = Json::object();
      node = &(*node)[part];
      start = dot + 1;
    }
  }
}

std::string RenamedOptionPath(const std::string& dotted, const RenamedOption* renamed,
                              size_t count, const std::string& where) {
  for (size_t i = 0; i < count; ++i) {
    const std::string from = renamed[i].from;
    if (dotted == from || dotted.rfind(from + ".", 0) == 0) {
      const std::string now = renamed[i].to + dotted.substr(from.size());
      WarnRenamed(where, dotted, now);
      return now;
    }
  }
  return dotted;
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
