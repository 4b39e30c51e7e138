// Rig calibration from a checkerboard seen by the sensors (`hairlab calibrate`).
//
// The paper (Section 3) calibrates its three Kinect v2 "to estimate the
// relative position and orientation between every pair of Kinect v2 sensors"
// with a standard checkerboard method (Macknojia et al. 2013), then refines
// with ICP. This stage does the checkerboard part for any number of sensors:
//
//  1. detects the board in every sensor's IR (the depth camera) and color
//     image of every capture (calib/board_detect.h);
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
//  4. adds the board plane in every depth image (thousands of pixels per view,
//     each weighted by its measured noise) to the joint solve, with every
//     sensor's depth offset as a parameter (iai_kinect2's depthShift:
//     corrected depth = raw + depth_offset_mm), and solves again. The depth
//     camera's pose otherwise rests on its low-resolution IR corners alone:
//     on the calibration_board scene this takes the worst sensor from
//     0.086-0.108° / 0.85-1.13 mm to 0.022-0.027° / 0.22-0.27 mm. When the
//     depth disagrees with the corners (it raises their RMS), the corners'
//     solution is kept;
//  5. reports each sensor's depth offset per view: the board plane from the
//     solution, in the depth camera, against the depth image inside the board.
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
#include "calib/board_detect.h"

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
  // Depth samples: inside the quad of the outer inner corners grown by
  // depth_roi_extend_squares on every side, then shrunk toward its centre by
  // depth_roi_shrink (away from the board's edge and its flying pixels);
  // those farther than max_plane_distance_mm from the plane after a first
  // median are dropped (holes, things in front). The outermost squares are
  // board on every checkerboard (5x7 inner corners are 6x8 squares): growing
  // the quad by 0.75 squares doubles the pixels and widens their spread
  // (calibration_board scene, depth_plane: worst sensor 0.047° / 0.63 mm
  // with 0, 0.029° / 0.34 mm with 0.75), and stays 0.25 squares clear of the
  // pattern's outer edge whatever the board's border.
  double depth_roi_extend_squares = 0.75;
  double depth_roi_shrink = 0.05;
  double max_plane_distance_mm = 40.0;
  int min_depth_samples = 100;  // per view
  // The board plane in the depth image as a constraint of the joint solve:
  // every depth pixel inside the board (the depth offset's samples above)
  // gives a residual along its ray against the plane of the board's pose, and
  // each sensor's depth offset becomes a parameter of the solve. The depth
  // camera's pose otherwise rests on the IR corners alone (the color corners
  // reach it only through color_from_depth, which is refined from those same
  // IR corners): on the calibration_board scene one view's IR corners give the
  // board's normal to 0.23 deg RMS, its ~2500 depth pixels inside the inner
  // corners to 0.11 deg.
  bool depth_plane = true;
  // Each pixel's weight is 1 / sigma^2 of its depth noise, sigma measured per
  // view about the plane, separately for the darker and the brighter half of
  // the board in IR (ToF noise grows as the amplitude falls: the black
  // squares' depth is 1.4-1.8x noisier than the white ones'), and divided by
  // the noise's spatial correlation measured per view (the variance of 4x4
  // block means against that of single pixels; 1 for white noise), so that a
  // smoothed depth image does not count its pixels as independent. This
  // factor scales the result (1 = that maximum-likelihood weight; on the
  // calibration_board scene 0.5 and 2 gave worst sensors of 0.031-0.034° /
  // 0.33-0.34 mm and 0.027° / 0.21-0.28 mm, against 1's 0.022-0.027° /
  // 0.22-0.27 mm).
  double depth_plane_weight = 1.0;
  // Every depth_plane_stride-th pixel in x and y is used (1 = all; the
  // weights are scaled so the total is unchanged). The pixels of a view are
  // summed into one 7x7 moment matrix, so all of them cost ~nothing in the
  // solve; 2 loses information (worst sensor 0.047 -> 0.068°, measured with
  // depth_roi_extend_squares 0).
  int depth_plane_stride = 1;
  // Pixels beyond this many sigma from the plane (about the view's median
  // offset) are dropped: flying pixels at the board's edge, holes.
  double depth_plane_max_sigma = 5.0;
  // The plane solution is not used (the corners' is kept, with a warning)
  // when it raises a sensor's IR corner RMS by more than this factor: its
  // depth then disagrees with its corners (on the calibration_board scene the
  // plane raises it by 1-3 %; on the two iai_kinect2 frames, 0.28 -> 1.05 px).
  double depth_plane_max_ir_rms_growth = 1.5;
  // Weight of each camera view's corners by its own noise: after a first
  // solve, a view's corner residuals are scaled by (RMS of all views / RMS
  // of the view) so that a far or dim view's noisier corners count less.
  // Off: on the calibration_board scene it did not help (worst sensor
  // 0.033° / 0.34 mm against 0.027° / 0.27 mm on model 2's noise, 0.024° /
  // 0.26 mm against 0.022° / 0.22 mm on model 3's): the views' corner RMS
  // (0.09-0.20 px) is mostly the spread of ~35 corners' own noise.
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
  // With CalibrationOptions::depth_plane: the depth pixels in the joint solve,
  // their noise (median over views of the per-view sigma, mm) and the noise's
  // spatial correlation factor (median over views; 1 = white noise).
  int plane_samples = 0;
  double plane_sigma_mm = 0.0;
  double plane_correlation = 0.0;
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
  // CalibrationOptions::depth_plane: whether the plane's solution was kept,
  // and why not when it was not.
  bool depth_plane_used = false;
  std::string depth_plane_note;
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
