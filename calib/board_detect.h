// Checkerboard detection in Kinect v2 color and IR images, for rig calibration
// (calib/rig_calibration.h; the paper's Section 3 calibrates "every pair of
// Kinect v2 sensors" with a standard checkerboard method, Macknojia et al. 2013).
//
// Takes an 8-bit color/grey image or a 16-bit IR amplitude image and a board
// given as inner corners x square size ("5x7x0.030", iai_kinect2's pattern
// names), and gives the board's inner corners at sub-pixel precision in a
// canonical order (below), plus the board's pose from them (planar PnP).
//
// IR amplitude spans several decades (1/z^2 falloff, specular hot spots), so
// a linear scaling to 8 bits leaves the board grey-on-grey: the IR image is
// tone mapped first (log or gamma, percentile normalisation, CLAHE).
//
// Corner order. The board's corner (r, c) has index r * cols + c and board
// coordinates (c * square, r * square, 0) (iai_kinect2's layout). A detector
// returns any of the board's symmetric labelings (a 180° turn, and mirrored
// ones), and cameras must agree on which physical corner is which, so the
// labeling is made canonical:
//  - handedness: board +x (along a row) crossed with board +y (down the
//    columns) is positive in the image (x right, y down) — the board seen from
//    its front. An image that is stored mirrored (iai_kinect2 flips every
//    image horizontally, and so does its calibration) has the opposite
//    handedness for the same physical labels: BoardDetectOptions::mirrored.
//  - the 180° turn (all of the board's symmetries for rows != cols; a square
//    board also has 90° turns): the board axis that is more vertical in the
//    image points down (for square boards: board +y points most downward).
// For upright sensors around a subject this gives every camera the same
// labels; the rig calibration re-checks each view's labels against the joint
// solution and relabels those that fit better turned (a board held near 45°)
// or mirrored (a board seen from behind: a two-sided or translucent board
// shows its pattern mirrored, which the handedness rule reverses).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/transform.h"

namespace hairlab {

struct BoardSpec {
  int cols = 5;            // inner corners along a row (the "5" of "5x7x0.030")
  int rows = 7;            // inner corners down a column
  double square_m = 0.03;  // side of one square, metres

  int NumCorners() const { return cols * rows; }
  // Board-frame corners (z = 0), index r * cols + c -> (c, r, 0) * square_m.
  std::vector<Eigen::Vector3d> ObjectPoints() const;
  // "5x7x0.03" (parseable by ParseBoardSpec).
  std::string Name() const;
  void Check() const;
};

// "5x7x0.030" or iai_kinect2's "chess5x7x0.030": inner corners, then the
// square size in metres. Error naming the text otherwise.
BoardSpec ParseBoardSpec(const std::string& text);

// Tone mapping of 16-bit IR amplitude to 8 bits for detection. The board's
// black squares reflect ~1/10 of its white ones at 850 nm.
struct IrToneMapOptions {
  // "gamma" (a^gamma), "log" (log(1 + a)) or "linear"; gamma: log's mid grey missed 12 of 18
  // calibration_board IR views, gamma none (ir_retry_mapping tries the other).
  std::string mapping = "gamma";
  double gamma = 0.5;  // for "gamma"; 0.5 ~ the square root of the 1/z^2 falloff
  double low_percentile = 1.0;    // of the valid pixels, mapped to 0 (dead pixels do not set it)
  double high_percentile = 99.5;  // mapped to 255 (a few saturated pixels do not set it)
  bool clahe = true;  // adaptive histogram equalisation, for boards in a dim part of the image
  double clahe_clip_limit = 2.0;  // OpenCV's default
  int clahe_tiles = 8;            // tiles per side, OpenCV's default

