// Thinning and tracing of the enhanced ridge image into pixel polylines (the
// paper's Section 4, Figure 4): one-pixel skeleton (OpenCV ximgproc
// Zhang-Suen or Guo-Hall), crossing numbers (CN = half the number of 0/1
// changes around the 8-neighbourhood: 1 = end, >= 3 = junction), junction and
// isolated pixels removed, the remaining simple curves traced into polylines,
// those shorter than `min_length_px` dropped, and only pixels inside the hair
// mask kept (the paper applies the mask to the strand image).
//
// The traced polylines are then cut where they leave the orientation field
// (a crossing, another wisp's edge) and, when enabled, at kinks.
//
// Takes a binary ridge image (CV_8UC1, nonzero = ridge), the hair mask and
// the orientation field; gives the skeleton (CV_8UC1 255) and polylines in
// pixel coordinates.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/options.h"
#include "core/stage.h"

namespace hairlab {

// The defaults were measured on the tune scenes `default` and `wavy` (seeds 1
// and 2): the correct share of 2D joins per view and the 3D F1 2mm_20deg;
// the tables are in this header at commit b845650 and in results/ablations.
struct TraceOptions {
  std::string thinning = "zhang_suen";  // or "guo_hall" (cv::ximgproc::thinning)
  int mask_erode_px = 2;  // px; the mask's rim makes spurious ridges along the outline
  int junction_clear_radius_px = 1;  // px cleared around a junction; separates a crossing's branches
  // Arc length, px (the paper's "predefined length threshold", no value
  // given); 10 rather than 15 gives more, still pure, joins after the field cut.
  double min_length_px = 10.0;
  // Cut where the line's tangent (chord over field_tangent_px) leaves the
  // orientation field by more, deg (0: off): segments straddling two wisps,
  // which make most wrong 2D joins, deviate by 16-23 deg against 7 for pure ones.
  double max_field_deviation_deg = 20.0;
  double field_tangent_px = 6.0;  // px; the streamline stage's value
  double field_min_run_px = 0.0;  // px a disagreement must last (0: any); 3 px lowered the share
  // Cut a sustained run once, at its largest deviation (field_cut_gap_px
  // taken out) instead of removing it: keeps the right view's joins.
  bool field_cut_at_peak = true;
  double field_cut_gap_px = 4.0;  // px
  // Cut where the chords over kink_arc_px before and after a point turn by
  // more, deg (0: off); off because the field cut already cuts those kinks.
  double max_kink_deg = 0.0;
  double kink_arc_px = 6.0;  // px
  double kink_gap_px = 4.0;  // px taken out at a kink

