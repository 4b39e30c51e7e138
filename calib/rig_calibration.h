// Rig calibration from a checkerboard seen by the sensors (`hairlab calibrate`).
//
// The paper (Section 3) calibrates its three Kinect v2 "to estimate the
// relative position and orientation between every pair of Kinect v2 sensors"
// with a standard checkerboard method (Macknojia et al. 2013), then refines
// with ICP (recon/icp.h). This is the checkerboard part, for any number of
// sensors, in five steps (one file each):
//
//  1. the board in every sensor's IR (the depth camera) and color image of
//     every capture, with its pose by planar PnP (calib/board_detect.h);
//  2. every sensor's pose relative to the reference from a spanning tree of
//     the pairs of sensors that saw the board in the same captures, and every
//     capture's board pose (calib/rig_initialisation.h); cameras may label the
//     board turned by 180° or mirrored, and every labeling is tried
//     (calib/board_labeling.h);
//  3. a joint Ceres solve of every capture's board pose, every non-reference
//     sensor's world_from_depth and every sensor's color_from_depth under the
//     reprojection error of every board corner (calib/rig_solver.h,
//     calib/calibration_costs.h); the reference sensor's pose stays fixed (it
//     defines the world frame); views left with a large error (a wrong
//     detection) are dropped and the solve repeated;
//  4. the board plane in every depth image (thousands of pixels per view, each
//     weighted by its measured noise) added to the joint solve, with every
//     sensor's depth offset as a parameter (iai_kinect2's depthShift:
//     corrected depth = raw + depth_offset_mm; calib/board_plane_depth.h),
//     since the depth camera's pose otherwise rests on its low-resolution IR
//     corners alone; when the depth disagrees with the corners (it raises
//     their RMS), the corners' solution is kept;
//  5. each sensor's depth offset per view: the solution's board plane in the
//     depth camera against the depth image inside the board, and the summary
//     (calib/calibration_report.h).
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

#include "calib/board_detect.h"
#include "core/capture.h"
#include "core/json_io.h"
#include "core/sensor.h"
#include "core/stage.h"

