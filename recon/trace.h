// Thinning and tracing of the enhanced ridge image into pixel polylines (the
// paper's Section 4, Figure 4): one-pixel skeleton (OpenCV ximgproc
// Zhang-Suen or Guo-Hall), crossing numbers (CN = half the number of 0/1
// changes around the 8-neighbourhood: 1 = end, >= 3 = junction), junction and
// isolated pixels removed, the remaining simple curves traced into polylines,
// those shorter than `min_length_px` dropped, and only pixels inside the hair
// mask kept (the paper applies the mask to the strand image).
//
// Takes a binary ridge image (CV_8UC1, nonzero = ridge) and the hair mask;
// gives the skeleton (CV_8UC1 255) and polylines in pixel coordinates.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/options.h"
#include "core/stage.h"

namespace hairlab {

struct TraceOptions {
  // "zhang_suen" or "guo_hall" (cv::ximgproc::thinning).
  std::string thinning = "zhang_suen";
  // Erode the hair mask by this much before applying it (px): the mask's rim
  // makes spurious ridges along the hair outline.
  int mask_erode_px = 2;
  // Pixels removed around each junction pixel (0: the junction pixel only);
  // a larger gap separates the branches of a crossing cleanly.
  int junction_clear_radius_px = 1;
  // Polylines shorter than this (arc length, px) are dropped (the paper's
  // "predefined length threshold"; it gives no value). 10 rather than
  // session 4's 15: with the field cut below the short pieces are pure
  // enough to join (issue 5, session 5: on `default` seed 1 the cut alone
  // gives 170 / 129 / 116 joins, with 10 px 250 / 182 / 214 at the same or a
  // better correct share; on `wavy` seed 1 89 / 93 / 62 against 172 / 194 / 131).
  double min_length_px = 10.0;
  // Cut the traced polylines where they disagree with the orientation field
  // by more than this (SplitAtFieldDisagreement, applied by pipeline2d before
  // the segments; 0 = off), over tangent chords of `field_tangent_px`; pieces
  // shorter than min_length_px are dropped. Why: on the ribbon-wisp `default`
  // capture the segments that straddle two wisps (< 60 % one wisp), which make
  // most wrong 2D joins, deviate from the field by a median 16-23 deg on the
  // right view against 7 deg for the pure ones (bench_sim_wisps segcues);
  // 20 deg and 6 px are the 3D stage's values (StreamlineOptions).
  // Session 4 kept it off: removing every disagreeing point (the session-4
  // mode, field_cut_at_peak false) at 20 deg on `default` seed 1 raised the
  // correct share of 2D joins from 0.76 / 0.65 / 0.62 to 0.82 / 0.72 / 0.73
  // but the right view fell to 95 joins (from 152), and on `wavy` seed 1 the
  // joins fell from 135 / 147 / 132 to 68 / 62 / 39. On by default since
  // session 5 (issue 5) in the peak mode below, which cuts a disagreeing run
  // once instead of removing it, with min_length_px 10 (one session-5
  // build, off -> on, back / left / right): `default` seed 1 0.723 / 0.686 /
  // 0.577 -> 0.752 / 0.782 / 0.708 (joins 159 / 102 / 149 -> 242 / 193 / 219),
  // seed 2 0.657 / 0.658 / 0.702 -> 0.757 / 0.711 / 0.759 (140 / 111 / 141 ->
  // 226 / 173 / 203), `wavy` seed 1 0.582 / 0.507 / 0.508 -> 0.640 / 0.605 /
  // 0.584 (141 / 148 / 120 -> 178 / 210 / 125); 3D F1 2mm_20deg `default`
  // seed 1 0.4294 -> 0.4352, seed 2 0.4625 -> 0.4598, `wavy` 0.1281 -> 0.1269.
  double max_field_deviation_deg = 20.0;
  double field_tangent_px = 6.0;
  // Refinements of that cut (issue 5, session 5). `field_min_run_px`: a
  // disagreement counts only when it lasts this much arc length (a shorter
  // run is pixel noise of the skeleton, a junction's stub or the field's lag
  // on a bend, and stays); 0 = every disagreeing point counts (session 4).
  // Off: 3 px on top of the defaults cost `default` 0.02-0.05 of the share
  // (seed 1 mean 0.747 -> 0.710), and 6 px more.
  double field_min_run_px = 0.0;
  // `field_cut_at_peak`: a sustained run is not removed whole, the line is
  // only cut at the run's largest deviation, `field_cut_gap_px` of arc taken
  // out there (so the pieces' ends lie apart and grow2d's gap-angle test sees
  // the kink); false = the whole run goes (session 4).
  bool field_cut_at_peak = true;
  double field_cut_gap_px = 4.0;
  // Cut traced lines at kinks (CutAtKinks; 0 = off): where the chord over
  // `kink_arc_px` of arc before a point and the one after it turn by more
  // than this, the line is cut at the sharpest point, `kink_gap_px` of arc
  // taken out. Why: a ridge that runs from one wisp onto the next one bends
  // there, while a hair bends smoothly (the curvature of a wave turns a 6 px
  // chord by far less); unlike the field test it needs no field, so the
  // field's lag on wavy hair does not cut pure lines. Off: alone (25 deg)
  // it gains less than the field cut on `default`, and on top of it (30 deg)
  // it moves the mean share by +0.007 / -0.003 / -0.005 (`default` seed 1 /
  // seed 2 / `wavy`): the field cut already cuts the kinks.
  double max_kink_deg = 0.0;
  double kink_arc_px = 6.0;
  double kink_gap_px = 4.0;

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

// Evenly spaced streamlines of a 2D orientation field (Jobard & Lefer,
// "Creating evenly-spaced streamlines of arbitrary density", 1997), used to
// fill the hair between and around the traced ridges before lifting.
//
// Why: the ridge skeleton holds one line per ridge of the enhanced image
// (about 6 px apart on `default`) and loses the short pieces between
// junctions, so the lifted guides lie about 4 mm apart and cover only a fifth
// of the visible hair within 2 mm. Dense tracing of the orientation field is
// the common way hair capture fills a view (Paris et al. 2004, Luo et al.
// 2013); the field (pooled Gabor, orientation.h) is also more accurate than
// the skeleton where the strand texture is faint (the right view of
// `default`: 20 deg median error of the skeleton strands, 6 deg of the field).
//
// Seeds on a grid of `separation_px` inside the (eroded) hair mask, at least
// `separation_px` from every line (the given lines and those traced so far);
// from each seed a line is traced both ways by midpoint (RK2) steps of
// `step_px`, the direction interpolated bilinearly in doubled angles (an
// orientation is defined mod 180 deg) and kept on the sense of the previous
// step. A line stops where it leaves the mask, the field is undefined or
// below `min_confidence`, it turns by more than `max_turn_deg` in one step,
// comes closer than `test_share` * separation_px to another line, or reaches
// `max_length_px`. Lines shorter than `min_length_px` are dropped.
struct StreamlineOptions {
  bool enabled = true;
  // Before the streamlines: cut the traced strands where they disagree with
  // the field by more than this (SplitAtFieldDisagreement; 0 = off).
  double max_field_deviation_deg = 20.0;  // the metrics' 2mm_20deg angle
  double field_tangent_px = 6.0;          // chord for the strands' tangents
  double min_piece_px = 15.0;             // the ridge tracer's min_length_px
  // Denser than the color pixels (0.75 px, ~0.6 mm at 0.8 m): the guides
  // sample the visible hair's field more densely than one line per ridge.
  // Recall grows with the guides' length at about the same precision, and
  // the null model is given the same count and lengths, so the margin stays
  // fair (it grows too). F1 2mm_20deg, seed 1 (margin over the null model):
  // `default` 3 / 2 / 1.5 px 0.476 / 0.498 / 0.497 (one 16 px pooling scale);
  // with two scales (orientation.h) 1 / 0.75 px: `default` 0.531 / 0.535,
  // `wavy` 0.237 (+0.189) / 0.252 (+0.202), seed 2 0.239 (+0.201) / 0.252
  // (+0.212). Cost: `default` guides 1314 -> 1628; with every session-7
  // default compute_seconds is 2.5-2.7 s idle on `default` (1.6 s before).
  double separation_px = 0.75;
  // Jobard & Lefer's d_test is d_sep / 2; 0.3 lets converging lines run
  // closer before one stops (longer lines: on `default` F1 2mm_20deg
  // +0.013, precision +0.015 against 0.5).
  double test_share = 0.3;
  double step_px = 1.0;
  double min_confidence = 0.0;  // 0: any defined orientation
  // Per step: a sharper turn is a crossing, not a hair. A wave crest of
  // `wavy` turns ~7 deg per px, so 10 stopped lines there on field noise;
  // 20: `wavy` seed 1 F1 2mm_20deg 0.206 -> 0.224 (1.5 px lines, 4 px pooling).
  double max_turn_deg = 20.0;
  // Shorter lines fill the gaps between longer ones near crossings and the
  // mask's rim; 10 px (~7.5 mm) still carries a tangent over 4 lifting
  // samples. 20 -> 10 px: `wavy` F1 2mm_20deg +0.008 on both seeds,
  // `default` -0.001 (1 px lines).
  double min_length_px = 10.0;
  double max_length_px = 2000.0;
  int mask_erode_px = 2;  // as TraceOptions: the mask's rim is not reliable

