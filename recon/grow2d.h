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
// "joins"): wrong joins (different wisps) come from segments that straddle
// wisps (a segment whose pixels are < 60 % one wisp), not from the join's
// geometry: the turn, the lateral offset and the segments' lengths of right and
// wrong joins overlap, so check_direction or a tighter distance cut removes
// both alike. connect_distance_px = 3-4 adds joins at about the same share on
// `default` (hence the default 4; on `wavy` it costs 0.03-0.08 of the share).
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
  }
  void Check() const;
};

// Joins `segments` (their ids kept; segments may be flipped to run head to
// tail in their strand) into strands. `summary`: name "grow2d", connections.
std::vector<Strand2D> GrowAndConnect(std::vector<Segment2D>* segments, const cv::Mat& mask,
                                     const Grow2DOptions& options,
                                     const SegmentOptions& segment_options,
                                     StageSummary* summary = nullptr);

}  // namespace hairlab
