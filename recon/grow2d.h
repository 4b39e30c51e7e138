// Grow-and-connect of 2D strand segments into long strands (the paper's
// Section 4, Figure 5b, Steps 1-5):
//
//   Step 1: every strand grows at both ends by `grow_step_px` along its end
//           tangent (after k rounds an end reaches k * grow_step_px);
//   Step 2: distance between each end and the ends of other strands: the
//           "mutual reach" max(d(A, grown end of B), d(B, grown end of A)), where
//           d(P, grown end) is the distance from point P to the straight piece the
//           end has grown (so two pieces of one line reach each other, while a
//           crossing line's end, off to the side, stays away);
//   Step 3: pairs in increasing distance, each end used once (greedy matching);
//   Step 4: a pair closer than `connect_distance_px` is connected;
//   Step 5: repeat `iterations` times.
//
// Which end is head or tail does not restrict a connection (the paper's Step 2
// looks at "the head/tail point"); a joined strand is re-oriented with the
// segments' head rule, and each segment is flipped to run head to tail with it.
// Segment ids are kept: a strand lists its segments head to tail.
//
// `check_direction` (off by default, the paper has none) rejects pairs whose
// end tangents turn by more than `max_turn_deg`. Weaker and on by default,
// `require_facing` rejects pairs whose ends grow the same way (outward
// directions at less than 90 deg): such a join folds a strand back on itself
// (the two upper arms of a crossing, a "V"), which growing toward each other
// cannot produce.
//
// On the tune scenes (`default`, `wavy`; tools/sim_wisps "joins", "cues")
// wrong joins (different wisps) come mostly from segments that straddle
// wisps, not from the join's geometry: no cue recon has (gap, turn, lateral
// offset, depth step, colour, confidence, or a regression on all of them)
// selects joins to 90 % correct at 100 per view, as wisps interleave every
// 2 px. The measurements behind the defaults below are in this header at
// commit b845650 and in results/thresholds.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "core/options.h"
#include "core/stage.h"
#include "core/strands2d.h"
#include "recon/segments.h"

namespace hairlab {

struct Grow2DOptions {
  bool enabled = true;        // false: every segment is its own strand (an ablation)
  double grow_step_px = 4.0;  // Step 1 increment, px
  // Step 4 threshold, px (the paper gives none); 2 px joined under 100
  // segments per view, 4 px half as many more at the same correct share.
  double connect_distance_px = 4.0;
  int iterations = 5;               // Step 5 repetitions
  double tangent_length_px = 8.0;   // end tangent: arc length along the control polygon, px
  bool require_facing = true;       // reject ends that grow the same way (a fold)
  // The straight gap within this of each end's outward direction, deg (0:
  // off): stops the arms of a 60 deg crossing meeting across the junction.
  double max_gap_angle_deg = 25.0;
  double gap_angle_min_px = 4.0;  // shorter gaps skip that test (pixel noise); the connect distance
  bool check_direction = false;   // the turn test (the paper has none; it removes right joins alike)
  double max_turn_deg = 30.0;     // deg, with check_direction
  // The other end within this of each grown end's line, px (0: off); off:
  // right and wrong joins lie 0.3-4.6 px off alike.
  double max_lateral_px = 0.0;
  // Each end's tangent within this of the field, deg (0: off); off: it adds
  // nothing to the gap test below.
  double max_end_field_deg = 0.0;
  // The gap within this of the field at its midpoint, deg (0: off); 20 deg
  // (the trace field cut's) raises the correct share 0.01-0.03 per view.
  double max_gap_field_deg = 20.0;
  // The two ends' depths (median over depth_end_px) within this, mm (0: off;
  // on, pipeline2d maps the depth to color pixels, 50-110 ms per view); off:
  // it removes a right join for every two wrong ones and worsens the 3D error.
  double max_depth_step_mm = 0.0;
  double depth_end_px = 10.0;  // px

