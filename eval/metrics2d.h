// 2D metrics of one sensor's reconstruction (the paper's Section 4 output:
// orientation map, hair mask, 2D strands) against the truth images of a
// synthetic capture (core/truth.h).
//
// - orientation_error_deg.{mean, median, share_below_10}: the undirected
//   angle (mod 180 degrees) between the estimated and the true orientation,
//   over the pixels of the true hair mask where both are defined (the
//   estimate is NaN off its own mask; how much of the true hair it covers is
//   mask_iou's business). share_below_10: error < 10 degrees.
// - mask_iou: |estimated mask AND true mask| / |OR| (255 = hair; >= 128 counts).
// - strands2d_on_hair_share: the share of the 2D strands' polyline pixels
//   (each polyline rasterised at <= 1 px steps, every pixel counted once per
//   strand) that lie on the true hair mask.
// - connections: consecutive segment pairs in the 2D strands (the joins
//   grow-and-connect made).
// - connection_correct_share: a connection is correct when its two segments
//   belong to the same wisp. A segment's true strand is the most frequent
//   true strand id (truth strand_id.exr) over its rasterised polyline pixels
//   (ties: the lower id); its wisp is that strand's wisp id. A segment whose
//   pixels carry no strand id at all has no wisp, and a connection touching
//   it counts as incorrect. For a truth without wisp ids, WispsByRootGrid
//   clusters the strands by root position.
// Undefined values (no pixel to compare, no union, no strand point, no
// connection) are std::nullopt (JSON null).
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/hair.h"
#include "core/json_io.h"
#include "core/strands2d.h"
#include "core/truth.h"

namespace hairlab {

// Undirected difference of two orientations (radians, any range), degrees in [0, 90].
double OrientationDifferenceDeg(double a_rad, double b_rad);

// What a reconstruction folder holds for one sensor; empty Mats / null = absent.
struct SensorPrediction2D {
  cv::Mat orientation;                  // CV_32FC1 radians, NaN off the mask; color size
  cv::Mat mask;                         // CV_8UC1, color size
  const Strands2D* strands2d = nullptr;
};

struct SensorMetrics2D {
  using Value = std::optional<double>;
  Value orientation_mean_deg, orientation_median_deg, orientation_share_below_10;
  Value mask_iou;
  Value strands2d_on_hair_share;
  std::optional<int64_t> connections;
  Value connection_correct_share;
  int64_t orientation_pixels = 0;  // pixels compared

  // {"orientation_error_deg": {"mean", "median", "share_below_10"}, "mask_iou",
  //  "strands2d_on_hair_share", "connections", "connection_correct_share"}
  Json ToJson() const;
};

// `wisp_of_strand`: wisp id per true strand (strand ids index it).
SensorMetrics2D ComputeSensorMetrics2D(const SensorPrediction2D& prediction,
                                       const TruthSensorImages& truth,
                                       std::span<const int32_t> wisp_of_strand);

// Wisps for a strand model without them: strands whose roots fall in the same
// cube of side `cell_mm` (a grid from the origin) share a wisp; ids in order
// of first appearance.
std::vector<int32_t> WispsByRootGrid(const HairModel& hair, double cell_mm = 10.0);

// Pixels of a polyline rasterised at <= 1 px steps, rounded, inside
// width x height, each pixel once (in order of first visit).
std::vector<cv::Point> RasterizePolyline(std::span<const Eigen::Vector2f> polyline, int width,
                                         int height);

}  // namespace hairlab
