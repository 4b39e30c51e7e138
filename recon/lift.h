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
