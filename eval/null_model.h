// The no-information baseline of the strand metrics (`null_model`):
// strands that know where the hair is and nothing about how it runs. In dense
// hair a point anywhere in the hair volume lies near some true strand, and
// straight hair is vertical everywhere, so vertical lines laid on the hair's
// depth surface already score well at 3 mm / 30 degrees; the evaluation
// scores this baseline with the same code and reports it beside every result,
// so a reader sees the margin and not only the number.
//
// Construction, from the capture alone plus the true hair mask:
//  1. Per sensor, the hair depth pixels: depth pixels whose depth (depth.png
//     + depth_offset_mm, the capture's calibration, not the truth's) is valid
//     and whose point, mapped into the color camera through color_from_depth,
//     lands on the true hair mask (truth/<sensor>/hair_mask.png) and is not
//     hidden there from the color camera: the color camera, 52 mm beside the
//     depth camera, sees hair where the depth camera looks past a silhouette
//     onto the wall, so without this test wall points 1 m behind the hair
//     pass for hair. The test is libfreenect2's z-buffer filter (docs/references.md):
//     a point farther than `occlusion_tolerance_mm` behind the nearest point
//     mapped near its color pixel is occluded. Their depth
//     is median-filtered over the valid hair depths of a `depth_median_px`
//     window (the Kinect's ~1.5 mm noise would otherwise make the walk below
//     zig-zag in depth and lose its tangents, weakening the baseline unfairly).
//  2. Strand i (of as many as asked, each with its asked length) draws from
//     Rng(seed, {i}): a seed pixel uniformly among all sensors' hair depth
//     pixels and a point uniformly in its footprint; its root is the filtered
//     surface's point there, in the world frame (the views' poses: the
//     reconstruction's registration or the capture's, `registration`).
//  3. The strand walks along `gravity` (-y, the simulator's down) in steps of
//     `step_mm`; after each step the point is re-projected into the seed's
//     depth camera (continuous pixel coordinates) and snapped onto the
//     filtered depth surface there (bilinear over the valid hair neighbours).
//     It stops when it has its length, leaves the image or the hair mask,
//     or jumps by more than `max_jump_mm` (a depth edge).
//  4. A walk that ends short is retried from a new seed pixel, up to
//     `attempts` times; the longest walk is kept (so the baseline's strands
//     are at most, and mostly exactly, as long as the prediction's).
//     Walks of fewer than two points are dropped.
// Results are the same at any thread count (one Rng stream per strand).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/hair.h"
#include "core/sensor.h"

namespace hairlab {

struct NullModelOptions {
  bool enabled = true;
  int64_t seed = 1;
  double step_mm = 1.0;                          // the metrics' resampling step
  std::array<double, 3> gravity = {0, -1, 0};    // the simulator's world frame: +y up
  int depth_median_px = 5;                       // odd window; 1 = no filter
  double max_jump_mm = 10.0;                     // a depth edge ends the walk
  int attempts = 10;                             // seeds tried per strand
  double occlusion_tolerance_mm = 10.0;          // libfreenect2's filter_tolerance (1 cm)
  // Whose registration places the views' strands in the world: "recon", the
  // reconstruction's rig.json (its refined poses and depth offsets, taken to
  // the truth's frame as the prediction is), so the baseline knows where the
  // hair is as well as the prediction does; or "capture", the capture's
  // written calibration (whose non-reference poses are off by the
  // simulator's calibration error: with 1 deg and 10 mm the baseline's
  // precision 2mm_20deg varied by 0.05-0.22 between seeds 1 and 2 of every
  // split scene). Without a rig.json (a strands file scored alone), the
  // capture's.
  std::string registration = "recon";

  template <class V>
  void Fields(V& v) {
    v("enabled", enabled, "score the no-information baseline beside the prediction");
    v("seed", seed, "random seed of the seed pixels");
    v("step_mm", step_mm, "walk step, mm");
    v("gravity", gravity, "walk direction in the world frame (normalised)");
    v("depth_median_px", depth_median_px, "median window over hair depths, pixels (odd)");
    v("max_jump_mm", max_jump_mm, "a snap moving the point farther than this ends the walk");
    v("attempts", attempts, "seed pixels tried per strand before keeping the longest walk");
    v("occlusion_tolerance_mm", occlusion_tolerance_mm,
      "a depth point this far behind the nearest one near its color pixel is hidden there, mm");
    v("registration", registration,
      "poses placing the views' strands: recon (the reconstruction's rig.json) or capture");
  }
  void Check() const;
};

// One sensor's inputs: calibration as recorded in capture.json, its depth
// frame, and the true hair mask (color camera size, 255 = hair).
struct NullModelView {
  Sensor sensor;
  cv::Mat depth_mm;   // CV_16UC1, raw depth.png
  cv::Mat hair_mask;  // CV_8UC1
};

struct NullModelSummary {
  int64_t strands_asked = 0;
  int64_t strands_built = 0;
  int64_t hair_pixels = 0;  // over all sensors
  double length_asked_m = 0;
  double length_built_m = 0;
  double seconds = 0;
  std::string BriefReport() const;
};

// `lengths_m`: one per strand wanted. Throws Error when no sensor has a hair
// depth pixel but strands are asked.
HairModel BuildNullModel(const std::vector<NullModelView>& views, std::span<const double> lengths_m,
                         const NullModelOptions& options, NullModelSummary* summary = nullptr);

}  // namespace hairlab
