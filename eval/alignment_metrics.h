// Alignment error of an estimated rig (a reconstruction's rig.json or
// `hairlab calibrate`'s output) against the true rig (truth/rig.json). Each non-reference sensor's pose relative to the reference,
// reference_from_depth = world_from_depth[reference]^-1 * world_from_depth[s],
// is compared, so a different choice of world frame does not count as error:
// rotation error is the angle of est^-1 * true (degrees), translation error
// the distance between the two relative translations (mm).
#pragma once

#include <string>
#include <vector>

#include "core/json_io.h"
#include "core/sensor.h"

namespace hairlab {

struct SensorAlignmentError {
  std::string sensor;
  double rotation_error_deg = 0;
  double translation_error_mm = 0;
};

// Every sensor of `truth` other than `reference` must be in `estimated`
// (Error naming `where` otherwise); so must `reference`.
std::vector<SensorAlignmentError> ComputeAlignmentErrors(const RigPoses& estimated,
                                                         const RigPoses& truth,
                                                         const std::string& reference,
                                                         const std::string& where);

// {"<sensor>": {"rotation_error_deg", "translation_error_mm"}, ...}
Json AlignmentErrorsToJson(const std::vector<SensorAlignmentError>& errors);

}  // namespace hairlab
