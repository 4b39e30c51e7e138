// Sensor-realism statistics: four numbers that compare a depth and color frame
// of the simulator with a real Kinect v2 frame by the same code on both
// (docs/simulator.md, "Matching the real sensor"). They read only the written
// images (depth.png in mm, the color image), never truth.
//
//  - Flying share. A pixel is on a depth discontinuity when it is valid and the
//    range (max - min) of the valid depths in its 3x3 neighbourhood exceeds
//    100 mm; it is flying when its depth is more than 30 mm from both that
//    minimum and that maximum. The share is flying / discontinuity pixels.
//    The same share per bin of the jump (the 3x3 range) separates the scene
//    from the sensor: in the real frames a room's 100-200 mm steps have half
//    their edge pixels flying, jumps of a metre or more a tenth, so a frame's
//    share follows the jumps its scene has.
//  - Step pixels: a pixel whose two neighbours on opposite sides (left and
//    right, or above and below) are valid and differ by more than 500 mm,
//    once per such pair: the shares that are invalid, within 30 mm of the
//    nearer or of the farther neighbour, or between. A real Kinect v2
//    (libfreenect2's bilateral filter and its max-edge test) drops most of
//    them; the pixels that stay read one side, not between.
//  - Invalid share: pixels with depth 0 over all pixels.
//  - Plane sigma. On the 9x9 blocks of a grid over the image with every pixel
//    valid, z = a x + b y + c is fitted by least squares (x, y in pixels, z in
//    mm); a block whose largest |residual| is under 10 mm is kept, its sigma
//    the residual standard deviation with 3 degrees of freedom removed. Per
//    500 mm bin of the block's mean depth: the count and the median sigma.
//  - Edge rise. On a checkerboard in the color image, the 10-90 % distance of
//    the intensity profile perpendicular to each inner square edge at its
//    midpoint (between two adjacent inner corners), median over the board.
//    Near-frontal views are those whose square side is at least 0.9 x the
//    largest square side seen (NearFrontal).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace hairlab {

struct PlaneSigmaBin {
  double lo_mm = 0, hi_mm = 0;  // [lo, hi) of the blocks' mean depth
  int blocks = 0;
  double median_sigma_mm = 0;   // 0 when blocks == 0
};

struct FlyingBin {
  double lo_mm = 0, hi_mm = 0;  // (lo, hi] of the discontinuity's 3x3 range
  int64_t discontinuity = 0;
  int64_t flying = 0;
  double share = 0;             // flying / discontinuity (0 when none)
};

struct DepthRealismStats {
  int64_t pixels = 0;
  int64_t invalid = 0;
  double invalid_share = 0;
  int64_t discontinuity = 0;  // valid pixels with a 3x3 range > 100 mm
  int64_t flying = 0;         // of those, > 30 mm from both the min and the max
  double flying_share = 0;    // flying / discontinuity (0 when none)
  // Per jump: (100, 200], (200, 300], (300, 500], (500, 1000], (1000, 2000],
  // (2000, inf) mm.
  std::vector<FlyingBin> flying_by_jump;
  int64_t step_pixels = 0;  // (pixel, direction) pairs across a > 500 mm step
  double step_invalid = 0, step_near = 0, step_far = 0, step_between = 0;  // shares of those
  std::vector<PlaneSigmaBin> plane_sigma;  // 500 mm bins from 500 to 4500 mm
  // The bin holding depth_mm (nullptr outside 500-4500 mm).
  const PlaneSigmaBin* Bin(double depth_mm) const;
};

// The three depth statistics of one CV_16UC1 depth image (mm, 0 = invalid).
DepthRealismStats MeasureDepthRealism(const cv::Mat& depth_mm);

struct EdgeRiseStats {
  bool found = false;      // the board was detected
  int edges = 0;           // profiles measured
  double median_rise_px = 0;
  double square_px = 0;    // median distance between adjacent inner corners
};

// The edge rise of a checkerboard of `inner_cols` x `inner_rows` inner corners
// in an 8-bit color (BGR) or grey image. found = false when it is not detected.
EdgeRiseStats MeasureEdgeRise(const cv::Mat& image, int inner_cols, int inner_rows);

// The 10-90 % rise of a step profile sampled every `spacing` (the result is in
// its units): the two levels are the means of the outer fifth at each end, the
// rise is from the last 10 % crossing before the first 90 % crossing to that
// one; negative when the profile is no step (levels closer than 10 of 255).
double StepRise(const std::vector<double>& profile, double spacing);

// Indices of the near-frontal views: found and square_px >= 0.9 x the largest.
std::vector<int> NearFrontal(const std::vector<EdgeRiseStats>& views);

// One line per statistic, for a table: "invalid 5.2 %  flying 0.43 (n=...)  sigma ...".
// The flying share per jump is FormatFlyingByJump's.
std::string FormatDepthRealism(const DepthRealismStats& s);

// "flying by jump mm: 100-200 0.54 (3155) 200-300 ...  steps > 500 mm: ..."
// (bins with pixels, then the step pixels' shares).
std::string FormatFlyingByJump(const DepthRealismStats& s);

}  // namespace hairlab
