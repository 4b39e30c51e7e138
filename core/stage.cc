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
  return stage_internal::Header(*this);
}

Json StageSummary::ToJson() const {
  Json j = Json::object();
  j["enabled"] = enabled;
  j["seconds"] = seconds;
  return j;
}

}  // namespace hairlab
