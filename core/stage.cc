#include "core/stage.h"

#include <iomanip>
#include <sstream>

namespace hairlab {

std::string StageSummary::BriefReport() const {
  std::ostringstream os;
  os << name << ": ";
  if (!enabled) {
    os << "off";
    return os.str();
  }
  os << std::fixed << std::setprecision(3) << seconds << " s";
  os.unsetf(std::ios::fixed);
  os << std::setprecision(6);
  for (const auto& [key, value] : counts) os << ", " << key << "=" << value;
  return os.str();
}

Json StageSummary::ToJson() const {
  Json j = Json::object();
  j["enabled"] = enabled;
  j["seconds"] = seconds;
  for (const auto& [key, value] : counts) j[key] = value;
  return j;
}

}  // namespace hairlab
