// Rig calibration from a checkerboard seen by the sensors (`hairlab calibrate`).
//
// The paper (Section 3) calibrates its three Kinect v2 "to estimate the
// relative position and orientation between every pair of Kinect v2 sensors"
// with a standard checkerboard method (Macknojia et al. 2013), then refines
// with ICP. This stage does the checkerboard part for any number of sensors:
//
//  1. detects the board in every sensor's IR (the depth camera) and color
//     image of every capture (recon/board_detect.h);
//  2. gets each detection's board pose by planar PnP, and the pose of every
//     sensor relative to the reference from a spanning tree of the pairs of
//     sensors that saw the board in the same captures (the relative pose of an
//     edge is the one most captures agree with, so a wrong detection does not
//     set it; cameras may label the board turned by 180°, or mirrored when
//     they see a two-sided board from behind, and every labeling is tried);
//  3. refines jointly with Ceres: the board pose of every capture, every
//     non-reference sensor's world_from_depth, and every sensor's
//     color_from_depth, minimising the reprojection error of the board corners
//     in every camera that saw them (Huber loss); the reference sensor's pose
//     stays fixed (it defines the world frame). Views left with a large error
//     (a wrong detection) are dropped and the solve repeated;
//  4. measures each sensor's depth offset: the board plane from the solution,
//     in the depth camera, against the depth image inside the board
//     (iai_kinect2's depthShift: corrected depth = raw + depth_offset_mm).
//
// Takes the capture folders of N board poses (DIR/00, DIR/01, ...: the same
// rig, the board moved between them) and gives a RigPoses (core/sensor.h) plus
// a summary with reprojection errors per sensor, camera and view, and the
// change of each color_from_depth against the captures'. Intrinsics are taken
// from the captures and not refined. Reads no ground truth.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/capture.h"
#include "core/json_io.h"
#include "core/sensor.h"
#include "core/stage.h"
#include "recon/board_detect.h"

namespace hairlab {

struct CalibrationOptions {
  bool enabled = true;  // false: the captures' own calibration, unchanged
  BoardDetectOptions detect;
  bool use_ir = true;     // IR corners observe the depth camera
  bool use_color = true;  // color corners observe the color camera
  // Refine color_from_depth of sensors that saw the board in both cameras
  // (else the capture's is kept).
  bool refine_color_from_depth = true;
  bool estimate_depth_offset = true;  // else the capture's depth_offset_mm is kept
  // Huber loss scale, pixels: corners are good to ~0.1-0.3 px, so errors of a
  // few pixels are outliers whose pull the loss bounds.
  double huber_px = 1.0;
  // Weight of an IR corner residual relative to a color one (both in their
  // own pixels). Against the calibration_board scene's true corners both
  // cameras' corners are good to 0.08-0.20 px RMS in their own pixels (IR
  // through the sector-based refinement), so equal weights are the maximum
  // likelihood ones; an IR corner then counts ~1/3 of a color one in angle.
  double ir_weight = 1.0;
  // After a solve, a view (one camera in one capture) with a larger RMS is
  // treated as a wrong detection, dropped, and the solve repeated.
  double max_view_rms_px = 2.0;
  int max_outlier_rounds = 3;
  int max_iterations = 200;  // Ceres iterations per solve
  // Depth offset: samples inside the quad of the outer inner corners shrunk
  // toward its centre by this fraction (away from the board's edge and its
  // flying pixels), farther than max_plane_distance_mm from the plane after
  // a first median are dropped (holes, things in front).
  double depth_roi_shrink = 0.05;
  double max_plane_distance_mm = 40.0;
  int min_depth_samples = 100;  // per view

