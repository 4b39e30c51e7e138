// Options structs with strict JSON loading, saving, and dotted overrides.
//
// A stage's options struct lists its fields once (defaults in-line, a comment
// saying where each default comes from):
//
//   struct OrientationOptions {
//     int num_orientations = 10;  // The paper's value (Section 4).
//     bool continuous = false;    // The paper quantizes; true removes it.
//     template <class V> void Fields(V& v) {
//       v("num_orientations", num_orientations, "Gabor orientations over [0, 180)");
//       v("continuous", continuous, "sub-bin orientation");
//     }
//     void Check() const;  // optional; throws Error naming the field
//   };
//
// and gets, from this header:
//   OptionsToJson(opts)                  the resolved options as JSON
//   OptionsFromJson(json, &opts, where)  strict: an unknown key is an error that
//                                        names `where` and lists the valid keys,
//                                        closest first (pbrt's ReportUnused lesson)
//   SetOption(&opts, "a.b=value")        the `--set` of every command and sweep axis
//   CheckOptions(opts)                   runs every nested Check(), prefixing the path
//   DescribeOptions(opts)                dotted path, default and doc of every field
//
// A struct whose options moved lists the old paths once,
//   static constexpr RenamedOption kRenamedOptions[] = {{"lift.streamlines", "streamlines"}};
// and the old path (in a JSON file or a --set) keeps working with a logged
// deprecation warning naming the new one.
//
// Field types: bool, integers, float, double, std::string, std::vector of those
// or of structs, std::array<double, N>, and nested structs with Fields().
// Nested structs appear as JSON objects and as dotted paths ("connect3d.a").
#pragma once

#include <array>
#include <iterator>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "core/error.h"
#include "core/json_io.h"