  template <class V>
  void Fields(V& v) {
    v("mapping", mapping, "gamma | log | linear");
    v("gamma", gamma, "exponent of the gamma mapping");
    v("low_percentile", low_percentile, "percentile of valid pixels mapped to 0");
    v("high_percentile", high_percentile, "percentile of valid pixels mapped to 255");
    v("clahe", clahe, "apply CLAHE after the mapping");
    v("clahe_clip_limit", clahe_clip_limit, "CLAHE clip limit");
    v("clahe_tiles", clahe_tiles, "CLAHE tiles per side");
  }
  void Check() const;
};

// Two detectors: the classic cv::findChessboardCorners + cornerSubPix (~10 ms
// on 1920x1080 searched at half size) and the sector-based
// cv::findChessboardCornersSB (CALIB_CB_ACCURACY: robust to blur and noise,
// sub-pixel by itself, ~100x slower at full size). The classic one runs first;
// the other when it finds nothing or its corners fail the grid check (motion
// blur smears cornerSubPix's saddle: the iai_kinect2 frame 0001 color image
// has 6 px RMS with it, 0.18 px with the sector-based one).
struct BoardDetectOptions {
  bool sector_based_first = false;  // the classic detector first: ~100x faster when it works
  bool fallback = true;             // try the other detector when the first fails
  // Run the whole-image sector-based search (~1 s) only where cv::checkChessboard sees a board.
  bool sb_quick_check = true;
  // Grid check: corner RMS about the board's homography, px (distortion adds well under 0.5 px).
  double max_grid_rms_px = 1.0;
  // IR upscale before detection (1 = off): at 1-2 m the 30 mm squares are only 5-11 IR pixels.
  int ir_upscale = 2;
  std::string ir_retry_mapping = "log";  // IR mapping tried when ir.mapping finds nothing ("" none)
  // Classic IR corners refined by "sb" (sector-based, in a crop): 0.10-0.16 px, subpix 0.3-0.6.
  std::string ir_refine = "sb";
  // Classic color corners refined by "subpix": 0.08-0.20 px, like sb's 0.05-0.23 px at ~0.3 s.
  std::string color_refine = "subpix";
  // Classic color search at this width, refined at full size (0 = full): ~4x faster, same accuracy.
  int color_search_width = 960;
  // cornerSubPix half window, px (capped at 0.4 corner spacings: inside the corner's four squares).
  int subpix_half_window = 6;
  bool mirrored = false;  // images stored horizontally flipped (iai_kinect2's raw files)
  IrToneMapOptions ir;

  template <class V>
  void Fields(V& v) {
    v("sector_based_first", sector_based_first,
      "try findChessboardCornersSB before the classic detector");
    v("fallback", fallback, "try the other detector when the first fails");
    v("sb_quick_check", sb_quick_check,
      "run the whole-image sector-based search only where cv::checkChessboard passes");
    v("max_grid_rms_px", max_grid_rms_px, "corner RMS about the board homography, pixels");
    v("ir_upscale", ir_upscale, "IR upscale factor before detection (1 = off)");
    v("ir_retry_mapping", ir_retry_mapping, "IR tone mapping tried when ir.mapping finds nothing");
    v("ir_refine", ir_refine, "refinement of classic IR corners: subpix | sb");
    v("color_refine", color_refine, "refinement of classic color corners: subpix | sb");
    v("color_search_width", color_search_width,
      "search color images at this width, refine at full size (0 = full size)");
    v("subpix_half_window", subpix_half_window, "cornerSubPix half window, pixels");
    v("mirrored", mirrored, "images are stored horizontally flipped (iai_kinect2)");
    v("ir", ir, "IR tone mapping");
  }
  void Check() const;
};

struct BoardDetection {
  bool found = false;
  std::vector<Eigen::Vector2d> corners;  // pixels, BoardSpec::ObjectPoints order
  // "classic" (cornerSubPix corners), "classic+sb" (found by the classic
  // detector, corners by the sector-based one in a crop), "sb", or "".
  std::string detector;
  double grid_rms_px = 0.0;  // the grid check's RMS (see BoardDetectOptions)
  double seconds = 0.0;
};

// 16-bit IR amplitude (CV_16UC1) to 8 bits (CV_8UC1). Error on another type.
cv::Mat ToneMapIr(const cv::Mat& ir, const IrToneMapOptions& options);

// Finds the board in an 8-bit image (CV_8UC1 or CV_8UC3 BGR).
BoardDetection DetectBoard(const cv::Mat& image, const BoardSpec& board,
                           const BoardDetectOptions& options);
// Finds the board in a 16-bit IR amplitude image (tone mapped, upscaled).
BoardDetection DetectBoardIr(const cv::Mat& ir, const BoardSpec& board,
                             const BoardDetectOptions& options);

// Puts detected corners (rows of `cols`, any symmetric labeling) into the
// canonical order described above.
void CanonicalizeCornerOrder(const BoardSpec& board, bool mirrored,
                             std::vector<Eigen::Vector2d>* corners);
// RMS (pixels) of corners about the least-squares homography from the board plane.
double BoardGridRms(const BoardSpec& board, const std::vector<Eigen::Vector2d>& corners);
// The labels of the same corners turned by 180° on the board (for a view
// whose canonical order disagrees with the other cameras').
std::vector<Eigen::Vector2d> TurnCornerOrder180(const std::vector<Eigen::Vector2d>& corners);

struct BoardPose {
  Rigid3 camera_from_board;
  double rms_px = 0.0;  // reprojection RMS over the corners
  double max_px = 0.0;
};

// Planar PnP (IPPE on exactly undistorted corners, then Levenberg–Marquardt
// on the pixel reprojection error through the full camera model).
BoardPose EstimateBoardPose(const CameraModel& camera, const BoardSpec& board,
                            const std::vector<Eigen::Vector2d>& corners);

// Reprojection of board corners through `camera_from_board` (pixels).
std::vector<Eigen::Vector2d> ProjectBoard(const CameraModel& camera, const BoardSpec& board,
                                          const Rigid3& camera_from_board);

}  // namespace hairlab
