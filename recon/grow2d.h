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
// Measured on the default capture with visible wisps (bench/sim_wisps.cc
// "joins", "joinclass"): wrong joins (different wisps) come mostly from
// segments that straddle wisps, not from the join's geometry: the turn, the
// lateral offset and the segments' lengths of right and wrong joins overlap,
// so check_direction or a tighter distance cut removes both alike. What does
// separate them a little is the orientation field: a gap that crosses the
// field (max_gap_field_deg, on by default since session 5).
// connect_distance_px = 3-4 adds joins at about the same share on `default`
// (hence the default 4; on `wavy` it costs 0.03-0.08 of the share).
//
// Session 6 (issue 5): can a cue select joins to 90 % correct at >= 100 per
// view? Every candidate join (JoinCandidate, bench_sim_wisps cues) ranked by
// one cue, the share correct among the first 100 on `default` seed 1, back /
// left / right (all candidates: 0.78 / 0.79 / 0.72), then seed 2 (0.75 / 0.70
// / 0.77): depth step across the gap 0.80 / 0.87 / 0.84, 0.76 / 0.70 / 0.84;
// the lower orientation confidence of the two segments 0.85 / 0.86 / 0.77,
// 0.80 / 0.73 / 0.82; both (rank sum) 0.82 / 0.90 / 0.85, 0.81 / 0.75 / 0.85;
// reach, gap, lateral offset, turn, the field at the gap or the ends, colour
// step, segment length, field or depth variation along a segment, brightness:
// 0.61-0.83. A logistic regression on all of them, trained on one seed, 0.76 /
// 0.90 / 0.81 on the other (0.76 / 0.80 / 0.84 the other way). Even knowing
// which segments are pure (truth: >= 90 % one wisp) gives only 0.92-0.95 at
// 88-158 joins. So no cue recon has reaches 0.90: a segment's majority strand
// changes along a line where wisps interleave every 2 px (closing5.md's ceiling).
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "core/options.h"
#include "core/stage.h"
#include "core/strands2d.h"
#include "recon/segments.h"