namespace hairlab {

namespace options_internal {

// Visitors used with T::Fields(). They take fields by reference; the const
// ones never write.
struct NameCollector {
  std::vector<std::string> names;
  template <class F>
  void operator()(const char* name, F&, const char* = "") { names.emplace_back(name); }
};

}  // namespace options_internal

template <class T>
concept HasFields = requires(T& t, options_internal::NameCollector& v) { t.Fields(v); };

template <class T>
concept HasCheck = requires(const T& t) { t.Check(); };

// An option path that moved: `from` is read as `to` (dotted paths).
struct RenamedOption {
  const char* from;
  const char* to;
};

template <class T>
concept HasRenamedOptions = requires { std::size(T::kRenamedOptions); };

// Names that are close to `wanted`, closest first (Levenshtein distance).
std::vector<std::string> ClosestNames(std::string_view wanted,
                                      const std::vector<std::string>& candidates,
                                      size_t max_count = 5);
[[noreturn]] void FailUnknownKey(const std::string& key, const std::string& path,
                                 const std::vector<std::string>& valid,
                                 const std::string& where);
std::string JoinPath(const std::string& prefix, const std::string& name);
// Parses the right side of `--set key=value`: JSON when it parses (numbers,
// true/false, null, lists, objects), otherwise a plain string.
Json ParseSetValue(const std::string& text);
std::string JsonTypeName(const Json& value);

namespace options_internal {

template <class T>
struct IsVector : std::false_type {};
template <class T, class A>
struct IsVector<std::vector<T, A>> : std::true_type {};
template <class T>
struct IsStdArray : std::false_type {};
template <class T, size_t N>
struct IsStdArray<std::array<T, N>> : std::true_type {};

template <class T>
Json ValueToJson(const T& value);

template <class T>
void ValueFromJson(const Json& j, T* value, const std::string& path, const std::string& where);

struct ToJsonVisitor {
  Json* out;
  template <class F>
  void operator()(const char* name, F& field, const char* = "") {
    (*out)[name] = ValueToJson(field);
  }
};

template <class T>
Json ValueToJson(const T& value) {
  if constexpr (HasFields<T>) {
    Json j = Json::object();
    ToJsonVisitor v{&j};
    const_cast<T&>(value).Fields(v);  // ToJsonVisitor never writes.
    return j;
  } else if constexpr (IsVector<T>::value || IsStdArray<T>::value) {
    Json j = Json::array();
    for (const auto& e : value) j.push_back(ValueToJson(e));
    return j;
  } else if constexpr (std::is_floating_point_v<T>) {
    // JSON has no NaN or infinity; options never hold them (Check rejects).
    return std::isfinite(value) ? Json(value) : Json(nullptr);
  } else {
    return Json(value);
  }
}

template <class T>
struct FromJsonVisitor {
  const Json* in;
  const std::string* prefix;
  const std::string* where;
  template <class F>
  void operator()(const char* name, F& field, const char* = "") {
    auto it = in->find(name);
    if (it != in->end()) ValueFromJson(*it, &field, JoinPath(*prefix, name), *where);
  }
};

template <class T>
void ValueFromJson(const Json& j, T* value, const std::string& path, const std::string& where) {
  auto type_error = [&](const char* expected) {
    // replace: a --set string need not be valid UTF-8, and dump() would throw.
    Fail(where, ": option '", path, "' expects ", expected, ", got ", JsonTypeName(j), " ",
         j.dump(-1, ' ', false, Json::error_handler_t::replace));
  };
  if constexpr (HasFields<T>) {
    if (!j.is_object()) type_error("an object");
    NameCollector names;
    value->Fields(names);
    for (auto it = j.begin(); it != j.end(); ++it) {
      bool known = false;
      for (const auto& n : names.names) known = known || n == it.key();
      if (!known) FailUnknownKey(it.key(), path, names.names, where);
    }
    FromJsonVisitor<T> v{&j, &path, &where};
    value->Fields(v);
  } else if constexpr (std::is_same_v<T, bool>) {
    if (!j.is_boolean()) type_error("true or false");
    *value = j.get<bool>();
  } else if constexpr (std::is_integral_v<T>) {
    using Limits = std::numeric_limits<T>;
    if (j.is_number_unsigned()) {
      const uint64_t u = j.get<uint64_t>();
      if (u > static_cast<uint64_t>(Limits::max())) type_error("an integer in range");
      *value = static_cast<T>(u);
    } else if (j.is_number_integer()) {
      const int64_t v = j.get<int64_t>();
      if (v < static_cast<int64_t>(Limits::min()) ||
          (v > 0 && static_cast<uint64_t>(v) > static_cast<uint64_t>(Limits::max())))
        type_error(std::is_unsigned_v<T> ? "a non-negative integer in range" : "an integer in range");
      *value = static_cast<T>(v);
    } else if (j.is_number_float() && std::floor(j.get<double>()) == j.get<double>() &&
               std::abs(j.get<double>()) < 9e15) {
      // Accept 3.0 (as a sweep's range may write it) but not 3.5.
      ValueFromJson(Json(static_cast<int64_t>(j.get<double>())), value, path, where);
    } else {
      type_error("an integer");
    }
  } else if constexpr (std::is_floating_point_v<T>) {
    if (!j.is_number()) type_error("a number");
    const double v = j.get<double>();
    if (!std::isfinite(v)) type_error("a finite number");
    *value = static_cast<T>(v);
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!j.is_string()) type_error("a string");
    *value = j.get<std::string>();
  } else if constexpr (IsVector<T>::value) {
    if (!j.is_array()) type_error("a list");
    T out;
    out.resize(j.size());
    for (size_t i = 0; i < j.size(); ++i)
      ValueFromJson(j[i], &out[i], StrCat(path, "[", i, "]"), where);
    *value = std::move(out);
  } else if constexpr (IsStdArray<T>::value) {
    if (!j.is_array() || j.size() != value->size())
      type_error(StrCat("a list of ", value->size(), " numbers").c_str());
    for (size_t i = 0; i < value->size(); ++i)
      ValueFromJson(j[i], &(*value)[i], StrCat(path, "[", i, "]"), where);
  } else {
    static_assert(sizeof(T) == 0, "unsupported option field type");
  }
}

struct CheckVisitor {
  std::string prefix;
  template <class F>
  void operator()(const char* name, F& field, const char* = "");
};

template <class T>
void CheckValue(const T& value, const std::string& path) {
  if constexpr (HasFields<T>) {
    if constexpr (HasCheck<T>) {
      try {
        value.Check();
      } catch (const Error& e) {
        if (path.empty()) throw;
        Fail("option '", path, "': ", e.what());
      }
    }
    CheckVisitor v{path};
    const_cast<T&>(value).Fields(v);  // CheckVisitor never writes.
  } else if constexpr (IsVector<T>::value) {
    for (size_t i = 0; i < value.size(); ++i) CheckValue(value[i], StrCat(path, "[", i, "]"));
  }
}

template <class F>
void CheckVisitor::operator()(const char* name, F& field, const char*) {
  CheckValue(field, JoinPath(prefix, name));
}

struct DescribeVisitor {
  std::string prefix;
  std::vector<std::array<std::string, 3>>* rows;
  template <class F>
  void operator()(const char* name, F& field, const char* doc = "") {
    const std::string path = JoinPath(prefix, name);
    if constexpr (HasFields<F>) {
      DescribeVisitor v{path, rows};
      field.Fields(v);
    } else {
      rows->push_back({path, ValueToJson(field).dump(), doc});
    }
  }
};

}  // namespace options_internal

