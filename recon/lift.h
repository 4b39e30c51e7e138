// Lifting 2D strands to 3D (the paper's Section 5.2: "project 2D guide hair
// strands onto 3D point clouds" through the Kinect coordinate mapping).
//
// Takes one sensor (aligned pose), its cloud's color<->depth mapping and its
// 2D strands (color pixels); gives 3D strands in the world frame. Robust to
// the depth map's faults on hair:
//  - holes: where no depth maps to a sample, the nearest mapped color pixel
//    within `search_radius_px` is used;
//  - flying pixels / outliers: a sample whose depth differs from the running
//    median of its neighbours along the strand by more than
//    `max_depth_deviation_m` is dropped;
//  - depth jumps (a strand crossing an occluding edge): the strand is split
//    where consecutive samples differ in depth by more than `max_jump_m`, and
//    across gaps (unmapped or rejected samples) longer than `max_gap_samples`;
//  - mixed depth (optional): samples whose depth pixel's window fits no
//    plane (WindowPlaneFitRms, the test ICP uses) are dropped, and samples
//    off a robust line fit of depth along the strand's samples
//    (`robust_window`): a strand is smooth in depth, the mixed runs where it
//    crosses a ribbon gap are not;
//  - skin and walls behind the hair: a sample whose depth pixel is much
//    brighter in range-corrected IR than the hair (`max_ir_ratio`) is not on
//    hair: where hair hangs in front of the face the depth camera, 5 cm
//    beside the color camera, sees the skin past the strand;
//  - off-hair depth: with the 2D hair mask given, only color pixels on the
//    mask whose depth belongs to a large depth-connected component of the
//    masked mapping are used (HairSurfaceDepth): where hair tips hang in front
//    of the floor or a wall the depth camera sees through them, and those
//    pixels form small components disconnected in depth from the hair;
//  - noise: the image position is smoothed along the strand with a Gaussian
//    of `smooth_xy_px` (the traced skeleton is a pixel staircase whose
//    tangents are off by up to 45 degrees), and depth by a local straight-line
//    fit over `smooth_window` samples (the Kinect's ~1.5 mm depth noise over
//    ~2 mm depth pixels would otherwise tilt the tangents far out of the image
//    plane; a line fit keeps the ends unbiased and as smooth as the middle).
// Each strand is then oriented so that point 0, its root, is the end higher
// along `up` (the rig's up from the sensors' image -y axes; see EstimateUp).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/hair.h"
#include "core/sensor.h"
#include "core/stage.h"
#include "core/strands2d.h"
#include "recon/point_cloud.h"
#include "recon/trace.h"

