// The rig calibration's summary (calib/rig_calibration.h): the corner
// residuals pooled per sensor and camera, one report per observation, and the
// summary's text and JSON forms. Internal to calib/.
#pragma once

#include <vector>

#include "calib/observation.h"
#include "calib/rig_calibration.h"

namespace hairlab::calib_internal {

// The used views and their reprojection RMS: in total and per sensor (`sum`
// holds one SensorCalibrationReport per sensor of the rig).
void ReportCornerResiduals(const std::vector<Observation>& obs, CalibrationSummary* sum);

// One ObservationReport per observation, in their order.
void ReportObservations(const std::vector<Observation>& obs,
                        const std::vector<CalibrationView>& views, const CaptureInfo& rig,
                        CalibrationSummary* sum);

}  // namespace hairlab::calib_internal
