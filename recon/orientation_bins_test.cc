#include "recon/orientation_bins.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "core/error.h"
#include "core/parallel.h"
#include "recon/orientation.h"

namespace hairlab {
namespace {

constexpr double kPi = 3.14159265358979323846;

// The plain choice from every bin's energy at one pixel, written
// independently of the reducer: the first maximum, the log-parabola through
// it and its wrapped neighbours, and the resultant length over doubled angles
// of the energies minus their minimum, over their sum.
BinChoice Gathered(const std::vector<float>& v, bool continuous) {
  const int n = static_cast<int>(v.size());
  int bi = 0;
  for (int i = 1; i < n; ++i)
    if (v[i] > v[bi]) bi = i;
  double theta = bi * kPi / n;
  if (continuous) {
    auto lg = [](float e) { return std::log(std::max(e, 1e-12f)); };
    const double lm = lg(v[(bi + n - 1) % n]), l0 = lg(v[bi]), lp = lg(v[(bi + 1) % n]);
    const double denom = lm - 2 * l0 + lp;
    if (denom < 0) theta += std::clamp(0.5 * (lm - lp) / denom, -0.5, 0.5) * kPi / n;
  }
  theta = std::fmod(theta, kPi);
  if (theta < 0) theta += kPi;
  if (theta >= kPi) theta -= kPi;
  const float mn = *std::min_element(v.begin(), v.end());
  double sr = 0, sc = 0, ss = 0;
  for (int i = 0; i < n; ++i) {
    sr += v[i] - static_cast<double>(mn);
    sc += v[i] * std::cos(2 * i * kPi / n);
    ss += v[i] * std::sin(2 * i * kPi / n);
  }
  BinChoice c;
  c.theta = theta;
  if (sr > 1e-12) c.confidence = std::min(1.0, std::hypot(sc, ss) / sr);
  return c;
}

// n random energy images, with ties (quantized values) and zeros, so that
// the first-maximum rule and the wrap-around neighbours are exercised.
std::vector<cv::Mat> RandomEnergies(int n, int w, int h, uint64_t seed) {
  cv::RNG rng(seed);
  std::vector<cv::Mat> out(n);
  for (auto& m : out) {
    m.create(h, w, CV_32F);
    rng.fill(m, cv::RNG::UNIFORM, 0.0, 1.0);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        float& v = m.at<float>(y, x);
        if (x % 3 == 0) v = std::round(v * 4) / 4;  // ties between bins
        if (x % 7 == 0 && y % 2 == 0) v = 0.f;      // flat zero pixels
      }
  }
  return out;
}

// `masked`: the reducer works on a mask's pixels only (about two thirds of
// them), and only those are compared.
void ExpectMatchesGathered(int n, bool continuous, bool masked, uint64_t seed) {
  const int w = 37, h = 23;
  const std::vector<cv::Mat> e = RandomEnergies(n, w, h, seed);
  cv::Mat mask;
  if (masked) {
    mask = cv::Mat::zeros(h, w, CV_8U);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) mask.at<uchar>(y, x) = (x + 2 * y) % 3 ? 255 : 0;
  }
  OrientationBinReducer r(n, w, h, mask);
  // Bins in groups of 1, 3, 9, ... and rows split unevenly, as the bank and
  // its threads do.
  for (int first = 0, size = 1; first < n; size *= 3) {
    const int end = std::min(n, first + size);
    std::vector<const cv::Mat*> group;
    for (int i = first; i < end; ++i) group.push_back(&e[i]);
    r.AddRows(first, group, 0, 5);
    r.AddRows(first, group, 5, h);
    first = end;
  }
  int wrapped = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      if (masked && !mask.at<uchar>(y, x)) continue;
      std::vector<float> v(n);
      for (int i = 0; i < n; ++i) v[i] = e[i].at<float>(y, x);
      const BinChoice want = Gathered(v, continuous);
      const BinChoice got = r.Choose(x, y, continuous);
      ASSERT_NEAR(got.theta, want.theta, 1e-12) << "n " << n << " at " << x << "," << y;
      ASSERT_NEAR(got.confidence, want.confidence, 1e-9) << "n " << n << " at " << x << "," << y;
      const int bi = static_cast<int>(std::max_element(v.begin(), v.end()) - v.begin());
      if (bi == 0 || bi == n - 1) ++wrapped;
    }
  EXPECT_GT(wrapped, 0) << "no pixel exercised the wrap-around neighbours";
}

TEST(OrientationBins, EqualTheChoiceFromEveryBinsEnergyOnRandomImages) {
  for (int n : {2, 3, 10, 36, 180}) {
    ExpectMatchesGathered(n, false, false, 11 + n);
    ExpectMatchesGathered(n, true, false, 29 + n);
    ExpectMatchesGathered(n, true, true, 47 + n);
  }
}

TEST(OrientationBins, RejectWrongSizesAndBins) {
  OrientationBinReducer r(10, 8, 4);
  cv::Mat ok = cv::Mat::zeros(4, 8, CV_32F), wide = cv::Mat::zeros(4, 9, CV_32F);
  const cv::Mat f64 = cv::Mat::zeros(4, 8, CV_64F);
  EXPECT_THROW(r.AddRows(0, {&wide}, 0, 4), Error);
  EXPECT_THROW(r.AddRows(10, {&ok}, 0, 4), Error);
  EXPECT_THROW(r.AddRows(9, {&ok, &ok}, 0, 4), Error);
  EXPECT_THROW(r.AddRows(0, {&f64}, 0, 4), Error);
  EXPECT_THROW(r.AddRows(0, {&ok}, 0, 5), Error);
  EXPECT_THROW(OrientationBinReducer(1, 8, 4), Error);
  EXPECT_THROW(OrientationBinReducer(10, 8, 4, cv::Mat::zeros(4, 9, CV_8U)), Error);
}

// The field does not depend on the thread count (which sets how many
// orientations the bank filters at a time): bytes equal at 1, 2 and 3 threads.
TEST(OrientationBins, TheFieldIsTheSameAtAnyThreadCount) {
  cv::Mat grey(120, 150, CV_32F);
  cv::RNG rng(5);
  rng.fill(grey, cv::RNG::UNIFORM, 0.0, 1.0);
  cv::Mat mask = cv::Mat::zeros(grey.size(), CV_8U);
  cv::circle(mask, {75, 60}, 50, 255, -1);
  for (int n : {10, 36}) {
    OrientationOptions o;
    o.num_orientations = n;
    std::vector<OrientationField> f;
    for (int threads : {1, 2, 3}) {
      SetThreadCount(threads);
      f.push_back(ComputeOrientationField(grey, mask, o));
    }
    SetThreadCount(0);
    for (size_t k = 1; k < f.size(); ++k) {
      for (auto [a, b] : {std::pair{&f[0].orientation, &f[k].orientation},
                          std::pair{&f[0].confidence, &f[k].confidence},
                          std::pair{&f[0].response, &f[k].response}}) {
        ASSERT_EQ(a->total(), b->total());
        EXPECT_EQ(std::memcmp(a->data, b->data, a->total() * a->elemSize()), 0) << "n " << n;
      }
    }
  }
}

}  // namespace
}  // namespace hairlab
