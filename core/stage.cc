#include "core/stage.h"

#include <iomanip>
#include <sstream>

namespace hairlab {

namespace stage_internal {

std::string FormatCount(double value) {
  std::ostringstream os;
  os << std::setprecision(6) << value;
  return os.str();
}

std::string Header(const StageSummary& s) {
  std::ostringstream os;
  os << s.name << ": ";
  if (!s.enabled) {
    os << "off";
  } else {
    os << std::fixed << std::setprecision(3) << s.seconds << " s";
  }
  return os.str();
}

}  // namespace stage_internal

std::string StageSummary::BriefReport() const {
  std::string out = stage_internal::Header(*this);
  if (!enabled) return out;
  for (const auto& [key, value] : counts) out += ", " + key + "=" + stage_internal::FormatCount(value);
  return out;
}

Json StageSummary::ToJson() const {
  Json j = Json::object();
  j["enabled"] = enabled;
  j["seconds"] = seconds;
  for (const auto& [key, value] : counts) j[key] = value;
  return j;
}

}  // namespace hairlab
