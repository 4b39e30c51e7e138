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

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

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
  // "predefined length threshold").
  double min_length_px = 15.0;

  template <class V>
  void Fields(V& v) {
    v("thinning", thinning, "\"zhang_suen\" or \"guo_hall\"");
    v("mask_erode_px", mask_erode_px, "erode the hair mask before applying it, px");
    v("junction_clear_radius_px", junction_clear_radius_px, "radius cleared around junctions, px");
    v("min_length_px", min_length_px, "drop polylines shorter than this, px");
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

// Crossing number of pixel (x, y) of a 0/1 CV_8UC1 image (outside = 0).
int CrossingNumber(const cv::Mat& binary01, int x, int y);

// `summary`: name "trace", skeleton_pixels, junctions, isolated, polylines, dropped_short.
TraceResult TraceRidges(const cv::Mat& ridges, const cv::Mat& mask, const TraceOptions& options,
                        StageSummary* summary = nullptr);

}  // namespace hairlab
