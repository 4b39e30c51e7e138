// Hair region mask of one sensor's color image (the paper's Section 4 works
// "in the hair region" but does not say how that region is found; this is
// hairlab's choice, documented here and in MaskOptions).
//
// Takes a sensor (cameras, color_from_depth, depth offset) and its frames;
// gives a CV_8UC1 mask of the color image size, 255 = hair.
//
// 1. The capture's own mask (`<sensor>/mask.png`) when present and
//    `use_capture_mask` is true.
// 2. Otherwise: (a) foreground from depth: every valid depth pixel is
//    unprojected (corrected depth = raw + depth_offset_mm), mapped into the
//    color camera with color_from_depth and splatted with a z-buffer; the
//    subject is the nearest large depth layer (a band of `subject_depth_m`
//    behind a low percentile of the valid depths), so a room behind the
//    subject is never foreground. (b) inside the foreground, hair is told from
//    skin and clothes by oriented texture (structure-tensor coherent energy at
//    the hair's scale relative to the local brightness, thresholded relative
//    to the foreground's 90th percentile), which seeds (c) a GrabCut (color
//    GMMs; outside the foreground is sure background) at reduced resolution (full-size GrabCut
//    costs ~10 s per 1080p view); the result is upsampled, restricted to the
//    depth foreground, cleaned by morphology and small-component removal;
//    (d) a full-resolution colour refinement in a band around that mask
//    recovers the rim the reduced resolution loses and carves gaps between
//    wisps where the background shows (MaskOptions::refine). The refined mask
//    may leave the depth foreground by at most `refine_band_px`. Pixels of
//    the mask much brighter in IR than its median (skin, scalp or wall seen
//    through wisp gaps) give that refinement a gap colour sample and are
//    carved themselves (MaskOptions::refine_ir_*).
#pragma once

#include <string>

#include <opencv2/core.hpp>

#include "core/capture.h"
#include "core/options.h"
#include "core/sensor.h"
#include "core/stage.h"