namespace hairlab {

// A 3D strand in the world frame, root first, with where it came from.
struct Strand3D {
  std::vector<Eigen::Vector3f> points;
  int sensor = -1;         // index of the sensor it was lifted from
  int source_strand = -1;  // index of the 2D strand
};
using Strands3D = std::vector<Strand3D>;

HairModel ToHairModel(const Strands3D& strands);

struct LiftOptions {
  bool enabled = true;
  double sample_step_px = 2.0;           // ~1.9 mm at 1 m with the Kinect v2 color camera
  int search_radius_px = 4;              // hole filling window (about 1.3 depth pixels)
  int median_window = 9;                 // samples in the running median
  double max_depth_deviation_m = 0.008;  // ~6 sigmas of depth noise at 1 m
  double max_jump_m = 0.012;             // split between consecutive samples
  int max_gap_samples = 5;    // split where more samples in a row are unmapped or rejected
  double smooth_xy_px = 3.0;  // Gaussian sigma on image positions (0 = off)
  int smooth_window = 25;     // local line fit on depth (samples, odd; 1 = off): ~37 mm at 0.8 m
  bool surface_components = true;  // with a hair mask: keep only large depth components
  double component_jump_m = 0.01;  // neighbouring color pixels closer in depth are connected
  // Components smaller than this share of the largest are off-hair.
  double min_component_share = 0.1;
  // Mixed depth: a sample is dropped when the depth pixel it maps to has a
  // window of (2 fit_radius_px + 1)^2 depth pixels that fits no plane
  // (WindowPlaneFitRms, shared with ICP's test): where ribbons leave gaps the
  // ToF sum mixes hair with the neck or wall behind into depths in between,
  // too smooth along the strand for the median test. Off by default: on the
  // simulated captures the window fit does not single out the mixed samples
  // (hair windows fit within 1-3 mm whether near or far from the true
  // strand; default seed 1: 2.5 mm gave mean error 4.04 against 3.98 mm
  // off, 2 or 3 times the hair's median 3.95). The threshold is
  // fit_rms_scale times the median fit rms over the hair's depth pixels (the
  // capture's own noise on hair; max_fit_rms_m when fit_rms_scale = 0;
  // both 0 = off).
  double max_fit_rms_m = 0.0;
  double fit_rms_scale = 0.0;
  int fit_radius_px = 2;
  // Outliers against a robust straight-line fit of depth along the strand:
  // for each sample, a line is fitted to the kept samples within
  // robust_window / 2 samples of it by trimmed least squares (three rounds,
  // each dropping residuals beyond 2.5 robust sigmas, sigma = 1.4826 MAD, at
  // least robust_min_sigma_m); a sample farther than robust_max_deviation_m
  // from its line is dropped. A strand is one hair, smooth in depth over a few
  // centimetres; where it crosses a gap between ribbons the depth pixels mix
  // it with the hair or head behind, in runs too long for a 9-sample median.
  // Measured on default seed 1 (mean error / F1 2mm_20deg): without the IR
  // test, off 4.03 / 0.396, 25 samples and 3 mm 3.84 / 0.395, 4 mm
  // 3.89 / 0.400, 41 samples and 4 mm 3.86 / 0.397; with the IR test at 1.5,
  // 2.62 / 0.408 -> 2.35 / 0.421 (25 samples, 3 mm). With the IR test at
  // 1.25, F1 2mm_20deg / mean error: default seed 1 off 0.423 / 2.49 mm,
  // 3 mm 0.434 / 2.25, 5 mm 0.430 / 2.33; seed 2 off 0.461 / 2.32, 3 mm
  // 0.464 / 2.10, 5 mm 0.467 / 2.10; but regress_small (4 depth sub-rays,
  // noisier) off 0.265, 3 mm 0.234, 5 mm 0.254: 3 mm drops too many of
  // its samples. 5 mm keeps default's error under 2.5 mm at a third of the
  // regression scene's cost. A noise-relative limit is the better rule.
  int robust_window = 25;  // samples, ~37 mm (0 = off)
  double robust_max_deviation_m = 0.005;
  double robust_min_sigma_m = 0.001;
  // Off-hair depth by its IR brightness: a sample is dropped when the depth
  // pixel it maps to is brighter, in range-corrected IR amplitude
  // (SensorCloud::ir_reflectance), than max_ir_ratio times the median over
  // the hair's depth pixels. The depth camera sits 5 cm beside the color
  // camera: where hair hangs in front of the face or neck, a color pixel on
  // a strand often maps to the skin the depth camera sees past it (whole
  // strands lifted onto the cheek, 4-5 cm off any hair), and the depth
  // pixels of ribbon gaps mix hair with skin or wall. Skin and walls reflect
  // several times more at 850 nm than dark hair. 0 = off; without IR, off.
  // Measured (default seed 1, mean error / F1 2mm_20deg): off 3.98 / 0.395,
  // 3: 3.46 / 0.394, 2: 2.97 / 0.399, 1.5: 2.62 / 0.408, 1.25: 2.52 / 0.418,
  // 1.1: 2.34 / 0.437. 1.25 keeps a margin for hair whose IR varies more
  // (lighter hair is brighter, nearer skin: blonde 0.4 against skin 0.6).
  double max_ir_ratio = 1.25;
  int min_points = 5;  // shorter pieces are dropped
  double min_length_m = 0.008;
  bool orient_roots_up = true;  // root = the end higher along the rig's up
  // Orientation-field streamlines added to the 2D strands before lifting
  // (reconstruct.cc; see TraceStreamlines in trace.h for why).
  StreamlineOptions streamlines;

