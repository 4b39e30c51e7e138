// Merging the guide strands of all views into one set (the paper's Section
// 5.2: "by combining 3D guide hair strands from different views, we obtain
// the composite 3D guide hair strands", Figure 9a). The paper does not say
// how overlaps are handled; here a strand seen by two sensors becomes one.
//
// Takes the lifted strands of every sensor (world frame, root first); gives
// one set. Strands are taken longest first; a point of a later strand is
// "covered" when an accepted point lies within `distance_m` with an
// undirected tangent angle below `angle_deg`. Covered points can be averaged
// into the accepted point they match (`average`, off by default: see there);
// an uncovered run of at least `min_run_points` points that goes on beyond
// an end of the accepted strand it touches is joined onto that end
// (`join_extensions`); the other uncovered runs are kept as new strands (3D
// connection then joins them to their continuations), unless the strand's
// covered share is at least `drop_covered_share`. Only strands of other
// sensors cover a point (`other_sensors_only`).
#pragma once

#include <string>

#include "core/stage.h"
#include "recon/lift.h"

namespace hairlab {

struct MergeOptions {
  bool enabled = true;  // off: all views' strands kept as they are
  double distance_m = 0.003;
  double angle_deg = 25.0;
  double drop_covered_share = 0.6;
  int min_run_points = 5;
  // Off: averaging moved only the covered points of a strand, which put kinks
  // (tangent errors) at the ends of the covered runs and pulled points between
  // two different hairs; on `default` it cost 2 points of precision at 2mm_20deg.
  bool average = false;
  // Only strands of other sensors cover a point: neighbouring strands of one
  // view are different hairs by construction (the streamlines lie 1 px from
  // each other and the traced ridges, under 1 mm, inside `distance_m`).
  bool other_sensors_only = true;
  // An uncovered run of a strand that goes on beyond an end of the strand it
  // overlaps (another view saw the hair farther) is joined onto that end, so
  // overlapping views give one longer strand, not a strand and a piece.
  bool join_extensions = true;
  int join_end_points = 3;  // "at the end": the match within this many points of it

  template <class V>
  void Fields(V& v) {
    v("enabled", enabled, "merge overlapping strands of different views");
    v("distance_m", distance_m, "points this close (and aligned) are the same hair");
    v("angle_deg", angle_deg, "tangent agreement of covered points");
    v("drop_covered_share", drop_covered_share, "drop a strand covered at least this much");
    v("min_run_points", min_run_points, "uncovered runs shorter than this are dropped");
    v("average", average, "average covered points into the strand they match");
    v("other_sensors_only", other_sensors_only, "only strands of other sensors cover a point");
    v("join_extensions", join_extensions,
      "join uncovered runs beyond an overlapped strand's end onto it");
    v("join_end_points", join_end_points,
      "a match this many points from an end counts as at the end");
  }
  void Check() const;
};

struct MergeSummary {
  StageSummary stage{"merge"};
  int64_t strands_in = 0, strands_out = 0, dropped = 0, split_pieces = 0, points_averaged = 0;
  int64_t joined = 0;  // runs joined onto the strand they extend
  std::string BriefReport() const { return stage.BriefReport(); }
};

Strands3D MergeViews(const Strands3D& strands, const MergeOptions& options,
                     MergeSummary* summary = nullptr);

}  // namespace hairlab
