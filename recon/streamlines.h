// The streamline stage, between the 2D strands and the lift: the traced
// strands are cut where they leave the orientation field, then evenly spaced
// streamlines of the field (Jobard & Lefer, "Creating evenly-spaced
// streamlines of arbitrary density", 1997) fill the hair between and around
// them. The paper lifts its 2D strands alone; the ridge skeleton holds one
// line per ridge of the enhanced image and loses the short pieces between
// junctions, so dense tracing of the field (as in Paris et al. 2004, Luo et
// al. 2013) gives the lift the rest of the visible hair.
//
// Streamlines: seeds on a grid of `separation_px` inside the (eroded) hair
// mask, at least `separation_px` from every line (the kept strands and the
// streamlines traced so far); from each seed a line is traced both ways by
// midpoint (RK2) steps of `step_px`, the direction interpolated bilinearly in
// doubled angles (an orientation is defined mod 180 deg) and kept on the
// sense of the previous step. A line stops where it leaves the mask, the
// field is undefined or below `min_confidence`, it turns by more than
// `max_turn_deg` in one step, comes closer than `test_share` *
// separation_px to another line, or reaches `max_length_px`; lines shorter
// than `min_length_px` are dropped.
//
// The defaults were measured on the tune scenes `default` and `wavy` (seeds
// 1 and 2, F1 2mm_20deg against the null model) at commit 3b36473.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/options.h"
#include "core/stage.h"
#include "core/strands2d.h"
#include "recon/trace.h"

namespace hairlab {

struct StreamlineOptions {
  bool enabled = true;
  double max_field_deviation_deg = 20.0;  // field cut first, deg; the metrics' 20 deg (0: off)
  double field_tangent_px = 6.0;          // chord of the strands' tangents, px (trace's value)
  double min_piece_px = 15.0;             // cut pieces shorter than this go, px
  double separation_px = 0.75;  // ~0.6 mm at 0.8 m; 1 and 1.5 px gave lower F1 (3b36473)
  double test_share = 0.3;      // Jobard & Lefer's 0.5 stops converging lines too early
  double step_px = 1.0;         // integration step, px
  double min_confidence = 0.0;  // 0: any defined orientation
  double max_turn_deg = 20.0;   // per step; `wavy` crests turn ~7 deg per px, 10 stopped them
  double min_length_px = 10.0;  // ~7.5 mm, 4 lifting samples; 20 px lowered `wavy` F1
  double max_length_px = 2000.0;
  int mask_erode_px = 2;        // as TraceOptions: the mask's rim is not reliable

  template <class V>
  void Fields(V& v) {
    v("enabled", enabled, "cut the strands at the field and add orientation-field streamlines");
    v("max_field_deviation_deg", max_field_deviation_deg,
      "cut traced strands where they differ from the orientation field by more, deg (0: off)");
    v("field_tangent_px", field_tangent_px, "arc length of the traced strands' tangent chords, px");
    v("min_piece_px", min_piece_px, "pieces of cut strands shorter than this are dropped, px");
    v("separation_px", separation_px, "distance between streamlines and from the ridge lines, px");
    v("test_share", test_share,
      "a streamline stops this share of the separation from another line");
    v("step_px", step_px, "integration step, px");
    v("min_confidence", min_confidence, "stop where the orientation confidence is lower");
    v("max_turn_deg", max_turn_deg, "stop where one step turns more than this, deg");
    v("min_length_px", min_length_px, "drop streamlines shorter than this, px");
    v("max_length_px", max_length_px, "longest streamline, px");
    v("mask_erode_px", mask_erode_px, "erode the hair mask by this much first, px");
  }
  void Check() const;
};

struct StreamlineInputs {
  cv::Mat orientation;  // CV_32FC1 radians [0, pi) (x toward y), NaN where undefined
  cv::Mat confidence;   // CV_32FC1 of the same size, or empty
  cv::Mat mask;         // CV_8UC1, or empty (then the defined orientations are the mask)
  const Strands2D* strands = nullptr;  // the traced 2D strands (grow-and-connect's)
};

struct StreamlineSummary : Summary<StreamlineSummary> {
  StreamlineSummary() : Summary("streamlines") {}
  int64_t strands_in = 0;  // traced strands in
  int64_t pieces = 0;      // their pieces kept by the field cut
  double cut_px = 0;       // arc length the field cut removed, px
  int64_t seeds = 0;       // seeds tried
  int64_t lines = 0;       // streamlines kept
  double length_px = 0;    // their total length, px
  template <class V>
  void Fields(V& v) {
    v("strands_in", strands_in, "traced strands in");
    v("pieces", pieces, "pieces kept by the field cut");
    v("cut_px", cut_px, "arc length removed by the field cut, px");
    v("seeds", seeds, "seeds tried");
    v("lines", lines, "streamlines kept");
    v("length_px", length_px, "total streamline length, px");
  }
};

// The stage: the strands' pieces that agree with the field, then the
// streamlines (ids renumbered 0.., no segments), in the strands' image. Off:
// the strands unchanged.
Strands2D ComputeStreamlines(const StreamlineInputs& inputs, const StreamlineOptions& options,
                             StreamlineSummary* summary = nullptr);

// The streamlines alone, kept `separation_px` from `existing` (which are not
// returned). Fills the summary's seeds, lines and length_px.
Polylines2D TraceStreamlines(const StreamlineInputs& inputs, const Polylines2D& existing,
                             const StreamlineOptions& options,
                             StreamlineSummary* summary = nullptr);

}  // namespace hairlab
