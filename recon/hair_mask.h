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
//    depth foreground, cleaned by morphology and small-component removal.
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
  // Connected components smaller than this share of the largest are dropped.
  double min_component_share = 0.05;
  // Final morphological opening/closing radius (full-resolution px).
  int clean_radius_px = 3;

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
    v("min_component_share", min_component_share, "drop components smaller than this share of the largest");
    v("clean_radius_px", clean_radius_px, "final open/close radius, px");
  }
  void Check() const;
};

// Foreground of the color image from depth: CV_8UC1, 255 where the subject's
// depth layer projects (see the header comment, step 2a). Also gives the
// z-buffered depth in the color image (metres, 0 = none) when `color_depth` is
// given.
cv::Mat DepthForegroundInColor(const Sensor& sensor, const cv::Mat& depth_mm,
                               const MaskOptions& options, cv::Mat* color_depth = nullptr);

// The hair mask (CV_8UC1, color size, 255 = hair). `summary` gets
// name "mask", source (0 whole image, 1 capture mask, 2 computed), pixels, share.
cv::Mat ComputeHairMask(const Sensor& sensor, const SensorFrames& frames,
                        const MaskOptions& options, StageSummary* summary = nullptr);

}  // namespace hairlab
