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
  // Mixed depth: drop a sample whose depth pixel's (2 fit_radius_px + 1)^2
  // window fits no plane (WindowPlaneFitRms, as ICP), the threshold
  // fit_rms_scale times the hair's median fit rms (max_fit_rms_m when the
  // scale is 0; both 0 = off). Off: on `default` hair windows fit within 1-3 mm
  // near or far from the strand, and 2.5 mm raised the mean error.
  double max_fit_rms_m = 0.0;
  double fit_rms_scale = 0.0;
  int fit_radius_px = 2;
  // Robust line fit of depth along the strand (trimmed least squares over
  // robust_window samples, three rounds at 2.5 sigma = 1.4826 MAD, at least
  // robust_min_sigma_m): drops the runs mixed with the hair behind where a
  // strand crosses a ribbon gap, too long for the median. 25 samples and 5 mm
  // lower `default`'s mean error (2.49 -> 2.33 mm at F1 2mm_20deg 0.423 ->
  // 0.430); 3 mm dropped too much on the noisier regression scene.
  int robust_window = 25;  // samples, ~37 mm (0 = off)
  double robust_max_deviation_m = 0.005;
  double robust_min_sigma_m = 0.001;
  // Drop a sample whose depth pixel is brighter in range-corrected IR
  // (SensorCloud::ir_reflectance) than this times the hair's median (0 or no
  // IR: off): the depth camera, 5 cm beside the color camera, sees the skin
  // or wall past the strand, and those reflect several times more at 850 nm.
  // 1.25 (of 3, 2, 1.5, 1.25, 1.1 on `default`: mean error 3.98 -> 2.52 mm)
  // keeps a margin for lighter hair (blonde 0.4 against skin 0.6).
  double max_ir_ratio = 1.25;
  int min_points = 5;  // shorter pieces are dropped
  double min_length_m = 0.008;
  bool orient_roots_up = true;  // root = the end higher along the rig's up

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
  }
  void Check() const;
};

struct LiftSummary : Summary<LiftSummary> {
  LiftSummary() : Summary("lift") {}
  int64_t strands_in = 0, strands_out = 0;
  int64_t samples = 0, holes_filled = 0, unmapped = 0, outliers = 0, splits = 0;
  int64_t mixed_depth = 0;       // samples dropped by the window plane-fit test
  int64_t robust_outliers = 0;   // samples dropped by the robust line fit
  int64_t bright = 0;            // samples dropped by the IR test
  double ir_threshold = 0;       // the IR test's threshold (0: off)
  double fit_threshold_mm = 0;   // the mixed-depth threshold used, mm (0: off)
  int64_t off_hair_pixels = 0;   // masked, mapped color pixels dropped by HairSurfaceDepth
  template <class V>
  void Fields(V& v) {
    v("strands_in", strands_in, "2D strands in");
    v("strands_out", strands_out, "3D strands out");
    v("samples", samples, "samples along the 2D strands");
    v("holes_filled", holes_filled, "samples without depth filled along the strand");
    v("unmapped", unmapped, "samples left without depth");
    v("outliers", outliers, "samples off the strand's running median depth");
    v("splits", splits, "strands split at depth jumps");
    v("mixed_depth", mixed_depth, "samples dropped by the plane-fit test");
    v("robust_outliers", robust_outliers, "samples dropped by the robust line fit");
    v("bright", bright, "samples dropped by the IR test");
    v("ir_threshold", ir_threshold, "the IR test's threshold (0: off)", Combine::kMax);
    v("fit_threshold_mm", fit_threshold_mm, "the plane-fit threshold, mm (0: off)", Combine::kMax);
    v("off_hair_pixels", off_hair_pixels, "mapped hair pixels off the hair surface");
  }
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

struct LiftInputs {
  const Sensor& sensor;
  int sensor_index = 0;        // recorded in each lifted strand (Strand3D::sensor)
  const SensorCloud& cloud;    // the sensor's cloud, in the world frame
  const Strands2D& strands;    // the 2D strands to lift (color pixels)
  Eigen::Vector3f up{0, 1, 0};  // the rig's up (EstimateUp), for orient_roots_up
  cv::Mat hair_mask;           // CV_8UC1 color size; empty: every mapped pixel is used
};

Strands3D LiftStrands(const LiftInputs& inputs, const LiftOptions& options,
                      LiftSummary* summary = nullptr);

}  // namespace hairlab
