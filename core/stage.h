// What every pipeline stage returns besides its result (Ceres'
// Solver::Summary habit): its name, whether it ran, its wall time, and typed
// counts listed once with the same Fields() visitor the options use
// (core/options.h):
//
//   struct MaskSummary : Summary<MaskSummary> {
//     MaskSummary() : Summary("mask") {}
//     int64_t pixels = 0;           // hair pixels
//     double threshold = 0;         // the threshold used
//     template <class V> void Fields(V& v) {
//       v("pixels", pixels, "hair pixels");
//       v("threshold", threshold, "the threshold used", Combine::kMax);
//     }
//   };
//
// and gets, from this header:
//   s.ToJson()        {"enabled": true, "seconds": 0.132, "pixels": 812345, ...}
//                     (what summary.json holds per stage)
//   s.BriefReport()   "mask: 0.132 s, pixels=812345, threshold=0.5"
//   s.FullReport()    one line per field with its doc
//   total += s        sums a sensor's summary into the total: counts add, a
//                     field declared Combine::kMax / kMin keeps the extreme
//                     (thresholds, errors), seconds add.
//
// A group of summaries (a struct whose Fields() lists summaries, as the 2D
// pipeline's) gets the same through SummaryJson(), AppendReports() and
// AddSummary(), so a whole sensor's or a whole run's summaries sum at once.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "core/json_io.h"

namespace hairlab {

// How a summary field combines when summaries are summed over sensors.
enum class Combine { kSum, kMax, kMin };

// The part every summary shares.
struct StageSummary {
  std::string name;
  bool enabled = true;
  double seconds = 0.0;
  // "orientation: 0.132 s" (a typed summary's BriefReport adds its fields)
  std::string BriefReport() const;
  // {"enabled": true, "seconds": 0.132} (a typed summary's adds its fields)
  Json ToJson() const;
};

namespace stage_internal {

// Formats a count the way BriefReport prints it (6 significant digits).
std::string FormatCount(double value);
std::string Header(const StageSummary& s);  // "mask: 0.132 s" or "mask: off"

struct ProbeVisitor {
  template <class F>
  void operator()(const char*, F&, const char* = "", Combine = Combine::kSum) {}
};

}  // namespace stage_internal

// A struct with summary Fields(): a stage summary or a group of them.
template <class T>
concept HasSummaryFields = requires(T& t, stage_internal::ProbeVisitor& v) { t.Fields(v); };
template <class T>
concept IsStageSummary = std::derived_from<T, StageSummary> && HasSummaryFields<T>;

namespace stage_internal {

template <class T>
Json FieldJson(const T& value) {
  if constexpr (std::is_floating_point_v<T>) {
    return std::isfinite(value) ? Json(value) : Json(nullptr);  // JSON has no NaN
  } else {
    static_assert(std::is_arithmetic_v<T>, "a summary field is a number or a bool");
    return Json(value);
  }
}

struct JsonVisitor {
  Json* out;
  template <class F>
  void operator()(const char* name, F& field, const char* = "", Combine = Combine::kSum);
};

struct BriefVisitor {
  std::string* out;
  template <class F>
  void operator()(const char* name, F& field, const char* = "", Combine = Combine::kSum) {
    *out += ", ";
    *out += name;
    *out += "=";
    *out += FormatCount(static_cast<double>(field));
  }
};

struct FullVisitor {
  std::string* out;
  template <class F>
  void operator()(const char* name, F& field, const char* doc = "", Combine = Combine::kSum) {
    std::string line = "  ";
    line += name;
    line += " = ";
    line += FormatCount(static_cast<double>(field));
    if (doc[0] != '\0') {
      if (line.size() < 40) line.resize(40, ' ');
      line += "  ";
      line += doc;
    }
    *out += line + "\n";
  }
};

struct LinesVisitor {
  std::string prefix;
  std::vector<std::string>* lines;
  template <class F>
  void operator()(const char* name, F& field, const char* = "", Combine = Combine::kSum);
};

// Collects the fields of `other` in order, for AddVisitor to pair with.
struct PointerVisitor {
  std::vector<const void*> fields;
  template <class F>
  void operator()(const char*, F& field, const char* = "", Combine = Combine::kSum) {
    fields.push_back(&field);
  }
};

struct AddVisitor {
  const std::vector<const void*>* other;
  size_t next = 0;
  template <class F>
  void operator()(const char*, F& field, const char* = "", Combine combine = Combine::kSum);
};

}  // namespace stage_internal

// The summary.json object of a stage summary ({"enabled", "seconds", fields})
// or of a group (an object of its members' objects).
template <HasSummaryFields T>
Json SummaryJson(const T& s) {
  Json j = Json::object();
  if constexpr (std::derived_from<T, StageSummary>) {
    j["enabled"] = s.enabled;
    j["seconds"] = s.seconds;
  }
  stage_internal::JsonVisitor v{&j};
  const_cast<T&>(s).Fields(v);  // JsonVisitor never writes.
  return j;
}

// Adds `part` into `total` field by field (Combine rule of each field;
// seconds add; a stage is enabled when either is).
template <HasSummaryFields T>
void AddSummary(T* total, const T& part) {
  stage_internal::PointerVisitor p;
  const_cast<T&>(part).Fields(p);  // PointerVisitor never writes.
  stage_internal::AddVisitor v{&p.fields};
  if constexpr (std::derived_from<T, StageSummary>) {
    total->seconds += part.seconds;
    total->enabled = total->enabled || part.enabled;
  }
  total->Fields(v);
}

// The sum of `parts` (Combine rules per field); T() when there are none.
template <HasSummaryFields T>
T SumSummaries(const std::vector<T>& parts) {
  if (parts.empty()) return T();
  T total = parts.front();
  for (size_t i = 1; i < parts.size(); ++i) AddSummary(&total, parts[i]);
  return total;
}

template <IsStageSummary T>
std::string BriefReport(const T& s) {
  std::string out = stage_internal::Header(s);
  if (!s.enabled) return out;
  stage_internal::BriefVisitor v{&out};
  const_cast<T&>(s).Fields(v);  // BriefVisitor never writes.
  return out;
}

template <IsStageSummary T>
std::string FullReport(const T& s) {
  std::string out = stage_internal::Header(s) + "\n";
  if (!s.enabled) return out;
  stage_internal::FullVisitor v{&out};
  const_cast<T&>(s).Fields(v);  // FullVisitor never writes.
  return out;
}

// One BriefReport line per stage of a group (or of one stage), each
// prefixed with `prefix` ("kinect0 mask: 0.1 s, ...").
template <HasSummaryFields T>
void AppendReports(const T& s, std::vector<std::string>* lines, const std::string& prefix = "") {
  if constexpr (IsStageSummary<T>) {
    lines->push_back(prefix + BriefReport(s));
  } else {
    stage_internal::LinesVisitor v{prefix, lines};
    const_cast<T&>(s).Fields(v);  // LinesVisitor never writes.
  }
}

// The base of a typed stage summary (see the top of this file).
template <class Derived>
struct Summary : StageSummary {
  explicit Summary(std::string stage_name) { name = std::move(stage_name); }
  std::string BriefReport() const { return hairlab::BriefReport(self()); }
  std::string FullReport() const { return hairlab::FullReport(self()); }
  Json ToJson() const { return SummaryJson(self()); }
  Derived& operator+=(const Derived& other) {
    AddSummary(&static_cast<Derived&>(*this), other);
    return static_cast<Derived&>(*this);
  }