  template <class V>
  void Fields(V& v) {
    v("enabled", enabled, "add evenly spaced orientation-field streamlines before lifting");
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

// `orientation`: CV_32FC1 radians [0, pi) (image x toward image y), NaN where
// undefined; `confidence`: CV_32FC1 of the same size or empty; `mask`: CV_8UC1
// or empty (then the defined orientations are the mask); `existing`: lines
// the streamlines keep their distance from (not returned). `summary`: name
// "streamlines", seeds, lines, length_px.
std::vector<std::vector<Eigen::Vector2f>> TraceStreamlines(
    const cv::Mat& orientation, const cv::Mat& confidence, const cv::Mat& mask,
    const std::vector<std::vector<Eigen::Vector2f>>& existing, const StreamlineOptions& options,
    StageSummary* summary = nullptr);

// The ridge skeleton and the orientation field are two estimates of the same
// directions (Hong's block orientation against the pooled Gabor field). Where
// they disagree by more than `max_deviation_deg` the skeleton is mostly the
// wrong one (on `default`, 80-88 % of such samples are more than 20 deg off
// the truth, against a 2-10 % base rate off the right view): it follows a
// crossing, a junction's stub or the noise of a shadowed view. The polylines
// are cut out there: each point's tangent is the chord over `tangent_px` of
// arc around it, a point disagreeing with the field at its pixel is removed,
// and the remaining pieces of at least `min_length_px` are returned (the
// streamlines then fill the gaps along the field). 0 or NaN field: kept.
// `removed_px` (optional) adds the arc length removed.
std::vector<std::vector<Eigen::Vector2f>> SplitAtFieldDisagreement(
    const std::vector<std::vector<Eigen::Vector2f>>& lines, const cv::Mat& orientation,
    double max_deviation_deg, double tangent_px, double min_length_px,
    double* removed_px = nullptr);

// The same with TraceOptions' refinements: disagreeing runs shorter than
// `min_run_px` of arc are kept; with `cut_at_peak` a longer run is not
// removed but cut at its largest deviation (the first point of a plateau:
// where the line has turned fully away), `cut_gap_px` of arc taken out.
// Defaults: the function above.
struct FieldCut {
  double max_deviation_deg = 0;
  double tangent_px = 6;
  double min_length_px = 15;
  double min_run_px = 0;
  bool cut_at_peak = false;
  double cut_gap_px = 4;
};
std::vector<std::vector<Eigen::Vector2f>> SplitAtFieldDisagreement(
    const std::vector<std::vector<Eigen::Vector2f>>& lines, const cv::Mat& orientation,
    const FieldCut& cut, double* removed_px = nullptr);

// TraceOptions' field test on traced polylines (pipeline2d applies it after
// TraceRidges): SplitAtFieldDisagreement with max_field_deviation_deg,
// field_tangent_px and min_length_px; the polylines unchanged when that is 0.
// `cut_px` (optional) adds the arc length removed.
std::vector<std::vector<Eigen::Vector2f>> CutAtField(
    const std::vector<std::vector<Eigen::Vector2f>>& polylines, const cv::Mat& orientation,
    const TraceOptions& options, double* cut_px = nullptr);

// TraceOptions' kink cut (pipeline2d applies it after TraceRidges and the
// field cut): each line is cut where the chords over kink_arc_px of arc before
// and after a point turn by more than max_kink_deg, at the sharpest point of
// each such run, kink_gap_px of arc removed; pieces shorter than
// min_length_px are dropped. Unchanged when max_kink_deg is 0. `cuts`
// (optional) adds the number of cuts.
std::vector<std::vector<Eigen::Vector2f>> CutAtKinks(
    const std::vector<std::vector<Eigen::Vector2f>>& polylines, const TraceOptions& options,
    int* cuts = nullptr);

// Crossing number of pixel (x, y) of a 0/1 CV_8UC1 image (outside = 0).
int CrossingNumber(const cv::Mat& binary01, int x, int y);

// `summary`: name "trace", skeleton_pixels, junctions, isolated, polylines, dropped_short.
TraceResult TraceRidges(const cv::Mat& ridges, const cv::Mat& mask, const TraceOptions& options,
                        StageSummary* summary = nullptr);

}  // namespace hairlab
