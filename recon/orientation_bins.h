// The per-pixel choice among a Gabor bank's orientation bins (the paper's
// Section 4 orientation field; recon/orientation.h): the argmax bin, its
// log-parabola sub-bin refinement and the resultant-length confidence,
// accumulated while the bank's energy images arrive one orientation at a time.
// The bank then holds a few energy images instead of one per orientation
// (180 orientations of a 450 x 450 px box were 430 MB), and the choice reads
// each image once, in order, instead of gathering n values per pixel.
//
// The arithmetic is the per-pixel gather's exactly (bins summed in order, the
// first maximum wins), so the choice does not depend on how the bins were
// grouped or how the rows were split among threads.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

namespace hairlab {

struct BinChoice {
  double theta = 0;       // radians [0, pi)
  double confidence = 0;  // [0, 1]
};

class OrientationBinReducer {
 public:
  // `num_bins` bins at theta_i = i pi / num_bins over a width x height image,
  // on the pixels of `mask` (CV_8UC1 of that size, nonzero = choose here;
  // empty: every pixel). The mask is referred to, not copied.
  OrientationBinReducer(int num_bins, int width, int height, const cv::Mat& mask = cv::Mat());

  // The energies of bins first_bin, first_bin + 1, ... (one CV_32FC1 image
  // of the reducer's size each) on rows [y0, y1). Every row sees the bins in
  // order 0, 1, ..., n-1, in as many calls as the caller likes; different
  // rows may be added from different threads at the same time. A pixel's
  // running state is read and written once per call, so a call should carry
  // several bins.
  void AddRows(int first_bin, const std::vector<const cv::Mat*>& energies, int y0, int y1);

  // After the last bin: the orientation of pixel (x, y): the argmax bin,
  // refined by the log-parabola through it and its (wrapped) neighbours when
  // `continuous`, and the confidence: the resultant length of the
  // min-subtracted energies over doubled angles, over their sum.
  // (x, y) must be a pixel of the mask.
  BinChoice Choose(int x, int y, bool continuous) const;

 private:
  int n_, width_, height_;
  cv::Mat mask_;
  std::vector<double> cos2_, sin2_;
  // Per pixel, row-major, set by bin 0 (left uninitialised off the mask): the
  // best energy so far and its bin, the smallest, the previous bin's and the
  // first bin's energies, the best's neighbours (the next one filled when it
  // arrives), and the three sums.
  std::unique_ptr<float[]> best_, min_, prev_, first_, before_, after_;
  std::unique_ptr<int32_t[]> bin_;
  std::unique_ptr<double[]> sum_, sum_cos_, sum_sin_;
};

}  // namespace hairlab
