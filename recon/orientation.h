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
// Choices the paper leaves open (REFERENCE.md "Hair orientation"): the kernel
// shape of Chai et al. 2012's lineage (gamma 0.75, even/odd Gabor) at twice
// its size (sigma 3.2 px, lambda 8 px; see OrientationOptions);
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
// Speed: work is restricted to the mask's bounding box, at half resolution by
// default (`downsample`, the kernel scaled with it); each kernel is applied
// as a sum of separable rank-1 terms (SVD of the kernel, truncated where the
// residual is below `separable_tolerance`), in float32, orientations in parallel.
#pragma once

#include <opencv2/core.hpp>

#include "core/options.h"
#include "core/stage.h"

namespace hairlab {

struct OrientationOptions {
  // DESIGN.md fixed path `orientation.num_orientations`; the paper's 10.
  int num_orientations = 10;
  // DESIGN.md fixed path `orientation.continuous`; false = the paper's bins.
  bool continuous = false;
  // Kernel. REFERENCE.md's Chai et al. 2012 lineage is sigma 1.8, gamma 0.75,
  // lambda 4 px; on the simulator's default capture (hair ~0.8 m from a 1080p
  // Kinect v2) that kernel gave median errors of 16-19 deg (continuous) and
  // a kernel twice its size (sigma 3.2, lambda 8) 9.6-10.9 deg: the
  // strand texture there is coarser than in close-up photographs.
  double sigma_px = 3.2;
  double gamma = 0.75;  // aspect: sigma along the strand = sigma_px / gamma
  double lambda_px = 8.0;
  // Kernel half size in units of the larger sigma (3 covers 99.7 %).
  double half_size_sigmas = 3.0;
  // Quadrature energy (true) or the even kernel's |response| (false).
  bool quadrature = true;
  // Pre-smoothing of the grey image (px, 0 = none): JPEG blocks.
  double presmooth_sigma_px = 0.0;
  // Relative Frobenius error allowed when splitting a kernel into separable terms
  // (0: use the full 2D kernel with cv::filter2D).
  double separable_tolerance = 0.01;
  // Filter at 1/downsample of the resolution, with the kernel scaled to match
  // (sigma and lambda are full-resolution px), then interpolate the field back
  // (doubled-angle vectors, bilinear). 2 = 1/4 the pixels and 1/4 the taps: a
  // lambda 8 px kernel is still 4 px at half size, above Nyquist.
  int downsample = 2;
  // Energy pooling: each orientation's quadrature energy is averaged over a
  // Gaussian window of this sigma (full-resolution px; 0 = none) before the
  // argmax. It averages the noise of the energies down (the default
  // capture's shaded hair has a texture far below its pixel noise) at the
  // cost of one small blur per orientation; the orientation is not blurred.
  // 16 px: on the default capture (straight hair, mostly shaded in the right
  // view) median errors fell from 14.7 / 11.9 / 34.0 deg (back / left /
  // right, continuous, no pooling) to 1.4 / 1.5 / 5.7 (pooled power; 8 px:
  // 2.6 / 2.4 / 18); on the curly capture's back view from 21 to 12 deg. The
  // response image stays the paper's (the unpooled maximum); the confidence
  // is that of the pooled energies.
  double pool_sigma_px = 16.0;
  // Two pooling scales (pool_fine_sigma_px 0 = one; pool_sigma_px 0 turns
  // pooling off at both): the energies are also
  // pooled at this finer sigma, and a pixel takes the fine scale's
  // orientation and confidence wherever that confidence is at least
  // pool_fine_min_confidence: where the strand texture is strong enough to
  // stand on a small window, the window need not span the hair's turns.
  // A 16 px window over wavy hair (a 5 cm wave is ~65 px long at 0.8 m, its
  // crests curve with a radius of ~8 px) mixes the orientations of a crest;
  // on faint or shaded texture the fine scale's confidence is low and the
  // coarse window keeps its noise averaging.
  // Measured on model-3 captures, seeds 1 / 2, F1 2mm_20deg of the guides
  // (null model ~0.04-0.05 on wavy; streamlines at 1 px):
  //   16 px alone:               wavy 0.190 / --,     default 0.528, regress_small 0.398
  //   4 px alone:                wavy 0.262 / 0.263,  default 0.483 / 0.496, regress 0.355
  //                              (regress right view 20 deg median error, precision -0.2)
  //   16 + 4 px at 0.5 / 0.4 / 0.3: wavy 0.213 / 0.237 / 0.250, default 0.529 / 0.531 /
  //                              0.515, regress 0.416 / 0.416 / 0.393 (right view 3.1 /
  //                              5.0 / 11.5 deg).
  // Choosing the scale by the higher confidence of the two (the coarse one
  // wins nearly everywhere: averaging raises confidence) or pooling 16 px
  // along each orientation and 2-4 px across it did worse.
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

// `summary`: name "orientation", pixels, orientations, kernel_terms.
OrientationField ComputeOrientationField(const cv::Mat& grey, const cv::Mat& mask,
                                         const OrientationOptions& options,
                                         StageSummary* summary = nullptr);

// The bank's kernels (even, odd) at orientation `theta` (strand direction),
// as used above; for tests and the side-by-side benchmark.
void MakeGaborKernels(const OrientationOptions& options, double theta, cv::Mat* even, cv::Mat* odd);

// The reference the issue asks to measure against: cv::getGaborKernel +
// cv::filter2D per orientation over the whole image, argmax. Same outputs
// (no confidence) and convention; for benchmarks.
OrientationField ReferenceGaborBank(const cv::Mat& grey, const OrientationOptions& options);

// Grey float image of a BGR color image (CV_32FC1 in [0, 1]).
cv::Mat GreyFloat(const cv::Mat& bgr);

}  // namespace hairlab
