// The board plane in the depth images (CalibrationOptions::depth_plane and
// the depth offsets): the depth pixels inside a board pose's outline, with
// their noise per IR-amplitude half and its spatial correlation, summed into
// the moments of one residual block of the joint solve (PlaneMomentCost in
// calib/calibration_costs.h). EstimateDepthOffset and MeasureBoardDepthNoise
// (calib/rig_calibration.h) are built on the same pixels. Internal to calib/.
#pragma once

#include <Eigen/Core>

#include "calib/rig_calibration.h"

namespace hairlab::calib_internal {

// One sensor's depth pixels on the board in one view, for the joint solve.
struct PlaneSamples {
  int view = 0, sensor = 0;
  int samples = 0;
  Eigen::Matrix<double, 7, 7> moments = Eigen::Matrix<double, 7, 7>::Zero();  // M above
  Eigen::Vector3d a_mean = Eigen::Vector3d::Zero(), b_mean = Eigen::Vector3d::Zero();
  double weight = 1.0;       // of the whole set: option weight x stride^2 / correlation
  double sigma_mm = 0.0;     // pooled noise about the plane
  double correlation = 1.0;  // variance of 4x4 block means x their pixel count
  double sigma_dark_mm = 0.0, sigma_bright_mm = 0.0;  // per IR-amplitude half
};

// One sensor's depth pixels on the board of one view, with their noise
// (CalibrationOptions::depth_plane): the board from the current solution,
// pixels beyond max_plane_distance_mm of the median, then beyond
// depth_plane_max_sigma of it, dropped; sigma per IR-amplitude half; the
// correlation factor from 4x4 block means of the residuals about a fitted
// plane (in pixel coordinates, so the current pose's own misfit does not
// count). samples = 0 when the view has too few pixels.
PlaneSamples CollectPlaneSamples(const CameraModel& depth_camera, const SensorFrames& frames,
                                 const BoardSpec& board, const Rigid3& depth_from_board,
                                 const CalibrationOptions& options, int view, int sensor);

}  // namespace hairlab::calib_internal