 private:
  const Derived& self() const { return static_cast<const Derived&>(*this); }
};

namespace stage_internal {

template <class F>
void JsonVisitor::operator()(const char* name, F& field, const char*, Combine) {
  if constexpr (HasSummaryFields<F>) {
    (*out)[name] = SummaryJson(field);
  } else {
    (*out)[name] = FieldJson(field);
  }
}

template <class F>
void LinesVisitor::operator()(const char*, F& field, const char*, Combine) {
  if constexpr (HasSummaryFields<F>) AppendReports(field, lines, prefix);
}

template <class F>
void AddVisitor::operator()(const char*, F& field, const char*, Combine combine) {
  const F& o = *static_cast<const F*>((*other)[next++]);
  if constexpr (HasSummaryFields<F>) {
    AddSummary(&field, o);
  } else if constexpr (std::is_same_v<F, bool>) {
    field = field || o;
  } else {
    switch (combine) {
      case Combine::kSum: field += o; break;
      case Combine::kMax: field = std::max(field, o); break;
      case Combine::kMin: field = std::min(field, o); break;
    }
  }
}

}  // namespace stage_internal

// Measures wall time from construction to Stop() (or destruction) into summary->seconds.
class StageTimer {
 public:
  explicit StageTimer(StageSummary* summary)
      : summary_(summary), start_(std::chrono::steady_clock::now()) {}
  ~StageTimer() { Stop(); }
  void Stop() {
    if (summary_ == nullptr) return;
    summary_->seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    summary_ = nullptr;
  }

 private:
  StageSummary* summary_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace hairlab
