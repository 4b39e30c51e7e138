// Strand segments from traced polylines (the paper's Section 4, Figure 5a):
// each polyline is fitted with a least-squares cubic B-spline (uniform knots
// over chord length, one span per `span_length_px`), and represented by 10
// control points (1 head, 8 body, 1 tail) sampled at equal arc length along
// that spline; the polyline is kept as well (pixel coordinates).
//
// Which end is the head (root side) is not in the paper. The choice
// (`head_rule`): "crown" (default) puts the head at the end closer to the
// crown, the top-centre of the hair mask (the topmost hair rows' mean x);
// hair grows from the scalp, and on a real capture the hair region's top is
// the scalp side whatever the room's world frame; "image_up" puts it at the
// end with the smaller image y (right for sensors whose image-up is world-up);
// "none" keeps the tracing order.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/options.h"
#include "core/stage.h"
#include "core/strands2d.h"

namespace hairlab {

struct SegmentOptions {
  std::string head_rule = "crown";  // "crown", "image_up" or "none"
  // The crown: mean x of the hair pixels in the top `crown_rows_share` of the
  // mask's rows, at the mask's top row.
  double crown_rows_share = 0.05;
  // One cubic B-spline span per this much arc length (at least one span).
  double span_length_px = 40.0;

  template <class V>
  void Fields(V& v) {
    v("head_rule", head_rule, "which end is the head: \"crown\", \"image_up\" or \"none\"");
    v("crown_rows_share", crown_rows_share, "share of the mask's top rows that locate the crown");
    v("span_length_px", span_length_px, "arc length per cubic B-spline span, px");
  }
  void Check() const;
};

// Crown point of a hair mask (see SegmentOptions); the image's top-centre when empty.
Eigen::Vector2f CrownPoint(const cv::Mat& mask, const SegmentOptions& options);

// Whether the polyline should be reversed so that its first point is the head.
bool HeadIsLast(const std::vector<Eigen::Vector2f>& polyline, const Eigen::Vector2f& crown,
                const SegmentOptions& options);

// 10 control points on the least-squares cubic B-spline of the polyline.
std::array<Eigen::Vector2f, kControlPointsPerSegment> FitControlPoints(
    const std::vector<Eigen::Vector2f>& polyline, const SegmentOptions& options);

struct SegmentsSummary : Summary<SegmentsSummary> {
  SegmentsSummary() : Summary("segments") {}
  int64_t segments = 0;  // segments made
  int64_t flipped = 0;   // polylines reversed so that the head comes first
  double crown_x = 0;    // the crown point, color px
  double crown_y = 0;
  template <class V>
  void Fields(V& v) {
    v("segments", segments, "segments made");
    v("flipped", flipped, "polylines reversed, head first");
    v("crown_x", crown_x, "crown point x, px", Combine::kMax);
    v("crown_y", crown_y, "crown point y, px", Combine::kMax);
  }
};

// Segments with ids 0..n-1 in polyline order, heads first.
std::vector<Segment2D> MakeSegments(const std::vector<std::vector<Eigen::Vector2f>>& polylines,
                                    const cv::Mat& mask, const SegmentOptions& options,
                                    SegmentsSummary* summary = nullptr);

}  // namespace hairlab