  template <class V>
  void Fields(V& v) {
    v("enabled", enabled, "grow-and-connect (false: one strand per segment)");
    v("grow_step_px", grow_step_px, "growth per round at each end, px (Step 1)");
    v("connect_distance_px", connect_distance_px, "connect ends closer than this, px (Step 4)");
    v("iterations", iterations, "rounds of grow and connect (Step 5)");
    v("tangent_length_px", tangent_length_px, "arc length over which end tangents are measured, px");
    v("require_facing", require_facing, "reject joins of ends that grow the same way (a fold)");
    v("max_gap_angle_deg", max_gap_angle_deg,
      "largest angle between the gap and either end's direction, deg (0: off)");
    v("gap_angle_min_px", gap_angle_min_px, "gaps shorter than this skip the gap angle test, px");
    v("check_direction", check_direction, "reject joins that turn by more than max_turn_deg");
    v("max_turn_deg", max_turn_deg, "largest turn of a join when check_direction, deg");
    v("max_lateral_px", max_lateral_px,
      "largest offset of the other end from a grown end's line, px (0: off)");
    v("max_end_field_deg", max_end_field_deg,
      "largest deviation of an end's tangent from the orientation field, deg (0: off)");
    v("max_gap_field_deg", max_gap_field_deg,
      "largest deviation of the gap from the orientation field, deg (0: off)");
    v("max_depth_step_mm", max_depth_step_mm,
      "largest depth difference between the joined ends, mm (0: off; needs the depth)");
    v("depth_end_px", depth_end_px, "arc length at each end over which its depth is taken, px");
  }
  void Check() const;
};

// Images recon has beside the segments, for the join cues (all optional:
// empty = that cue is unknown and its rule passes).
struct JoinImages {
  cv::Mat orientation;  // CV_32FC1 radians [0, pi), NaN where undefined
  cv::Mat color;        // CV_8UC3 BGR, the color image
  cv::Mat depth_m;      // CV_32FC1 metres in color pixels, 0 = none (DepthForegroundInColor)
  cv::Mat confidence;   // CV_32FC1 orientation confidence (OrientationField)
};

// One candidate join GrowAndConnect considered (mutual reach under the connect
// distance), with its cues: for measuring which cue tells right joins from
// wrong ones (tools/sim_wisps cues). Lengths px, angles deg, -1 = unknown.
struct JoinCandidate {
  int round = 0;
  int segment_a = -1, segment_b = -1;  // the segments whose ends meet
  bool a_at_tail = false, b_at_tail = false;  // which end of each
  bool passed = false;    // passed every rule (joined unless an end was taken)
  bool accepted = false;  // joined
  double reach_px = 0, gap_px = 0, lateral_px = 0, turn_deg = 0;
  double gap_field_deg = -1, end_field_deg = -1;  // the larger of the two ends
  double depth_step_mm = -1;  // |depth of a's end - depth of b's end|
  double colour_step = -1;    // |mean BGR of a's end - b's end| (0-255 units)
  double length_a = 0, length_b = 0;
  double field_dev_a = -1, field_dev_b = -1;    // median deviation along each segment
  double depth_jump_a = -1, depth_jump_b = -1;  // largest depth step along each, mm
  double bright_a = -1, bright_b = -1;  // mean grey (0-255) along each segment
  double conf_a = -1, conf_b = -1;      // mean orientation confidence along each
};

struct GrowInputs {
  cv::Mat mask;       // CV_8UC1 hair mask (crown and reach limits)
  JoinImages images;  // the join cues' images (each optional)
  // When given: every candidate join considered, with its cues.
  std::vector<JoinCandidate>* candidates = nullptr;
};

struct Grow2DSummary : Summary<Grow2DSummary> {
  Grow2DSummary() : Summary("grow2d") {}
  int64_t segments = 0;          // segments in
  int64_t strands = 0;           // strands out
  int64_t connections = 0;       // joins made
  int64_t segments_flipped = 0;  // segments reversed to run head to tail
  double depth_map_s = 0;        // seconds spent mapping depth to color pixels for the cues
  template <class V>
  void Fields(V& v) {
    v("segments", segments, "segments in");
    v("strands", strands, "strands out");
    v("connections", connections, "joins made");
    v("segments_flipped", segments_flipped, "segments reversed");
    v("depth_map_s", depth_map_s, "seconds mapping depth for the cues");
  }
};

// Joins `segments` (their ids kept; segments may be flipped to run head to
// tail in their strand) into strands.
std::vector<Strand2D> GrowAndConnect(std::vector<Segment2D>* segments, const GrowInputs& inputs,
                                     const Grow2DOptions& options,
                                     const SegmentOptions& segment_options,
                                     Grow2DSummary* summary = nullptr);

}  // namespace hairlab