  template <class V>
  void Fields(V& v) {
    v("enabled", enabled, "lift 2D strands to 3D");
    v("sample_step_px", sample_step_px, "sampling step along 2D strands (color px)");
    v("search_radius_px", search_radius_px, "window searched for depth in holes");
    v("median_window", median_window, "running median window (samples)");
    v("max_depth_deviation_m", max_depth_deviation_m, "outlier rejection against the median");
    v("max_jump_m", max_jump_m, "split at depth jumps larger than this");
    v("max_gap_samples", max_gap_samples, "split across gaps of more unmapped/rejected samples");
    v("smooth_xy_px", smooth_xy_px,
      "Gaussian sigma on image positions along the strand (px; 0 = off)");
    v("smooth_window", smooth_window,
      "local line fit on depth along the strand (samples, odd; 1 = off)");
    v("surface_components", surface_components,
      "with a hair mask: drop small depth components (off-hair)");
    v("component_jump_m", component_jump_m, "depth step that separates components (color pixels)");
    v("min_component_share", min_component_share,
      "components below this share of the largest are dropped");
    v("max_fit_rms_m", max_fit_rms_m,
      "mixed depth: largest plane-fit rms of a sample's depth window (0 = off)");
    v("fit_rms_scale", fit_rms_scale,
      "mixed depth: threshold = this times the hair's median fit rms (0 = max_fit_rms_m)");
    v("fit_radius_px", fit_radius_px, "mixed depth: window radius (depth pixels)");
    v("robust_window", robust_window,
      "robust line fit of depth along the strand: window (samples; 0 = off)");
    v("robust_max_deviation_m", robust_max_deviation_m,
      "robust line fit: drop samples farther than this from their line");
    v("robust_min_sigma_m", robust_min_sigma_m, "robust line fit: smallest robust sigma");
    v("max_ir_ratio", max_ir_ratio,
      "drop samples whose depth pixel is this many times brighter in IR than the hair (0 = off)");
    v("min_points", min_points, "drop lifted pieces with fewer points");
    v("min_length_m", min_length_m, "drop lifted pieces shorter than this");
    v("orient_roots_up", orient_roots_up, "point 0 = the end higher along the rig's up");
    v("streamlines", streamlines);
  }
  void Check() const;
};

struct LiftSummary {
  StageSummary stage{"lift"};
  int64_t strands_in = 0, strands_out = 0;
  int64_t samples = 0, holes_filled = 0, unmapped = 0, outliers = 0, splits = 0;
  int64_t mixed_depth = 0;       // samples dropped by the window plane-fit test
  int64_t robust_outliers = 0;   // samples dropped by the robust line fit
  int64_t bright = 0;            // samples dropped by the IR test
  double ir_threshold = 0;       // the IR test's threshold (0: off)
  double fit_threshold_m = 0;    // the mixed-depth threshold used (0: off)
  int64_t off_hair_pixels = 0;  // masked, mapped color pixels dropped by HairSurfaceDepth
  std::string BriefReport() const { return stage.BriefReport(); }
};

// The rig's up direction: the mean of the sensors' image-up (-y) axes in the
// world. Kinects stand upright on a real rig too; recon never assumes +y.
Eigen::Vector3f EstimateUp(const std::vector<Sensor>& sensors);

// The mapping restricted to the hair: color_depth where `hair_mask` (CV_8UC1,
// color size, nonzero = hair) is set and the pixel lies in a 4-connected
// component (neighbours within component_jump_m in depth) of at least
// min_component_share of the largest component's size; 0 elsewhere.
// `dropped` counts the masked, mapped pixels removed.
cv::Mat HairSurfaceDepth(const cv::Mat& color_depth, const cv::Mat& hair_mask,
                         const LiftOptions& options, int64_t* dropped = nullptr);

// `hair_mask` may be empty: then every mapped pixel is used.
Strands3D LiftStrands(const Sensor& sensor, int sensor_index, const SensorCloud& cloud,
                      const Strands2D& strands2d, const Eigen::Vector3f& up,
                      const LiftOptions& options, LiftSummary* summary = nullptr,
                      const cv::Mat& hair_mask = cv::Mat());

}  // namespace hairlab