namespace hairlab {

struct Grow2DOptions {
  // Off: every segment is its own strand (an ablation).
  bool enabled = true;
  double grow_step_px = 4.0;         // Step 1 increment
  // Step 4 threshold. The paper gives no value. 4 px rather than 2: on the
  // ribbon-wisp `default` capture 2 px joins 95 / 81 / 107 segments (back /
  // left / right), under the 100 per sensor of issue 5, and 4 px 158 / 111 /
  // 169 at the same correct share (0.78 / 0.67 / 0.60); in 3D the thresholds
  // study gives F1 2mm_20deg 0.2476 (4 px) against 0.2473 (2 px).
  double connect_distance_px = 4.0;
  int iterations = 5;                // Step 5 repetitions
  // End tangent: from the end control point to the one this far (arc length
  // along the control polygon) inside it; at least the neighbouring one.
  double tangent_length_px = 8.0;
  bool require_facing = true;
  // The gap between two ends must continue both: the straight gap from one
  // end point to the other within this angle of each end's outward direction
  // (gaps shorter than gap_angle_min_px pass: their angle is pixel noise;
  // 0 = off). Why: with connect_distance_px 4 the mutual reach alone lets the
  // arms of a 60 deg crossing meet (their ends lie 5 px apart across the
  // junction gap); a continuation leaves straight on. On `default` it changes
  // the correct share by less than 0.01 and removes 25 / 7 / 20 joins.
  double max_gap_angle_deg = 25.0;
  double gap_angle_min_px = 4.0;  // the connect distance
  bool check_direction = false;
  double max_turn_deg = 30.0;
  // Session-5 rules (issue 5), each 0 = off. Measured with session 5's trace
  // defaults (field cut at the peak, min_length_px 10), correct share back /
  // left / right, and joins:
  // Lateral offset: the other end's perpendicular distance from each grown
  // end's line must be below this (px). Not the direction check: parallel
  // lines side by side (two ribbons' ridges) are as straight as a broken line
  // but lie apart across it. Off: on `default` the wrong joins between pure
  // segments of two wisps lie 0.3-4.6 px off laterally, as the right ones do
  // (2 px cut a third of all joins, session-4 build: 162 / 111 / 145 -> 111 /
  // 86 / 102, share 0.70 / 0.69 / 0.63 -> 0.71 / 0.72 / 0.66).
  double max_lateral_px = 0.0;
  // With the orientation field (GrowAndConnect's `orientation`): each end's
  // tangent within this of the field at the end (deg); an end that leaves
  // the field is a hook onto a wisp boundary or a junction's stub. Off: at 30
  // deg `default` seed 1 0.752 / 0.781 / 0.708 -> 0.752 / 0.781 / 0.729, seed 2
  // 0.757 / 0.711 / 0.759 -> 0.757 / 0.709 / 0.777, but it adds nothing to the
  // gap test below.
  double max_end_field_deg = 0.0;
  // The gap (for gaps of at least gap_angle_min_px) within this of the field
  // at its midpoint (deg): a join should follow the hair, and one that
  // crosses it jumps to the next line. 20 deg (the trace field cut's value):
  // `default` seed 1 0.752 / 0.782 / 0.708 -> 0.779 / 0.793 / 0.735 (joins
  // 242 / 193 / 219 -> 226 / 184 / 204), seed 2 0.757 / 0.711 / 0.759 ->
  // 0.763 / 0.708 / 0.777 (226 / 173 / 203 -> 219 / 161 / 184), `wavy` seed 1
  // 0.640 / 0.605 / 0.584 -> 0.654 / 0.602 / 0.610 (178 / 210 / 125 -> 153 /
  // 181 / 105).
  double max_gap_field_deg = 20.0;
  // Session-6 rule (issue 5; needs JoinImages::depth_m, which pipeline2d maps
  // from the depth image when this is on, 50-110 ms per view; 0 = off): the
  // two ends' depths (median of the depth mapped to color pixels over the last
  // depth_end_px of each segment) must differ by less than this (mm): wisps
  // that overlap in the image lie at different depths. It removes most joins
  // between pure segments of two wisps (`default` seed 1 10 / 10 / 10 -> 3 / 5
  // / 5 at 4 mm) but a right join for every third one it removes. Off: joins
  // and share, back / left / right, off -> 4 mm -> 6 mm: `default` seed 1 226
  // / 184 / 204 at 0.779 / 0.793 / 0.735 -> 138 / 138 / 125 at 0.797 / 0.855 /
  // 0.784 -> 159 / 152 / 150 at 0.780 / 0.849 / 0.780; seed 2 219 / 161 / 184
  // at 0.763 / 0.708 / 0.777 -> 147 / 116 / 119 at 0.782 / 0.724 / 0.815 ->
  // 167 / 133 / 133 at 0.778 / 0.714 / 0.797; `wavy` seed 1 153 / 181 / 105 at
  // 0.654 / 0.602 / 0.610 -> 98 / 117 / 67 at 0.714 / 0.632 / 0.627 (under 100
  // joins); guides F1 2mm_20deg / mean error seed 1 0.4301 / 2.330 mm ->
  // 0.4331 / 2.344 -> 0.4296 / 2.355, seed 2 0.4667 / 2.097 -> 0.4656 / 2.147
  // -> 0.4651 / 2.155 (the 3D mean error gets worse). depth_end_px 20 instead
  // of 10: within 0.03 either way.
  double max_depth_step_mm = 0.0;
  double depth_end_px = 10.0;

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
// wrong ones (bench_sim_wisps cues). Lengths px, angles deg, -1 = unknown.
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

// Joins `segments` (their ids kept; segments may be flipped to run head to
// tail in their strand) into strands. `summary`: name "grow2d", connections.
std::vector<Strand2D> GrowAndConnect(std::vector<Segment2D>* segments, const cv::Mat& mask,
                                     const Grow2DOptions& options,
                                     const SegmentOptions& segment_options,
                                     StageSummary* summary = nullptr);

// The same with the orientation field (CV_32FC1 radians [0, pi), NaN where
// undefined; empty = none) for max_end_field_deg and max_gap_field_deg.
std::vector<Strand2D> GrowAndConnect(std::vector<Segment2D>* segments, const cv::Mat& mask,
                                     const cv::Mat& orientation, const Grow2DOptions& options,
                                     const SegmentOptions& segment_options,
                                     StageSummary* summary = nullptr);

// The same with every image (JoinImages) and, when `candidates` is given,
// every candidate join with its cues.
std::vector<Strand2D> GrowAndConnect(std::vector<Segment2D>* segments, const cv::Mat& mask,
                                     const JoinImages& images, const Grow2DOptions& options,
                                     const SegmentOptions& segment_options,
                                     StageSummary* summary = nullptr,
                                     std::vector<JoinCandidate>* candidates = nullptr);

}  // namespace hairlab
