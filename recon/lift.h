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
//    where consecutive samples differ in depth by more than `max_jump_m`;
//  - noise: depth (only; the image position is the accurate part) is smoothed
//    along the strand over `smooth_window` samples before unprojecting.
// Each strand is then oriented so that point 0, its root, is the end higher
// along `up` (the rig's up from the sensors' image -y axes; see EstimateUp).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/hair.h"
#include "core/sensor.h"
#include "core/stage.h"
#include "core/strands2d.h"
#include "recon/point_cloud.h"

namespace hairlab {

// A 3D strand in the world frame, root first, with where it came from.
struct Strand3D {
  std::vector<Eigen::Vector3f> points;
  int sensor = -1;        // index of the sensor it was lifted from
  int source_strand = -1;  // index of the 2D strand
};
using Strands3D = std::vector<Strand3D>;

HairModel ToHairModel(const Strands3D& strands);

struct LiftOptions {
  bool enabled = true;
  double sample_step_px = 2.0;    // ~1.9 mm at 1 m with the Kinect v2 color camera
  int search_radius_px = 4;       // hole filling window (about 1.3 depth pixels)
  int median_window = 9;          // samples in the running median
  double max_depth_deviation_m = 0.008;  // ~6 sigmas of depth noise at 1 m
  double max_jump_m = 0.012;      // split between consecutive samples
  int smooth_window = 7;          // box filter on depth along the strand (odd; 1 = off)
  int min_points = 5;             // shorter pieces are dropped
  double min_length_m = 0.008;
  bool orient_roots_up = true;    // root = the end higher along the rig's up

  template <class V>
  void Fields(V& v) {
    v("enabled", enabled, "lift 2D strands to 3D");
    v("sample_step_px", sample_step_px, "sampling step along 2D strands (color px)");
    v("search_radius_px", search_radius_px, "window searched for depth in holes");
    v("median_window", median_window, "running median window (samples)");
    v("max_depth_deviation_m", max_depth_deviation_m, "outlier rejection against the median");
    v("max_jump_m", max_jump_m, "split at depth jumps larger than this");
    v("smooth_window", smooth_window, "depth smoothing along the strand (samples, odd)");
    v("min_points", min_points, "drop lifted pieces with fewer points");
    v("min_length_m", min_length_m, "drop lifted pieces shorter than this");
    v("orient_roots_up", orient_roots_up, "point 0 = the end higher along the rig's up");
  }
  void Check() const;
};

struct LiftSummary {
  StageSummary stage{"lift"};
  int64_t strands_in = 0, strands_out = 0;
  int64_t samples = 0, holes_filled = 0, unmapped = 0, outliers = 0, splits = 0;
  std::string BriefReport() const { return stage.BriefReport(); }
};

// The rig's up direction: the mean of the sensors' image-up (-y) axes in the
// world. Kinects stand upright on a real rig too; recon never assumes +y.
Eigen::Vector3f EstimateUp(const std::vector<Sensor>& sensors);

Strands3D LiftStrands(const Sensor& sensor, int sensor_index, const SensorCloud& cloud,
                      const Strands2D& strands2d, const Eigen::Vector3f& up,
                      const LiftOptions& options, LiftSummary* summary = nullptr);

}  // namespace hairlab