  template <class V>
  void Fields(V& v) {
    v("enabled", enabled, "false: keep the captures' calibration");
    v("detect", detect, "board detection");
    v("use_ir", use_ir, "use IR (depth camera) corners");
    v("use_color", use_color, "use color camera corners");
    v("refine_color_from_depth", refine_color_from_depth, "refine each sensor's color_from_depth");
    v("estimate_depth_offset", estimate_depth_offset, "measure depth_offset_mm on the board plane");
    v("huber_px", huber_px, "Huber loss scale, pixels");
    v("ir_weight", ir_weight, "weight of IR corner residuals relative to color ones");
    v("max_view_rms_px", max_view_rms_px,
      "views with a larger RMS are dropped as wrong detections");
    v("max_outlier_rounds", max_outlier_rounds, "drop-and-resolve rounds");
    v("max_iterations", max_iterations, "Ceres iterations per solve");
    v("depth_roi_shrink", depth_roi_shrink, "shrink of the board quad for depth samples");
    v("max_plane_distance_mm", max_plane_distance_mm,
      "depth samples farther from the plane are dropped");
    v("min_depth_samples", min_depth_samples, "fewest depth samples for a view's offset");
  }
  void Check() const;
};

// One board pose: a capture's frames, parallel to the rig's sensors.
struct CalibrationView {
  std::string name;  // for reports: the capture folder
  std::vector<SensorFrames> frames;
};

// One camera in one view.
struct ObservationReport {
  std::string view;
  std::string sensor;
  std::string camera;  // "ir" or "color"
  bool detected = false;
  std::string detector;  // "classic", "sb"
  double grid_rms_px = 0.0;
  bool used = false;  // in the final solve
  // Its corner labels were changed to agree with the other cameras': turned by
  // 180°, mirrored (the board seen from behind: a two-sided or translucent
  // board shows its pattern mirrored), or both.
  bool turned = false;
  bool mirrored = false;
  std::string dropped_because;  // when detected but not used
  double rms_px = 0.0;          // reprojection error in the final solution (also for dropped views)
  double max_px = 0.0;
};

struct SensorCalibrationReport {
  std::string name;
  int ir_views = 0;     // used
  int color_views = 0;  // used
  double ir_rms_px = 0.0;
  double color_rms_px = 0.0;
  bool color_from_depth_refined = false;
  // Change of color_from_depth against the captures'.
  double color_from_depth_change_deg = 0.0;
  double color_from_depth_change_mm = 0.0;
  // Depth offset: the estimate, the captures', per view (NaN where not measured).
  bool depth_offset_measured = false;
  double depth_offset_mm = 0.0;
  double capture_depth_offset_mm = 0.0;
  std::vector<double> depth_offset_per_view_mm;
  int depth_samples = 0;
  // Pose against the captures' world_from_depth (for a synthetic capture,
  // whose recorded poses carry the simulated calibration error).
  double pose_change_deg = 0.0;
  double pose_change_mm = 0.0;
};

struct CalibrationSummary {
  StageSummary stage;  // name "calibrate": seconds, counts
  double detect_seconds = 0.0;
  double solve_seconds = 0.0;
  double depth_seconds = 0.0;
  int views = 0;
  int observations = 0;  // cameras x views
  int detected = 0;
  int used = 0;
  double rms_px = 0.0;  // over every used corner (IR and color pixels alike)
  int solver_iterations = 0;
  std::vector<std::string> spanning_tree;  // "parent -> child (n shared views)"
  std::vector<SensorCalibrationReport> sensors;
  std::vector<ObservationReport> observations_report;

  // "calibrate: 3 sensors, 12 views, 70/72 detected, rms 0.12 px, 1.9 s"
  std::string BriefReport() const;
  // Multi-line table: per sensor RMS, views, depth offset, color_from_depth change.
  std::string FullReport() const;
  Json ToJson() const;
};

struct CalibrationResult {
  RigPoses rig;
  CalibrationSummary summary;
};

// Calibrates from views in memory. `rig` gives the sensors (cameras, the
// recorded color_from_depth, depth offsets, and the reference sensor's pose,
// which defines the world frame); every view has one SensorFrames per sensor
// (empty images count as "not seen").
CalibrationResult CalibrateRig(const CaptureInfo& rig, const std::vector<CalibrationView>& views,
                               const BoardSpec& board, const CalibrationOptions& options);

// Reads capture folders (core/capture.h) and calibrates. Every capture must
// hold the same sensors with the same cameras; Error naming the folder if not.
CalibrationResult CalibrateRigFromCaptures(const std::vector<std::filesystem::path>& dirs,
                                           const BoardSpec& board,
                                           const CalibrationOptions& options);

// Depth offset of one view: median of (plane depth - raw depth) over the
// board's pixels, after dropping samples beyond max_plane_distance_mm.
struct DepthOffsetEstimate {
  bool ok = false;
  double offset_mm = 0.0;
  double mad_mm = 0.0;  // median absolute deviation of the kept samples
  int samples = 0;
};
DepthOffsetEstimate EstimateDepthOffset(const CameraModel& depth_camera, const cv::Mat& depth_mm,
                                        const BoardSpec& board, const Rigid3& depth_from_board,
                                        const CalibrationOptions& options);

}  // namespace hairlab