namespace hairlab {

// Defaults chosen on the simulator's calibration_board scene against its
// true rig (scenes/calibration_board.json); none on a hair scene.
struct CalibrationOptions {
  bool enabled = true;  // false: the captures' own calibration, unchanged
  BoardDetectOptions detect;
  bool use_ir = true;     // IR corners observe the depth camera
  bool use_color = true;  // color corners observe the color camera
  bool refine_color_from_depth = true;  // for sensors that saw the board in both cameras
  bool estimate_depth_offset = true;    // else the capture's depth_offset_mm is kept
  // Huber loss scale, px: corners are good to 0.1-0.3 px, a few px is an outlier.
  double huber_px = 1.0;
  // IR corner residual weight against color: both 0.08-0.20 px RMS in their pixels.
  double ir_weight = 1.0;
  // A view (camera x capture) beyond this RMS is a wrong detection, px.
  double max_view_rms_px = 2.0;
  int max_outlier_rounds = 3;    // drop-and-resolve rounds
  int max_iterations = 200;      // Ceres iterations per solve
  // Depth samples: inner-corner quad grown by this, squares (0.25 clear of the pattern's edge).
  double depth_roi_extend_squares = 0.75;
  // Then shrunk toward its centre by this fraction (off the edge's flying pixels).
  double depth_roi_shrink = 0.05;
  // Samples farther from the first median plane are dropped (holes, occluders), mm.
  double max_plane_distance_mm = 40.0;
  int min_depth_samples = 100;             // fewest depth samples for a view's offset or plane
  // Board-plane depth pixels as residuals of the joint solve, with the offsets as parameters.
  bool depth_plane = true;
  // Scale of the pixels' 1/sigma^2 weights over their correlation (1 = maximum likelihood).
  double depth_plane_weight = 1.0;
  // Every n-th pixel in x and y (moments make all pixels ~free; 2 loses accuracy).
  int depth_plane_stride = 1;
  // Pixels beyond this many sigma from the plane are dropped (flying pixels, holes).
  double depth_plane_max_sigma = 5.0;
  // The plane is not used when it raises a sensor's IR corner RMS by more.
  double depth_plane_max_ir_rms_growth = 1.5;
  // Weight each view's corners by its own RMS; off: it did not help (views' RMS is corner noise).
  bool weight_views_by_rms = false;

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
    v("depth_roi_extend_squares", depth_roi_extend_squares,
      "growth of the inner corners' quad for depth samples, squares");
    v("depth_roi_shrink", depth_roi_shrink, "shrink of the board quad for depth samples");
    v("max_plane_distance_mm", max_plane_distance_mm,
      "depth samples farther from the plane are dropped");
    v("min_depth_samples", min_depth_samples, "fewest depth samples for a view's offset");
    v("depth_plane", depth_plane, "board-plane depth pixels as residuals of the joint solve");
    v("depth_plane_weight", depth_plane_weight,
      "scale of the depth pixels' noise-derived weights (1 = maximum likelihood)");
    v("depth_plane_stride", depth_plane_stride, "use every n-th depth pixel in x and y");
    v("depth_plane_max_sigma", depth_plane_max_sigma,
      "depth pixels farther from the plane (in their noise sigma) are dropped");
    v("depth_plane_max_ir_rms_growth", depth_plane_max_ir_rms_growth,
      "the plane is not used when it raises a sensor's IR corner RMS by more than this factor");
    v("weight_views_by_rms", weight_views_by_rms,
      "weight each camera view's corners by its own residual RMS");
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

// One sensor's part of the calibration summary.
struct SensorCalibrationReport {
  std::string name;
  int ir_views = 0;                       // IR views in the final solve
  double ir_rms_px = 0.0;                 // their reprojection RMS, px
  int color_views = 0;                    // color views in the final solve
  double color_rms_px = 0.0;              // their reprojection RMS, px
  bool color_from_depth_refined = false;  // else the capture's is kept
  double color_from_depth_change_deg = 0.0;  // against the capture's
  double color_from_depth_change_mm = 0.0;
  // Pose against the capture's world_from_depth (a synthetic capture's
  // recorded poses carry the simulated calibration error).
  double pose_change_deg = 0.0;
  double pose_change_mm = 0.0;
  bool depth_offset_measured = false;     // else the capture's is kept
  double depth_offset_mm = 0.0;           // the estimate (corrected = raw + offset)
  double capture_depth_offset_mm = 0.0;   // the capture's
  int depth_samples = 0;                  // depth pixels of the per-view offsets
  // With CalibrationOptions::depth_plane: the depth pixels in the joint solve,
  // their noise (median over views of the per-view sigma, mm) and the noise's
  // spatial correlation factor (median over views; 1 = white noise).
  int plane_samples = 0;
  double plane_sigma_mm = 0.0;
  double plane_correlation = 0.0;
  std::vector<double> depth_offset_per_view_mm;  // NaN where not measured

