// Orientation field of a hair image (the paper's Section 4, Figure 2): a bank
// of Gabor filters at `num_orientations` equidistant orientations over
// [0, 180 deg) (the paper: 10); per pixel the orientation of the maximum
// response, and that maximum as the "Gabor response" image; plus a confidence.
//
// Takes a grey image (CV_32FC1 or CV_8UC1) and a mask (CV_8UC1, 255 = work
// here; empty = everywhere); gives orientation (CV_32FC1, radians in [0, pi),
// NaN off the mask), confidence and response (CV_32FC1, 0 off the mask).
//
// Orientation convention: the angle of the strand (the ridge direction, not
// the intensity gradient) in image coordinates, measured from the +x axis
// toward +y (down): 0 = horizontal, pi/2 = vertical.
//
// Choices the paper leaves open (the paper's "hair orientation"): the kernel
// of Chai et al. 2012's lineage (even/odd Gabor, lambda 4 px), elongated
// along the strand (gamma 0.5; see OrientationOptions);
// response = the quadrature energy |even + i odd| (phase-invariant, so a
// pixel between a ridge and a valley still answers; `quadrature` false uses
// |even| as Chai does); confidence = the resultant length of the responses
// (minus their minimum) as weights on the doubled orientation angles, over
// their sum: 1 = one sharp orientation, 0 = no preference (a flat response).
//
// Energy pooling (`pool_sigma_px`, hairlab's addition): each orientation's
// energy is averaged over a Gaussian window before the argmax, so the choice
// rests on a neighbourhood's evidence rather than one noisy response; the
// output stays the paper's (the argmax bin, or its sub-bin refinement). A
// second, finer pooling scale takes over wherever its own confidence is high
// (`pool_fine_sigma_px`, `pool_fine_min_confidence`), so wavy hair's turns
// are not averaged away where the texture can carry a small window.
//
// Continuous mode (`continuous`): the log responses of the best bin and its two
// neighbours are fitted with a parabola (a Gaussian orientation tuning curve is
// a parabola in log space, so this is exact for it), removing the
// 180/num_orientations quantization at no extra filtering cost.
//
// Speed: work is restricted to the mask's bounding box, at full resolution by
// default (`downsample` > 1 scales the kernel with it); each kernel is applied
// as a sum of separable rank-1 terms (SVD of the kernel, truncated where the
// residual is below `separable_tolerance`), in float32, orientations in parallel;
// each group of orientations' energies is folded into the per-pixel choice
// as it is made (recon/orientation_bins.h), so memory does not grow with
// `num_orientations`.
#pragma once

#include <opencv2/core.hpp>

#include "core/options.h"
#include "core/stage.h"

namespace hairlab {

// The kernel, its resolution and the pooling scales were chosen on the tune
// scenes only (experiments/splits/tune.json; median orientation error per
// view inside the true hair mask, `tools/orientation_probe`, simulator model
// 7, seed 1; F1 2mm_20deg of the whole reconstruction); results/orientation/
// holds the tables.
struct OrientationOptions {
  int num_orientations = 10;  // fixed path, docs/formats.md; the paper's 10
  // Sub-bin refinement (fixed path, docs/formats.md; false = the paper's
  // bins): 10 bins alone leave up to 4.5 deg of quantization on straight hair.
  bool continuous = true;
  // Kernel, px, at full resolution: Chai et al. 2012's wavelength, elongated
  // (sigma along the strand = sigma_px / gamma = 3.2 px). The fibres' texture
  // at 1080p is 3-5 px across; a twice-as-large kernel (sigma 3.2, lambda 8,
  // gamma 0.75, at half resolution) answers to wisps and shading instead and
  // spans a wave's crest: mean of the tune views' medians 10.8 deg with it,
  // 7.2 with this one (curly 24-45 against 11-23 deg, default 2.0-3.1
  // against 1.5-2.1; wavy's right view 24.6 against 26.7).
  double sigma_px = 1.6;
  double gamma = 0.5;  // aspect: sigma along the strand = sigma_px / gamma
  double lambda_px = 4.0;
  double half_size_sigmas = 3.0;  // kernel half size in larger sigmas (99.7 %)
  bool quadrature = true;         // quadrature energy; false = |even response| (Chai)
  double presmooth_sigma_px = 0.0;  // Gaussian pre-smoothing, px (JPEG blocks; 0 = none)
  double separable_tolerance = 0.01;  // relative rank-1 split error (0: full cv::filter2D)
  // Filter at 1/downsample resolution (kernel scaled; the field interpolated
  // back in doubled angles), for speed: 2 with lambda 5 costs a third and
  // gives up a sixth of the gain above (mean 8.4 deg).
  int downsample = 1;
  // Energy pooling before the argmax, full-resolution px (0 = none): the
  // shaded hair's texture is far below its pixel noise; 16 px took `default`'s
  // median error from 12-34 deg to 1.4-5.7 deg (8 px: 2.4-18 deg).
  double pool_sigma_px = 16.0;
  // A finer pooling scale where its own confidence reaches
  // pool_fine_min_confidence (0 = one scale): wavy hair's crests curve with a
  // radius of ~8 px, which a 16 px window averages away; 4 px at 0.4 raised
  // `wavy`'s F1 2mm_20deg from 0.19 to 0.24 without lowering `default`'s.
  double pool_fine_sigma_px = 4.0;
  double pool_fine_min_confidence = 0.4;

