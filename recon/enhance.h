// Ridge enhancement of a hair image (the paper's Section 4, Figure 3): Hong,
// Wan & Jain 1998 "Fingerprint image enhancement", as in Peter Kovesi's
// implementation (ridgesegment, ridgeorient, ridgefreq, ridgefilter), with
// Kovesi's defaults (docs/references.md):
//
//   1. normalise to zero mean, unit std; region mask = blocks whose std >
//      `segment_threshold` (block `segment_block_px`), ANDed with the hair
//      mask; renormalise over the region;
//   2. block orientation from the smoothed structure tensor of Gaussian
//      gradients, and its reliability 1 - l_min / l_max;
//   3. ridge frequency per block (`freq_block_px`): project the block along
//      the ridge direction, find the peaks (window `freq_window_px`),
//      frequency = (peaks - 1) / (last - first), kept when the wavelength is in
//      [min_wavelength_px, max_wavelength_px]; the median over the mask;
//   4. filter every region pixel with the even Gabor of its orientation
//      (quantized to `angle_step_deg`) at the median frequency, sigma_x =
//      kx / f, sigma_y = ky / f;
//   5. binarise: > 0 inside the region.
//
// Takes a grey image (CV_32FC1 or CV_8UC1) and the hair mask; gives the
// filtered image and the binary ridge image (CV_8UC1 255 = ridge).
#pragma once

#include <opencv2/core.hpp>

#include "core/options.h"
#include "core/stage.h"

namespace hairlab {

struct EnhanceOptions {
  // Off: the binary ridge image is the hair mask itself thresholded at the
  // local mean (an ablation of Hong et al.).
  bool enabled = true;
  // ridgesegment (Kovesi): block size and std threshold on the normalised image.
  int segment_block_px = 16;
  double segment_threshold = 0.1;
  // ridgeorient (Kovesi): gradient sigma, block (structure tensor) sigma and
  // orientation smoothing sigma.
  double gradient_sigma_px = 1.0;
  double block_sigma_px = 7.0;
  double orient_smooth_sigma_px = 7.0;
  // Pixels whose orientation reliability is below this are left out of the region.
  double min_reliability = 0.0;
  // Orientation source: "gradient" (Hong/Kovesi) or "gabor" (the bank's field,
  // passed in by the pipeline).
  std::string orientation_source = "gradient";
  // ridgefreq (Kovesi): block size, peak window, wavelength bounds.
  int freq_block_px = 38;
  int freq_window_px = 5;
  double min_wavelength_px = 5.0;
  double max_wavelength_px = 15.0;
  // Used when no block gives a frequency (px).
  double fallback_wavelength_px = 6.0;
  // ridgefilter (Kovesi): kx, ky and the orientation step.
  double kx = 0.5;
  double ky = 0.5;
  double angle_step_deg = 3.0;
  // Work at this scale of the image (1 = full). Halving quarters the cost;
  // wavelength bounds are in full-resolution px.
  double scale = 1.0;

  template <class V>
  void Fields(V& v) {
    v("enabled", enabled, "Hong et al. enhancement (false: local-mean threshold)");
    v("segment_block_px", segment_block_px, "ridgesegment block size, px (Kovesi: 16)");
    v("segment_threshold", segment_threshold, "ridgesegment std threshold (Kovesi: 0.1)");
    v("gradient_sigma_px", gradient_sigma_px, "ridgeorient gradient sigma (Kovesi: 1)");
    v("block_sigma_px", block_sigma_px, "ridgeorient block sigma (Kovesi: 7)");
    v("orient_smooth_sigma_px", orient_smooth_sigma_px, "ridgeorient smoothing sigma (Kovesi: 7)");
    v("min_reliability", min_reliability, "drop pixels with orientation reliability below this");
    v("orientation_source", orientation_source, "\"gradient\" (Hong) or \"gabor\" (the bank's field)");
    v("freq_block_px", freq_block_px, "ridgefreq block size, px (Kovesi: 38)");
    v("freq_window_px", freq_window_px, "ridgefreq peak window, px (Kovesi: 5)");
    v("min_wavelength_px", min_wavelength_px, "shortest ridge wavelength, px (Kovesi: 5)");
    v("max_wavelength_px", max_wavelength_px, "longest ridge wavelength, px (Kovesi: 15)");
    v("fallback_wavelength_px", fallback_wavelength_px, "wavelength when no block gives one, px");
    v("kx", kx, "ridgefilter sigma_x = kx / f (Kovesi: 0.5)");
    v("ky", ky, "ridgefilter sigma_y = ky / f (Kovesi: 0.5)");
    v("angle_step_deg", angle_step_deg, "ridgefilter orientation step, deg (Kovesi: 3)");
    v("scale", scale, "work at this image scale (1 = full)");
  }
  void Check() const;
};

struct EnhanceResult {
  cv::Mat filtered;     // CV_32FC1, 0 outside the region
  cv::Mat binary;       // CV_8UC1, 255 = ridge
  cv::Mat region;       // CV_8UC1 255 where Hong's region mask and the hair mask agree
  cv::Mat orientation;  // CV_32FC1 ridge (strand) direction, radians [0, pi)
  cv::Mat reliability;  // CV_32FC1
  double median_wavelength_px = 0;  // 1 / median frequency (full-resolution px)
  int frequency_blocks = 0;         // blocks that gave a frequency
};

struct EnhanceInputs {
  cv::Mat grey;               // CV_32FC1 in [0, 1], or BGR
  cv::Mat mask;               // CV_8UC1 of the image size; empty: everywhere
  cv::Mat gabor_orientation;  // strand direction, radians, NaN off hair; used when
                              // orientation_source is "gabor", else may be empty
};

struct EnhanceSummary : Summary<EnhanceSummary> {
  EnhanceSummary() : Summary("enhance") {}
  int64_t region_pixels = 0;     // pixels of Hong's region within the mask
  int64_t ridge_pixels = 0;      // ridge pixels of the binary image
  double wavelength_px = 0;      // median ridge wavelength, px
  int frequency_blocks = 0;      // blocks that gave a frequency
  template <class V>
  void Fields(V& v) {
    v("region_pixels", region_pixels, "pixels of the enhanced region");
    v("ridge_pixels", ridge_pixels, "ridge pixels");
    v("wavelength_px", wavelength_px, "median ridge wavelength, px", Combine::kMax);
    v("frequency_blocks", frequency_blocks, "blocks that gave a frequency");
  }
};

EnhanceResult EnhanceRidges(const EnhanceInputs& inputs, const EnhanceOptions& options,
                            EnhanceSummary* summary = nullptr);

// Step 3 alone on a normalised image with a ridge orientation field: the
// median ridge wavelength over `mask` (px), 0 when no block gives one.
double MedianRidgeWavelength(const cv::Mat& normalised, const cv::Mat& orientation,
                             const cv::Mat& mask, const EnhanceOptions& options,
                             int* blocks = nullptr);

}  // namespace hairlab
