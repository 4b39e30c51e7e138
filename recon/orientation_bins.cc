#include "recon/orientation_bins.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"

namespace hairlab {
namespace {

constexpr double kPi = 3.14159265358979323846;

}  // namespace

OrientationBinReducer::OrientationBinReducer(int num_bins, int width, int height,
                                             const cv::Mat& mask)
    : n_(num_bins), width_(width), height_(height), mask_(mask), cos2_(num_bins), sin2_(num_bins) {
  HAIRLAB_CHECK(num_bins >= 2, "orientation bins: need at least 2, got ", num_bins);
  HAIRLAB_CHECK(width >= 0 && height >= 0, "orientation bins: bad size ", width, "x", height);
  HAIRLAB_CHECK(
      mask.empty() || (mask.type() == CV_8UC1 && mask.cols == width && mask.rows == height),
      "orientation bins: mask must be CV_8UC1 of ", width, "x", height);
  for (int i = 0; i < n_; ++i) {
    const double theta = i * kPi / n_;
    cos2_[i] = std::cos(2 * theta);
    sin2_[i] = std::sin(2 * theta);
  }
  const size_t pixels = static_cast<size_t>(width) * height;
  for (auto* a : {&best_, &min_, &prev_, &first_, &before_, &after_})
    *a = std::make_unique_for_overwrite<float[]>(pixels);
  bin_ = std::make_unique_for_overwrite<int32_t[]>(pixels);
  for (auto* a : {&sum_, &sum_cos_, &sum_sin_})
    *a = std::make_unique_for_overwrite<double[]>(pixels);
}

void OrientationBinReducer::AddRows(int first_bin, const std::vector<const cv::Mat*>& energies,
                                    int y0, int y1) {
  const int k = static_cast<int>(energies.size());
  HAIRLAB_CHECK(first_bin >= 0 && first_bin + k <= n_, "orientation bins: bins ", first_bin, " to ",
                first_bin + k - 1, " of ", n_);
  HAIRLAB_CHECK(y0 >= 0 && y0 <= y1 && y1 <= height_, "orientation bins: rows ", y0, " to ", y1,
                " outside the reducer's ", height_);
  for (const cv::Mat* e : energies)
    HAIRLAB_CHECK(e->type() == CV_32FC1 && e->cols == width_ && e->rows == height_,
                  "orientation bins: energy must be CV_32FC1 of the reducer's size");
  std::vector<const float*> rows(k);
  for (int y = y0; y < y1; ++y) {
    for (int i = 0; i < k; ++i) rows[i] = energies[i]->ptr<float>(y);
    const uchar* m = mask_.empty() ? nullptr : mask_.ptr<uchar>(y);
    const size_t row = static_cast<size_t>(y) * width_;
    for (int x = 0; x < width_; ++x) {
      if (m && !m[x]) continue;
      const size_t p = row + x;
      float best = -1.f, mn = std::numeric_limits<float>::max(), prev = 0.f, before = 0.f,
            after = 0.f;
      int32_t bi = 0;
      double sr = 0, sc = 0, ss = 0;
      if (first_bin > 0) {
        best = best_[p], mn = min_[p], prev = prev_[p], before = before_[p], after = after_[p];
        bi = bin_[p];
        sr = sum_[p], sc = sum_cos_[p], ss = sum_sin_[p];
      } else if (k > 0) {
        first_[p] = rows[0][x];
      }
      for (int i = 0; i < k; ++i) {
        const int bin = first_bin + i;
        const float v = rows[i][x];
        if (bin > 0 && bi == bin - 1) after = v;
        if (v > best) {
          best = v;
          bi = bin;
          before = prev;  // bin 0's is the last bin's, taken in Choose
        }
        mn = std::min(mn, v);
        sr += v;
        sc += v * cos2_[bin];
        ss += v * sin2_[bin];
        prev = v;
      }
      best_[p] = best;
      min_[p] = mn;
      prev_[p] = prev;
      before_[p] = before;
      after_[p] = after;
      bin_[p] = bi;
      sum_[p] = sr;
      sum_cos_[p] = sc;
      sum_sin_[p] = ss;
    }
  }
}

BinChoice OrientationBinReducer::Choose(int x, int y, bool continuous) const {
  const size_t p = static_cast<size_t>(y) * width_ + x;
  const float tiny = 1e-12f;
  const int bi = bin_[p];
  const float rb = best_[p];
  BinChoice c;
  double theta = bi * kPi / n_;
  if (continuous) {
    // Wrap-around neighbours: bin 0's previous is bin n-1 (the last added),
    // bin n-1's next is bin 0.
    const float rm = bi == 0 ? prev_[p] : before_[p];
    const float rp = bi == n_ - 1 ? first_[p] : after_[p];
    const double lm = std::log(std::max(rm, tiny)), l0 = std::log(std::max(rb, tiny)),
                 lp = std::log(std::max(rp, tiny));
    const double denom = lm - 2 * l0 + lp;
    if (denom < 0) {
      const double delta = std::clamp(0.5 * (lm - lp) / denom, -0.5, 0.5);
      theta += delta * kPi / n_;
    }
  }
  theta = std::fmod(theta, kPi);
  if (theta < 0) theta += kPi;
  if (theta >= kPi) theta -= kPi;
  c.theta = theta;
  // Confidence: sum(cos2) and sum(sin2) over equidistant bins vanish, so the
  // minimum drops out of the vector sum.
  const double total = sum_[p] - n_ * static_cast<double>(min_[p]);
  if (total > 1e-12) {
    c.confidence =
        std::min(1.0, std::sqrt(sum_cos_[p] * sum_cos_[p] + sum_sin_[p] * sum_sin_[p]) / total);
  }
  return c;
}

}  // namespace hairlab