namespace hairlab {

struct MaskOptions {
  // Off: every pixel of the image is "hair" (an ablation: no region restriction).
  bool enabled = true;
  // Use <sensor>/mask.png when the capture brings one (DESIGN.md fixed path
  // `mask.use_capture_mask`).
  bool use_capture_mask = true;
  // Depth foreground: valid depths between these bounds (the Kinect v2 range,
  // REFERENCE.md: 0.5-4.5 m).
  double min_depth_m = 0.5;
  double max_depth_m = 4.5;
  // The subject's nearest surface is this percentile of the valid depths in
  // the central part of the image (robust to a few flying pixels).
  double near_percentile = 2.0;
  // Depth extent of the subject behind its nearest surface: a head with hair
  // and shoulders is about 0.35 m deep; 0.45 leaves room for long hair.
  double subject_depth_m = 0.45;
  // Splat radius of a depth pixel in the color image (the color camera is
  // ~2.9x finer than the depth camera at the same field of view).
  int splat_radius_px = 2;
  // Closing radius that fills holes hair leaves in depth (dropout on dark fibres).
  int foreground_close_px = 15;
  // Texture cue: coherent gradient energy over a window of two of these
  // wavelengths (px, the hair's ridge spacing order), relative to the local
  // brightness; a pixel looks like hair above this share of the foreground's
  // 90th percentile of it.
  double texture_wavelength_px = 6.0;
  double texture_threshold = 0.3;
  // GrabCut at this scale of the color image (1 = full size); 0 disables GrabCut.
  double grabcut_scale = 0.25;
  int grabcut_iterations = 3;
  // GrabCut's hair must cover at least this share of the textured seed it
  // started from; less means its colour models collapsed onto the background
  // (the straight_dark scene's back view: dark hair against a shadowed wall
  // gave 0 hair pixels, IoU 0, session 4 and 5), and the seed is used as if
  // GrabCut were off (that view: IoU 0.87). 0 = always trust GrabCut.
  double grabcut_min_seed_share = 0.5;
  // Connected components smaller than this share of the largest are dropped.
  double min_component_share = 0.05;
  // Final morphological opening/closing radius (full-resolution px).
  int clean_radius_px = 3;
  // (d) Full-resolution colour refinement in a band around the mask: the
  // reduced-resolution GrabCut misses a rim of 1-20 px at the outline (dark,
  // shadowed hair against a dark wall) and fills the gaps between wisps where
  // the wall shows through (session 4 `bench_sim_wisps maskdiff`: 10-20k false
  // and 4-20k missed pixels per 1080p view). Colour histograms of sure hair
  // (deeper than `refine_inset_px` inside the mask) and of sure background (a
  // ring `refine_ring_px` wide beyond `refine_band_px` outside it) give each
  // pixel within the band a log-likelihood ratio; a prior growing with the
  // signed distance to the outline (+-`refine_prior` log-odds, reached at
  // `refine_prior_px`) keeps the outcome near the mask where colour is
  // ambiguous, and `refine_bias` leans against hair, whose sample holds the
  // gaps too. Values: `bench_sim_wisps maskeval` over default s1, s2 and wavy
  // s1 (9 views): mean IoU 0.865 without, 0.920 with these defaults. On the
  // way (band 24 px, prior_px 12, no bias): prior 0 / 0.5 / 1 / 2 / 4: 0.915
  // / 0.916 / 0.915 / 0.909 / 0.891; at prior 2, bins 16: 0.896, smoothing
  // 0 / 2 px: 0.911 / 0.903; then band 40: 0.918, bias 0.5 / 1: 0.918 /
  // 0.917, prior_px 24: 0.920.
  // Not better: a second pass on its own result (0.918 -> 0.911); a guided
  // filter of the score instead of the blur (0.918 -> 0.919 at r 2, 0.913 at
  // r 8); a sure-hair sample cut to its 70 % most textured pixels, to drop the
  // gaps (0.920 -> 0.912); brightness + chromaticity bins, so that a shadowed
  // wall falls where the lit one does (0.918 -> 0.903); a separate model of
  // the rest of the depth foreground (default s1 + wavy s1: 0.919 -> 0.913).
  // What remains is mostly interior: skin, scalp or a shadowed wall seen
  // through gaps, whose colour is in no sure-background sample.
  bool refine = true;
  int refine_band_px = 40;
  int refine_inset_px = 8;
  int refine_ring_px = 40;
  double refine_prior = 1.0;
  double refine_prior_px = 24.0;
  double refine_bias = 0.5;
  // Bins per BGR channel of the histograms, and their smoothing (bins).
  int refine_bins = 32;
  double refine_bin_sigma = 1.0;
  // Spatial smoothing of the score (px): gaps of 2 px survive 1.0.
  double refine_smooth_px = 1.0;
  // Hair or background blobs smaller than this (px) are flipped (noise).
  int refine_min_blob_px = 30;
  // Texture term, off: the coherence of the structure tensor ((l1 - l2) /
  // (l1 + l2), window sigma in px), histogrammed over the same samples, its
  // log-likelihood ratio times this weight added to the colour's. Skin or
  // wall seen through a gap is not coherent, but a gap's edges are, and the
  // term turned misses into false positives: mean IoU 0.918 -> 0.897 at
  // weight 1, 0.910 at 0.5, 0.877 at sigma 4 px.
  double refine_texture_weight = 0.0;
  double refine_texture_sigma_px = 2.0;
  // IR cue for what shows through wisp gaps (session 6): skin, scalp and
  // walls reflect several times more at 850 nm than hair (lift.max_ir_ratio
  // uses this in 3D). The pixels of the mask and of the band beyond it whose
  // registered range-corrected IR (DepthForegroundInColor's color_ir) exceeds
  // `refine_ir_ratio` times its median over the mask are mostly gaps, or
  // skin beside the hair; on default s1 + s2 (6 views) the mask's pixels
  // above 3x were 21.9k false against 5.6k true ones. They
  // (a) give a gap colour sample that no ring outside the hair holds: its
  // histogram, less `refine_ir_hair_share` times the sure-hair one (the IR
  // pixel is 3 color px wide and its camera 5 cm beside the color camera, so
  // a share of the sample is strands; the crown, whose hair faces the back
  // camera and is bright in IR too, lost 16k px at a share of 1), is added
  // to the background histogram with weight `refine_ir_weight` (added, not
  // mixed: the ring's colours keep their likelihood), and the sample leaves
  // the sure-hair histogram; (b) take `refine_ir_penalty` log-odds against
  // hair themselves (a shadowed neck seen through a gap is dark like
  // shadowed hair: colour alone keeps it). The sample is used from
  // `refine_ir_min_px` pixels on. Without IR, or at ratio 0, all of it is off.
  // `bench_sim_wisps maskeval`, default s1 / s2, back left right: without
  // 0.918 0.910 0.886 / 0.888 0.923 0.898; these defaults 0.921 0.931 0.924 /
  // 0.910 0.938 0.931. The sample from the mask alone, not its band: 0.921
  // 0.929 0.925 / 0.910 0.938 0.932, but short s1 0.779 0.783 0.874 against
  // 0.795 0.804 0.878 (its neck, bright in IR, is carved at the rim), and
  // over 15 views (default, wavy s1 s2, curly s1, short s1) 0.004 lower on
  // average. With the sample from the mask alone: share 3: s1 back 0.880;
  // share 8: s2 back 0.894; ratio 2.5: 0.919 0.930 0.923 / 0.909 0.939
  // 0.931; weight 1: 0.921 0.928 0.923 / 0.910 0.939 0.931; weight 0 (the
  // penalty alone): 0.921 0.928 0.926 / 0.894 0.938 0.924. The sample mixed
  // into the ring's histogram at 0.5 instead of added: share 1, no penalty:
  // 0.843 0.926 0.919 / 0.891 0.934 0.926; share 5 with penalty 2 / 4 / 8:
  // s2 back 0.894 / 0.901 / 0.914, at 8: 0.929 0.931 0.928 / 0.914 0.941
  // 0.938, but mixing dilutes the ring, a lower bias in effect: the real
  // room capture's mask grew 113k -> 135k px (adding: 110k), and wavy, curly
  // and short were 0.002 lower on average. A local reference (the IR opened
  // by a 15 px disc, for the bright crown) instead of the median was no
  // better (mixing: 0.926 0.931 0.927 / 0.914 0.935 0.937).
  // When GrabCut collapsed (grabcut_min_seed_share) the mask is the textured
  // seed, which can be far smaller than the hair (blonde's right view, its
  // shadowed side under sensor noise: seed 2.8 % of the image against 7 %,
  // IoU 0.36, 63k of 79k missed pixels deeper than 20 px); the refinement
  // then reaches this far beyond it (px, 0 = refine_band_px), but no
  // farther than refine_band_px beyond the depth foreground: blonde s1 right
  // 0.365 -> 0.881 (100 px: 0.418), straight_dark s2 back (collapsed too)
  // 0.839 -> 0.838; the real room capture (collapsed: its "hair" is a dark
  // bag) 109.8k -> 137.3k px, 5.3 -> 6.6 % of the image (190k without the
  // depth-foreground limit). No default view collapses.
  int refine_collapsed_band_px = 200;
  double refine_ir_ratio = 3.0;
  double refine_ir_weight = 0.5;
  double refine_ir_hair_share = 5.0;
  double refine_ir_penalty = 8.0;
  int refine_ir_min_px = 200;