template <HasFields T>
Json OptionsToJson(const T& options) {
  return options_internal::ValueToJson(options);
}

// Moves every renamed path of `json` (an options object) to its new place,
// warning once per path; both given is an error.
void MoveRenamedOptions(Json* json, const RenamedOption* renamed, size_t count,
                        const std::string& where);
// The dotted path a --set key stands for (with a warning when it is renamed).
std::string RenamedOptionPath(const std::string& dotted, const RenamedOption* renamed,
                              size_t count, const std::string& where);

// Loads `json` over the current values (keys absent from `json` keep them).
template <HasFields T>
void OptionsFromJson(const Json& json, T* options, const std::string& where) {
  if constexpr (HasRenamedOptions<T>) {
    Json moved = json;
    MoveRenamedOptions(&moved, T::kRenamedOptions, std::size(T::kRenamedOptions), where);
    options_internal::ValueFromJson(moved, options, "", where);
  } else {
    options_internal::ValueFromJson(json, options, "", where);
  }
}

template <HasFields T>
void CheckOptions(const T& options) {
  options_internal::CheckValue(options, "");
}

// Sets one dotted path to a value (the JSON of it, or a plain string):
// SetOptionValue(&opts, "connect3d.a", Json(5.0), "--set").
void SetJsonPath(Json* root, const std::string& dotted, const Json& value, const std::string& where);

template <HasFields T>
void SetOptionValue(T* options, const std::string& dotted, const Json& value,
                    const std::string& where = "--set") {
  Json j = OptionsToJson(*options);
  if constexpr (HasRenamedOptions<T>) {
    SetJsonPath(&j, RenamedOptionPath(dotted, T::kRenamedOptions, std::size(T::kRenamedOptions), where),
                value, where);
  } else {
    SetJsonPath(&j, dotted, value, where);
  }
  OptionsFromJson(j, options, where);
}

// `assignment` is "dotted.key=value", as given to --set.
void SplitAssignment(const std::string& assignment, std::string* key, std::string* value);

template <HasFields T>
void SetOption(T* options, const std::string& assignment) {
  std::string key, value;
  SplitAssignment(assignment, &key, &value);
  SetOptionValue(options, key, ParseSetValue(value), StrCat("--set ", assignment));
}

// Every leaf option: {dotted path, default as JSON, doc}.
template <HasFields T>
std::vector<std::array<std::string, 3>> DescribeOptions(const T& options) {
  std::vector<std::array<std::string, 3>> rows;
  options_internal::DescribeVisitor v{"", &rows};
  const_cast<T&>(options).Fields(v);  // DescribeVisitor never writes.
  return rows;
}

// Applies the command line's --config files (in order), then its --set
// assignments (in order), then checks. The usual entry point for commands.
template <HasFields T>
void ResolveOptions(T* options, const std::vector<std::string>& config_files,
                    const std::vector<std::string>& assignments) {
  for (const auto& file : config_files) OptionsFromJson(ReadJsonFile(file), options, file);
  for (const auto& a : assignments) SetOption(options, a);
  CheckOptions(*options);
}

// Check() helpers: "must be in [1, 180], got 0".
template <class T>
void CheckRange(const char* name, T value, T lo, T hi) {
  if (!(value >= lo && value <= hi)) Fail(name, " must be in [", lo, ", ", hi, "], got ", value);
}
template <class T>
void CheckPositive(const char* name, T value) {
  if (!(value > 0)) Fail(name, " must be positive, got ", value);
}

}  // namespace hairlab
