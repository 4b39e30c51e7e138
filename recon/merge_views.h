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
  bool enabled = true;       // off: all views' strands kept as they are
  double distance_m = 0.003;  // points this close (and aligned) are one hair: ~2 lifting samples
  double angle_deg = 25.0;    // tangent agreement of covered points, deg
  double drop_covered_share = 0.6;  // drop a strand covered at least this much
  int min_run_points = 5;           // shorter uncovered runs are dropped (the lift's min_points)
  // Average covered points into the strand they match. Off: it kinks the
  // strand at the ends of covered runs (`default` precision 2mm_20deg -0.02).
  bool average = false;
  // Only other sensors' strands cover a point: one view's neighbouring
  // strands are different hairs (the streamlines lie 0.75 px apart, inside distance_m).
  bool other_sensors_only = true;
  // Join an uncovered run that goes on beyond the end of the strand it
  // overlaps onto that end: one longer strand, not a strand and a piece.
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

struct MergeSummary : Summary<MergeSummary> {
  MergeSummary() : Summary("merge") {}
  int64_t strands_in = 0, strands_out = 0;
  int64_t dropped = 0;          // strands covered by another view's
  int64_t split_pieces = 0;     // pieces left where a strand was partly covered
  int64_t joined = 0;           // runs joined onto the strand they extend
  int64_t points_averaged = 0;  // points averaged with another view's
  template <class V>
  void Fields(V& v) {
    v("strands_in", strands_in, "strands in");
    v("strands_out", strands_out, "strands out");
    v("dropped", dropped, "strands covered by another view's");
    v("split_pieces", split_pieces, "pieces of partly covered strands");
    v("joined", joined, "runs joined onto the strand they extend");
    v("points_averaged", points_averaged, "points averaged with another view's");
  }
};

Strands3D MergeViews(const Strands3D& strands, const MergeOptions& options,
                     MergeSummary* summary = nullptr);

}  // namespace hairlab