  template <class V>
  void Fields(V& v) {
    v("enabled", enabled, "compute a hair mask (false: the whole image)");
    v("use_capture_mask", use_capture_mask, "use <sensor>/mask.png when the capture has one");
    v("min_depth_m", min_depth_m, "nearest valid depth, metres");
    v("max_depth_m", max_depth_m, "farthest valid depth, metres");
    v("near_percentile", near_percentile, "percentile of depths taken as the subject's front");
    v("subject_depth_m", subject_depth_m, "depth extent of the subject behind its front, metres");
    v("splat_radius_px", splat_radius_px, "radius of a depth pixel splatted into color, px");
    v("foreground_close_px", foreground_close_px, "closing radius filling depth holes, px");
    v("texture_wavelength_px", texture_wavelength_px, "wavelength of the hair texture cue, px");
    v("texture_threshold", texture_threshold, "texture above this share of its 90th percentile looks like hair");
    v("grabcut_scale", grabcut_scale, "GrabCut image scale (0: no GrabCut)");
    v("grabcut_iterations", grabcut_iterations, "GrabCut iterations");
    v("grabcut_min_seed_share", grabcut_min_seed_share,
      "below this share of its seed, GrabCut's result is taken as collapsed (0: never)");
    v("min_component_share", min_component_share, "drop components smaller than this share of the largest");
    v("clean_radius_px", clean_radius_px, "final open/close radius, px");
    v("refine", refine,
      "full-resolution colour refinement near the mask's outline and in its gaps");
    v("refine_band_px", refine_band_px, "refinement reaches this far outside the mask, px");
    v("refine_inset_px", refine_inset_px, "sure hair is this far inside the mask, px");
    v("refine_ring_px", refine_ring_px, "width of the sure-background ring beyond the band, px");
    v("refine_prior", refine_prior,
      "log-odds prior at refine_prior_px inside (+) or outside (-) the mask");
    v("refine_prior_px", refine_prior_px, "distance to the outline where the prior saturates, px");
    v("refine_bias", refine_bias, "log-odds against hair everywhere in the band");
    v("refine_bins", refine_bins, "histogram bins per colour channel");
    v("refine_bin_sigma", refine_bin_sigma, "histogram smoothing, bins");
    v("refine_smooth_px", refine_smooth_px, "spatial smoothing of the score, px (0: none)");
    v("refine_min_blob_px", refine_min_blob_px, "smaller hair or background blobs are flipped, px");
    v("refine_texture_weight", refine_texture_weight,
      "weight of the coherence term (0: colour only)");
    v("refine_texture_sigma_px", refine_texture_sigma_px, "window sigma of the coherence term, px");
    v("refine_collapsed_band_px", refine_collapsed_band_px,
      "refinement reach when GrabCut collapsed onto its seed, px (0: refine_band_px)");
    v("refine_ir_ratio", refine_ir_ratio,
      "mask pixels brighter in IR than this times the mask's median give the gap sample (0: off)");
    v("refine_ir_weight", refine_ir_weight,
      "weight of the gap sample added to the background histogram");
    v("refine_ir_hair_share", refine_ir_hair_share,
      "times the sure-hair histogram taken out of the gap sample's");
    v("refine_ir_penalty", refine_ir_penalty,
      "log-odds against hair on the IR-bright pixels themselves");
    v("refine_ir_min_px", refine_ir_min_px, "smallest gap sample used, px");
  }
  void Check() const;
};

// Foreground of the color image from depth: CV_8UC1, 255 where the subject's
// depth layer projects (see the header comment, step 2a). Also gives the
// z-buffered depth in the color image (metres, 0 = none) when `color_depth` is
// given, and the range-corrected IR amplitude of the same z-buffered depth
// pixel (ir x range^2 in m^2, CV_32FC1, 0 = none; `ir` CV_16UC1 of the depth
// size) when `color_ir` is given and `ir` is not empty.
cv::Mat DepthForegroundInColor(const Sensor& sensor, const cv::Mat& depth_mm,
                               const MaskOptions& options, cv::Mat* color_depth = nullptr,
                               const cv::Mat& ir = cv::Mat(), cv::Mat* color_ir = nullptr);

// Step 2d alone: refines `mask` (CV_8UC1 255 = hair, the size of the CV_8UC3
// `color`) in place by colour in a band around it (MaskOptions::refine_*;
// runs whatever `options.refine` says). Leaves it unchanged when either sure
// sample has under 100 pixels. `color_ir` (optional, CV_32FC1 of the color
// size, 0 = none: DepthForegroundInColor's) gives the IR gap sample.
void RefineHairMask(const cv::Mat& color, const MaskOptions& options, cv::Mat* mask,
                    const cv::Mat& color_ir = cv::Mat());

// Step (c)'s guard: GrabCut's hair (`grabcut`, CV_8UC1) when it covers at
// least `min_seed_share` of the textured `seed` it started from, else the
// seed (and *collapsed = true).
cv::Mat GrabCutOrSeed(const cv::Mat& grabcut, const cv::Mat& seed, double min_seed_share,
                      bool* collapsed);

// The hair mask (CV_8UC1, color size, 255 = hair). `summary` gets
// name "mask", source (0 whole image, 1 capture mask, 2 computed), pixels, share.
cv::Mat ComputeHairMask(const Sensor& sensor, const SensorFrames& frames,
                        const MaskOptions& options, StageSummary* summary = nullptr);

}  // namespace hairlab