  template <class V>
  void Fields(V& v) {
    v("ir_views", ir_views, "IR views in the final solve");
    v("ir_rms_px", ir_rms_px, "their reprojection RMS, px", Combine::kMax);
    v("color_views", color_views, "color views in the final solve");
    v("color_rms_px", color_rms_px, "their reprojection RMS, px", Combine::kMax);
    v("color_from_depth_refined", color_from_depth_refined, "color_from_depth refined");
    v("color_from_depth_change_deg", color_from_depth_change_deg,
      "color_from_depth change against the capture's, deg", Combine::kMax);
    v("color_from_depth_change_mm", color_from_depth_change_mm,
      "color_from_depth change against the capture's, mm", Combine::kMax);
    v("pose_change_deg", pose_change_deg, "pose change against the capture's, deg",
      Combine::kMax);
    v("pose_change_mm", pose_change_mm, "pose change against the capture's, mm", Combine::kMax);
    v("depth_offset_measured", depth_offset_measured, "depth offset measured");
    v("depth_offset_mm", depth_offset_mm, "depth offset, mm", Combine::kMax);
    v("capture_depth_offset_mm", capture_depth_offset_mm, "the capture's depth offset, mm",
      Combine::kMax);
    v("depth_samples", depth_samples, "depth pixels of the per-view offsets");
    v("plane_samples", plane_samples, "depth pixels in the joint solve");
    v("plane_sigma_mm", plane_sigma_mm, "their noise, mm", Combine::kMax);
    v("plane_correlation", plane_correlation, "their noise's spatial correlation factor",
      Combine::kMax);
  }
};

// The calibration's stage summary (core/stage.h): the typed counts below
// give summary JSON, BriefReport() and sums; the per-sensor and per-view
// reports and the spanning tree come with them in ToJson() and FullReport().
struct CalibrationSummary : Summary<CalibrationSummary> {
  CalibrationSummary() : Summary("calibrate") {}
  int views = 0;             // board poses (captures)
  int observations = 0;      // cameras x views
  int detected = 0;          // observations with the board found
  int used = 0;              // observations in the final solve
  double rms_px = 0.0;       // reprojection RMS over every used corner (IR and color pixels alike)
  int solver_iterations = 0;     // Ceres iterations over every solve
  double detect_seconds = 0.0;   // board detection, wall time
  double solve_seconds = 0.0;    // initialisation and joint solves
  double depth_seconds = 0.0;    // reports and depth offsets
  bool depth_plane_used = false;  // the board-plane solution was kept (options.depth_plane)
  std::string depth_plane_note;   // why not, when it was not
  std::vector<std::string> spanning_tree;  // "parent -> child (n agreeing views)"
  std::vector<SensorCalibrationReport> sensors;
  std::vector<ObservationReport> observations_report;

  template <class V>
  void Fields(V& v) {
    v("views", views, "board poses (captures)");
    v("observations", observations, "cameras x views");
    v("detected", detected, "observations with the board found");
    v("used", used, "observations in the final solve");
    v("rms_px", rms_px, "reprojection RMS over every used corner, px", Combine::kMax);
    v("solver_iterations", solver_iterations, "Ceres iterations over every solve");
    v("detect_seconds", detect_seconds, "board detection, s");
    v("solve_seconds", solve_seconds, "initialisation and joint solves, s");
    v("depth_seconds", depth_seconds, "reports and depth offsets, s");
    v("depth_plane_used", depth_plane_used, "board-plane depth kept in the solution");
  }

  // The counts, then the spanning tree, a table per sensor (views, RMS,
  // depth offset, color_from_depth change) and the RMS per view and camera.
  std::string FullReport() const;
  // The counts, then "depth_plane_note", "spanning_tree", "sensors" (by
  // name) and "per_view".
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

// The noise of the depth on the board that CalibrationOptions::depth_plane
// weights its pixels by: sigma (1.4826 MAD about the median plane offset) for
// the pixels darker and brighter than the board's median IR amplitude (equal
// when `ir` is empty), and the spatial correlation factor (>= 1): 4x4 block
// means of the normalised residuals about a fitted plane, their mean of
// n * mean^2 (1 for white noise; ~5.4 for white noise smoothed by a 3x3 box).
struct BoardDepthNoise {
  bool ok = false;
  int samples = 0;
  double sigma_dark_mm = 0.0, sigma_bright_mm = 0.0;
  double correlation = 1.0;
};
BoardDepthNoise MeasureBoardDepthNoise(const CameraModel& depth_camera, const cv::Mat& depth_mm,
                                       const cv::Mat& ir, const BoardSpec& board,
                                       const Rigid3& depth_from_board,
                                       const CalibrationOptions& options);

}  // namespace hairlab