  template <class V>
  void Fields(V& v) {
    v("num_orientations", num_orientations, "Gabor orientations over [0, 180) deg (paper: 10)");
    v("continuous", continuous, "sub-bin orientation by log-parabola interpolation");
    v("sigma_px", sigma_px, "Gabor sigma across the strand, px");
    v("gamma", gamma, "Gabor aspect ratio (sigma along = sigma / gamma)");
    v("lambda_px", lambda_px, "Gabor wavelength, px");
    v("half_size_sigmas", half_size_sigmas, "kernel half size in sigmas");
    v("quadrature", quadrature, "quadrature energy (true) or |even response| (false)");
    v("presmooth_sigma_px", presmooth_sigma_px, "Gaussian pre-smoothing, px (0: none)");
    v("separable_tolerance", separable_tolerance, "rank-1 split tolerance (0: plain filter2D)");
    v("downsample", downsample, "filter at 1/downsample resolution (1: full)");
    v("pool_sigma_px", pool_sigma_px, "Gaussian energy pooling before the argmax, px (0: none)");
    v("pool_fine_sigma_px", pool_fine_sigma_px,
      "second, finer energy pooling, px (0: one scale only)");
    v("pool_fine_min_confidence", pool_fine_min_confidence,
      "a pixel takes the fine scale where its confidence is at least this");
  }
  void Check() const;
};

struct OrientationField {
  cv::Mat orientation;  // CV_32FC1 radians [0, pi), NaN off the mask
  cv::Mat confidence;   // CV_32FC1 [0, 1], 0 off the mask
  cv::Mat response;     // CV_32FC1 max Gabor response, 0 off the mask
};

struct OrientationSummary : Summary<OrientationSummary> {
  OrientationSummary() : Summary("orientation") {}
  int64_t pixels = 0;      // pixels given an orientation (the mask's)
  int64_t box_pixels = 0;  // pixels of the mask's box the bank filtered
  int orientations = 0;    // orientations in the bank
  int kernel_terms = 0;    // separable filter passes per image (the cost)
  int downsample = 1;      // the bank ran at 1/downsample resolution
  template <class V>
  void Fields(V& v) {
    v("pixels", pixels, "pixels given an orientation");
    v("box_pixels", box_pixels, "pixels of the filtered mask box");
    v("orientations", orientations, "orientations in the bank", Combine::kMax);
    v("kernel_terms", kernel_terms, "separable filter passes", Combine::kMax);
    v("downsample", downsample, "filtering resolution divisor", Combine::kMax);
  }
};

// The field over `mask` (CV_8UC1 of the image size; empty: everywhere).
OrientationField ComputeOrientationField(const cv::Mat& grey, const cv::Mat& mask,
                                         const OrientationOptions& options,
                                         OrientationSummary* summary = nullptr);

// The bank's kernels (even, odd) at orientation `theta` (strand direction),
// as used above; for tests and the side-by-side benchmark.
void MakeGaborKernels(const OrientationOptions& options, double theta, cv::Mat* even, cv::Mat* odd);

// The plain reference to measure against: cv::getGaborKernel +
// cv::filter2D per orientation over the whole image, argmax. Same outputs
// (no confidence) and convention; for benchmarks.
OrientationField ReferenceGaborBank(const cv::Mat& grey, const OrientationOptions& options);

// Grey float image of a BGR color image (CV_32FC1 in [0, 1]).
cv::Mat GreyFloat(const cv::Mat& bgr);

}  // namespace hairlab
