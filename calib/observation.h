// One camera's view of the board in one capture, as the rig calibration's
// steps pass it along (detection, labels, PnP pose, whether the joint solve
// uses it and its residual there), and the reprojection RMS of such views
// pooled over their corners. Internal to calib/.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "calib/board_detect.h"
#include "calib/board_labeling.h"
#include "core/sensor.h"
#include "core/transform.h"

namespace hairlab::calib_internal {

constexpr int kIr = 0;     // the depth camera's IR image
constexpr int kColor = 1;  // the color camera
inline const char* CameraName(int cam) { return cam == kIr ? "ir" : "color"; }
inline const CameraModel& CameraOf(const Sensor& s, int cam) {
  return cam == kIr ? s.depth_camera : s.color_camera;
}

struct Observation {
  int view = 0, sensor = 0, cam = kIr;
  BoardDetection detection;
  std::vector<Eigen::Vector2d> corners;  // labels as used (the detection's, relabeled)
  BoardPose pnp;                         // camera_from_board of `corners`
  Rigid3 depth_from_board;               // through the capture's color_from_depth
  bool used = false;
  Labeling labeling;  // of `corners` against the detection's
  std::string dropped;
  double rms_px = 0, max_px = 0;
  double weight = 1.0;  // of its corner residuals (CalibrationOptions::weight_views_by_rms)
};

// RMS and largest distance (pixels) between predicted and seen corners; a
// non-finite prediction counts as 1e6 px.
void ReprojectionError(const std::vector<Eigen::Vector2d>& predicted,
                       const std::vector<Eigen::Vector2d>& seen, double* rms, double* max);

// Reprojection RMS of the used observations, each weighted by its corner
// count: over all of them, and per sensor for its IR and its color views
// (0 where a sensor has none), with the used views counted.
struct PooledCornerRms {
  double all_px = 0.0;  // 0 when nothing is used
  int used = 0;
  std::vector<double> ir_px, color_px;  // per sensor
  std::vector<int> ir_views, color_views;
};
PooledCornerRms PoolCornerRms(const std::vector<Observation>& obs, int num_sensors);

}  // namespace hairlab::calib_internal