  template <class V>
  void Fields(V& v) {
    v("thinning", thinning, "\"zhang_suen\" or \"guo_hall\"");
    v("mask_erode_px", mask_erode_px, "erode the hair mask before applying it, px");
    v("junction_clear_radius_px", junction_clear_radius_px, "radius cleared around junctions, px");
    v("min_length_px", min_length_px, "drop polylines shorter than this, px");
    v("max_field_deviation_deg", max_field_deviation_deg,
      "cut polylines where they differ from the orientation field by more, deg (0: off)");
    v("field_tangent_px", field_tangent_px, "arc length of the tangent chords of that test, px");
    v("field_min_run_px", field_min_run_px,
      "a disagreement must last this much arc length to cut, px (0: any)");
    v("field_cut_at_peak", field_cut_at_peak,
      "cut a disagreeing run at its largest deviation only (false: remove the run)");
    v("field_cut_gap_px", field_cut_gap_px, "arc length taken out at such a cut, px");
    v("max_kink_deg", max_kink_deg, "cut traced lines where they turn by more, deg (0: off)");
    v("kink_arc_px", kink_arc_px, "arc length of the chords before and after a kink, px");
    v("kink_gap_px", kink_gap_px, "arc length taken out at a kink, px");
  }
  void Check() const;
};

struct TraceResult {
  cv::Mat skeleton;  // CV_8UC1 255, after thinning and masking (before pruning)
  std::vector<std::vector<Eigen::Vector2f>> polylines;
  int junctions = 0;
  int isolated = 0;
  int dropped_short = 0;
};

using Polylines2D = std::vector<std::vector<Eigen::Vector2f>>;

// Polylines after a cut, with what the cut took.
struct CutLines {
  Polylines2D lines;
  double removed_px = 0;  // arc length removed
  int cuts = 0;           // cuts made (the kink cut)
};

// The ridge skeleton and the orientation field are two estimates of the same
// directions (Hong's block orientation against the pooled Gabor field). Where
// they disagree by more than `max_deviation_deg` the skeleton is mostly the
// wrong one: it follows a crossing, a junction's stub or the noise of a
// shadowed view. Each point's tangent is the chord over `tangent_px` of arc
// around it; a point disagreeing with the field at its pixel is removed and
// the remaining pieces of at least `min_length_px` are kept. Disagreeing runs
// shorter than `min_run_px` of arc are kept; with `cut_at_peak` a longer run
// is not removed but cut at its largest deviation (the first point of a
// plateau: where the line has turned fully away), `cut_gap_px` of arc taken
// out. A 0 or NaN field keeps the line.
struct FieldCut {
  double max_deviation_deg = 0;
  double tangent_px = 6;
  double min_length_px = 15;
  double min_run_px = 0;
  bool cut_at_peak = false;
  double cut_gap_px = 4;
};
CutLines SplitAtFieldDisagreement(const Polylines2D& lines, const cv::Mat& orientation,
                                  const FieldCut& cut);

// TraceOptions' field test (SplitAtFieldDisagreement with the max_field_*,
// field_* and min_length_px options); the lines unchanged when
// max_field_deviation_deg is 0.
CutLines CutAtField(const Polylines2D& polylines, const cv::Mat& orientation,
                    const TraceOptions& options);

// TraceOptions' kink cut: each line is cut where the chords over
// kink_arc_px of arc before and after a point turn by more than
// max_kink_deg, at the sharpest point of each such run, kink_gap_px of arc
// removed; pieces shorter than min_length_px are dropped. Unchanged when
// max_kink_deg is 0.
CutLines CutAtKinks(const Polylines2D& polylines, const TraceOptions& options);

// Crossing number of pixel (x, y) of a 0/1 CV_8UC1 image (outside = 0).
int CrossingNumber(const cv::Mat& binary01, int x, int y);

struct TraceInputs {
  cv::Mat ridges;       // CV_8UC1, nonzero = ridge (the enhanced image)
  cv::Mat mask;         // CV_8UC1 hair mask; empty: everywhere
  cv::Mat orientation;  // CV_32FC1 field for the field cut; empty: no cut
};

struct TraceSummary : Summary<TraceSummary> {
  TraceSummary() : Summary("trace") {}
  int64_t skeleton_pixels = 0;
  int64_t junctions = 0;
  int64_t isolated = 0;
  int64_t polylines = 0;        // traced, before the cuts
  int64_t dropped_short = 0;    // traced lines under min_length_px
  double field_cut_px = 0;      // arc length the field cut removed
  int64_t polylines_after_field_cut = 0;
  int64_t kink_cuts = 0;
  int64_t polylines_after_kink_cut = 0;
  template <class V>
  void Fields(V& v) {
    v("skeleton_pixels", skeleton_pixels, "skeleton pixels in the mask");
    v("junctions", junctions, "junction pixels removed");
    v("isolated", isolated, "isolated pixels removed");
    v("polylines", polylines, "traced polylines");
    v("dropped_short", dropped_short, "polylines under min_length_px");
    v("field_cut_px", field_cut_px, "arc length removed by the field cut, px");
    v("polylines_after_field_cut", polylines_after_field_cut, "polylines after the field cut");
    v("kink_cuts", kink_cuts, "cuts at kinks");
    v("polylines_after_kink_cut", polylines_after_kink_cut, "polylines after the kink cut");
  }
};

// The stage: skeleton, tracing, then the field cut and the kink cut.
TraceResult TraceRidges(const TraceInputs& inputs, const TraceOptions& options,
                        TraceSummary* summary = nullptr);

}  // namespace hairlab
