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
//    to its 90th percentile over the head's disc, or over the foreground when
//    no head was found), which seeds (c) a GrabCut (color
//    GMMs; outside the foreground is sure background) at reduced resolution (full-size GrabCut
//    costs ~10 s per 1080p view); the result is upsampled, restricted to the
//    depth foreground, cleaned by morphology and small-component removal;
//    (d) a full-resolution colour refinement in a band around that mask
//    recovers the rim the reduced resolution loses and carves gaps between
//    wisps where the background shows (MaskOptions::refine). The refined mask
//    may leave the depth foreground by at most `refine_band_px`. Pixels of
//    the mask much brighter in IR than the hair's (the lower of the mask's
//    and the head top's median; skin, scalp or wall seen through wisp gaps)
//    give that refinement a gap colour sample and are carved themselves
//    (MaskOptions::refine_ir_*).
// 3. With a head localisation (recon/head.h): a view where no head was found
//    gets no hair (a warning says why); otherwise the depth foreground is cut
//    to the head region before (b), GrabCut's outside is sure background, the
//    components kept are those that touch the head's disc, and the refined
//    mask stays in the region.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/capture.h"
#include "core/options.h"
#include "core/sensor.h"
#include "core/stage.h"
#include "recon/head.h"

namespace hairlab {

// The refinement's and the IR cue's values were chosen by mean IoU against
// the truth mask over the tune scenes' views (`tools/sim_wisps maskeval`;
// `default`, `wavy`, `curly`, `short`, `blonde`, `straight_dark`): 0.865
// without the refinement, 0.920 with it; the tables are in this header at
// commit b845650.
struct MaskOptions {
  bool enabled = true;  // false: every pixel is "hair" (an ablation)
  bool use_capture_mask = true;  // use <sensor>/mask.png when present (fixed path, docs/formats.md)
  double min_depth_m = 0.5;  // depth foreground bounds: the Kinect v2 range (docs/references.md)
  double max_depth_m = 4.5;
  double near_percentile = 2.0;  // the subject's nearest surface: this percentile of valid depths
  double subject_depth_m = 0.45;  // subject depth behind it: a head with hair is ~0.35 m
  double head_front_margin_m = 0.05;  // with a head found, the front is this far before its sphere
  int splat_radius_px = 2;  // depth pixel splat in color px (the color camera is ~2.9x finer)
  int foreground_close_px = 15;  // closing radius filling depth holes on dark fibres, px
  // Texture cue: coherent gradient energy over two of these wavelengths (px,
  // the ridge spacing), hair above texture_threshold of a reference: the
  // 90th percentile over the head's disc ("head", when a head was found) or
  // over the whole depth foreground ("foreground"). Dark clothes score high
  // on this brightness-relative measure, so with a body in the region the
  // foreground's percentile lies above bright hair: on the tune scenes'
  // bodies (simulator model 7) "head" took `blonde`'s right view IoU 0.30 ->
  // 0.89 and `short`'s left 0.40 -> 0.80, the other tune views within 0.01.
  double texture_wavelength_px = 6.0;
  double texture_threshold = 0.3;
  std::string texture_reference = "head";
  double grabcut_scale = 0.25;  // GrabCut at this image scale (0: off); full size costs ~10 s per view
  int grabcut_iterations = 3;
  // GrabCut's hair must cover this share of its textured seed, else the seed
  // is used (its colour models collapsed: `straight_dark` back view IoU 0 -> 0.87).
  double grabcut_min_seed_share = 0.5;
  double min_component_share = 0.05;  // smaller components (share of the largest) are dropped
  int clean_radius_px = 3;            // final opening/closing radius, px
  // (d) Colour refinement in a band of refine_band_px around the mask:
  // histograms of sure hair (refine_inset_px inside) and sure background (a
  // ring refine_ring_px wide beyond the band) give a log-likelihood ratio,
  // with a prior of +-refine_prior log-odds reached at refine_prior_px from
  // the outline and refine_bias against hair (whose sample holds the gaps).
  bool refine = true;
  int refine_band_px = 40;
  int refine_inset_px = 8;
  int refine_ring_px = 40;
  double refine_prior = 1.0;
  double refine_prior_px = 24.0;
  double refine_bias = 0.5;
  int refine_bins = 32;            // bins per BGR channel (16: IoU 0.02 lower)
  double refine_bin_sigma = 1.0;   // histogram smoothing, bins
  double refine_smooth_px = 1.0;   // score smoothing, px: gaps of 2 px survive
  int refine_min_blob_px = 30;     // smaller hair or background blobs are flipped, px
  // Structure-tensor coherence as a second likelihood (weight; 0 = off): a
  // gap's edges are coherent, and it turned misses into false positives.
  double refine_texture_weight = 0.0;
  double refine_texture_sigma_px = 2.0;
  // Where GrabCut collapsed, the refinement reaches this far, px (0 =
  // refine_band_px), within refine_band_px of the depth foreground:
  // `blonde` right view IoU 0.37 -> 0.88.
  int refine_collapsed_band_px = 200;
  // IR cue (0 ratio or no IR: off): mask and band pixels brighter in
  // range-corrected IR than refine_ir_ratio times the mask's median are gaps
  // (skin, scalp, wall reflect several times more at 850 nm). From
  // refine_ir_min_px pixels on, their histogram less refine_ir_hair_share
  // times the hair one is added to the background's at refine_ir_weight, and
  // they take refine_ir_penalty log-odds against hair (`default` IoU
  // 0.91 -> 0.93 per view).
  double refine_ir_ratio = 3.0;
  // The hair's IR level that ratio multiplies: "head", the lower of the
  // mask's median and the median inside the upper half of the head's disc
  // (hair covers it in every view; when a head was found), or "mask", the
  // mask's median. A face or neck filling the mask raises the mask's median
  // until skin does not look bright; scalp seen through a thin crown raises
  // the disc's, hence the lower of the two. On the tune scenes
  // (simulator model 7) "head" took `short`'s right view IoU 0.42 -> 0.78
  // and its back 0.73 -> 0.76, every other tune view (regress_small's too)
  // within 0.003.
  std::string refine_ir_reference = "head";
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
    v("head_front_margin_m", head_front_margin_m,
      "with a head found: the subject's front this far before the head sphere, metres");
    v("splat_radius_px", splat_radius_px, "radius of a depth pixel splatted into color, px");
    v("foreground_close_px", foreground_close_px, "closing radius filling depth holes, px");
    v("texture_wavelength_px", texture_wavelength_px, "wavelength of the hair texture cue, px");
    v("texture_threshold", texture_threshold, "texture above this share of its 90th percentile looks like hair");
    v("texture_reference", texture_reference,
      "where that percentile is taken: head (the head's disc, when found) or foreground");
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
    v("refine_ir_reference", refine_ir_reference,
      "the hair's IR level: head (the lower of the mask's and the head top's median) or mask");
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
// `near_m` > 0 puts the subject's front there (planar depth, metres) in
// place of the near_percentile of the valid depths (the head's front, when
// the head was found: a small head in a large view is under 2 % of it).
cv::Mat DepthForegroundInColor(const Sensor& sensor, const cv::Mat& depth_mm,
                               const MaskOptions& options, cv::Mat* color_depth = nullptr,
                               const cv::Mat& ir = cv::Mat(), cv::Mat* color_ir = nullptr,
                               double near_m = 0);

// Step 2d alone: refines `mask` (CV_8UC1 255 = hair, the size of the CV_8UC3
// `color`) in place by colour in a band around it (MaskOptions::refine_*;
// runs whatever `options.refine` says). Leaves it unchanged when either sure
// sample has under 100 pixels. `color_ir` (optional, CV_32FC1 of the color
// size, 0 = none: DepthForegroundInColor's) gives the IR gap sample;
// `ir_reference` (optional, CV_8UC1 of the color size) is a second place,
// within the mask, to take the hair's IR median from, used where it is the
// lower one (ComputeHairMask passes the upper half of the head's disc; under
// 200 valid pixels there: not used).
void RefineHairMask(const cv::Mat& color, const MaskOptions& options, cv::Mat* mask,
                    const cv::Mat& color_ir = cv::Mat(), const cv::Mat& ir_reference = cv::Mat());

// Step (c)'s guard: GrabCut's hair (`grabcut`, CV_8UC1) when it covers at
// least `min_seed_share` of the textured `seed` it started from, else the
// seed (and *collapsed = true).
cv::Mat GrabCutOrSeed(const cv::Mat& grabcut, const cv::Mat& seed, double min_seed_share,
                      bool* collapsed);

struct MaskSummary : Summary<MaskSummary> {
  MaskSummary() : Summary("mask") {}
  int source = 0;               // 0 whole image (stage off), 1 capture mask, 2 computed
  int64_t pixels = 0;           // hair pixels
  double share = 0;             // hair pixels / image pixels
  double foreground_share = 0;  // depth foreground / image, at the working scale
  int grabcut_collapsed = 0;    // 1 when GrabCut lost its seed and the texture was kept
  int no_head = 0;              // 1 when the view had no head (so no hair)
  int64_t outside_head_px = 0;  // foreground pixels (working scale) outside the head region
  double refine_s = 0;          // seconds spent in the colour refinement
  template <class V>
  void Fields(V& v) {
    v("source", source, "0 whole image, 1 capture mask, 2 computed", Combine::kMax);
    v("pixels", pixels, "hair pixels");
    v("share", share, "hair pixels / image pixels", Combine::kMax);
    v("foreground_share", foreground_share, "depth foreground / image", Combine::kMax);
    v("grabcut_collapsed", grabcut_collapsed, "views where GrabCut lost its seed");
    v("no_head", no_head, "views without a head, so without hair");
    v("outside_head_px", outside_head_px, "foreground px (working scale) cut as outside the head region");
    v("refine_s", refine_s, "seconds in the colour refinement");
  }
};

// The hair mask (CV_8UC1, color size, 255 = hair). `head`: the view's head
// localisation (step 3); nullptr searches the whole depth foreground.
cv::Mat ComputeHairMask(const Sensor& sensor, const SensorFrames& frames,
                        const MaskOptions& options, MaskSummary* summary = nullptr,
                        const HeadLocation* head = nullptr);

// Rays (z = 1) of every pixel of `camera` (CameraModel::PixelRays), cached
// per camera: undistortion is a Newton iteration per pixel and a capture has
// a few cameras.
std::vector<Eigen::Vector3f> CachedPixelRays(const CameraModel& camera);

}  // namespace hairlab
