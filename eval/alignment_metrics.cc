#include "eval/alignment_metrics.h"

#include <numbers>

#include "core/error.h"
#include "core/math.h"

namespace hairlab {

std::vector<SensorAlignmentError> ComputeAlignmentErrors(const RigPoses& estimated,
                                                         const RigPoses& truth,
                                                         const std::string& reference,
                                                         const std::string& where) {
  auto pose = [&](const RigPoses& rig, const std::string& name, const char* which) {
    const auto it = rig.sensors.find(name);
    HAIRLAB_CHECK(it != rig.sensors.end(), where, ": the ", which, " rig has no sensor '", name,
                  "'");
    return it->second.world_from_depth;
  };
  const Rigid3 est_ref_from_world = pose(estimated, reference, "estimated").Inverse();
  const Rigid3 true_ref_from_world = pose(truth, reference, "true").Inverse();
  std::vector<SensorAlignmentError> out;
  for (const auto& [name, true_pose] : truth.sensors) {
    if (name == reference) continue;
    const Rigid3 est = est_ref_from_world * pose(estimated, name, "estimated");
    const Rigid3 tru = true_ref_from_world * true_pose.world_from_depth;
    out.push_back({name, Degrees(RotationDistance(est, tru)),
                   TranslationDistance(est, tru) * 1e3});
  }
  return out;
}

Json AlignmentErrorsToJson(const std::vector<SensorAlignmentError>& errors) {
  Json j = Json::object();
  for (const auto& e : errors)
    j[e.sensor] = {{"rotation_error_deg", e.rotation_error_deg},
                   {"translation_error_mm", e.translation_error_mm}};
  return j;
}

}  // namespace hairlab
