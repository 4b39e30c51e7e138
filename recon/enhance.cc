#include "recon/enhance.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/parallel.h"
#include "recon/mask_box.h"
#include "recon/orientation.h"

namespace hairlab {
namespace {

constexpr double kPi = 3.14159265358979323846;

cv::Mat GaussianSmooth(const cv::Mat& src, double sigma) {
  if (sigma <= 0) return src.clone();
  cv::Mat dst;
  const int half = std::max(1, static_cast<int>(std::ceil(3 * sigma)));
  cv::GaussianBlur(src, dst, cv::Size(2 * half + 1, 2 * half + 1), sigma, sigma,
                   cv::BORDER_REFLECT);
  return dst;
}

// Mean and std of `im` over nonzero `mask` pixels.
void MaskedMeanStd(const cv::Mat& im, const cv::Mat& mask, double* mean, double* stddev) {
  cv::Scalar m, s;
  cv::meanStdDev(im, m, s, mask);
  *mean = m[0];
  *stddev = s[0];
}

// Kovesi's ridgeorient: ridge direction (radians [0, pi), image coordinates)
// and reliability from the smoothed structure tensor.
void RidgeOrient(const cv::Mat& im, const EnhanceOptions& o, cv::Mat* orient, cv::Mat* reliability) {
  cv::Mat g = GaussianSmooth(im, o.gradient_sigma_px);
  cv::Mat gx, gy;
  cv::Sobel(g, gx, CV_32F, 1, 0, 1, 0.5);  // central differences, MATLAB's gradient()
  cv::Sobel(g, gy, CV_32F, 0, 1, 1, 0.5);
  cv::Mat gxx = GaussianSmooth(gx.mul(gx), o.block_sigma_px);
  cv::Mat gyy = GaussianSmooth(gy.mul(gy), o.block_sigma_px);
  cv::Mat gxy = GaussianSmooth(gx.mul(gy), o.block_sigma_px) * 2.0;
  cv::Mat diff = gxx - gyy;
  cv::Mat denom;
  cv::sqrt(gxy.mul(gxy) + diff.mul(diff), denom);
  denom += 1e-12;
  cv::Mat sin2 = gxy / denom, cos2 = diff / denom;
  if (o.orient_smooth_sigma_px > 0) {
    sin2 = GaussianSmooth(sin2, o.orient_smooth_sigma_px);
    cos2 = GaussianSmooth(cos2, o.orient_smooth_sigma_px);
  }
  orient->create(im.size(), CV_32F);
  reliability->create(im.size(), CV_32F);
  for (int y = 0; y < im.rows; ++y) {
    for (int x = 0; x < im.cols; ++x) {
      const float s2 = sin2.at<float>(y, x), c2 = cos2.at<float>(y, x);
      // Gradient direction is atan2/2; the ridge runs at right angles to it.
      double t = kPi / 2 + 0.5 * std::atan2(s2, c2);
      if (t >= kPi) t -= kPi;
      if (t < 0) t += kPi;
      orient->at<float>(y, x) = static_cast<float>(t);
      const double n = std::sqrt(double(s2) * s2 + double(c2) * c2) + 1e-12;
      const double xx = gxx.at<float>(y, x), yy = gyy.at<float>(y, x), xy = gxy.at<float>(y, x);
      const double imin = (yy + xx) / 2 - (xx - yy) * (c2 / n) / 2 - xy * (s2 / n) / 2;
      const double imax = yy + xx - imin;
      double r = 1 - imin / (imax + 1e-3);
      if (denom.at<float>(y, x) <= 1e-3) r = 0;
      reliability->at<float>(y, x) = static_cast<float>(std::clamp(r, 0.0, 1.0));
    }
  }
}

float Bilinear(const cv::Mat& im, double x, double y) {
  x = std::clamp(x, 0.0, im.cols - 1.001);
  y = std::clamp(y, 0.0, im.rows - 1.001);
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const double fx = x - x0, fy = y - y0;
  const float* r0 = im.ptr<float>(y0);
  const float* r1 = im.ptr<float>(y0 + 1);
  return static_cast<float>((1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) +
                            fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]));
}

// Kovesi's freqest on the block of side `size` centred at (cx, cy): the ridge
// wavelength (px) or 0. Instead of imrotate + crop, the rotated square of side
// size/sqrt(2) is sampled directly; peaks are refined to sub-pixel by a parabola.
double BlockWavelength(const cv::Mat& im, double cx, double cy, double ridge_dir, int size,
                       const EnhanceOptions& o, double min_wl, double max_wl) {
  const int crop = static_cast<int>(size / std::sqrt(2.0));
  if (crop < 4) return 0;
  const double ux = std::cos(ridge_dir), uy = std::sin(ridge_dir);  // along ridges
  const double nx = -uy, ny = ux;                                    // across
  std::vector<double> proj(crop, 0.0);
  for (int t = 0; t < crop; ++t) {
    const double a = t - (crop - 1) / 2.0;
    double s = 0;
    for (int k = 0; k < crop; ++k) {
      const double b = k - (crop - 1) / 2.0;
      s += Bilinear(im, cx + a * nx + b * ux, cy + a * ny + b * uy);
    }
    proj[t] = s;
  }
  double mean = 0;
  for (double v : proj) mean += v;
  mean /= crop;
  const int half = o.freq_window_px / 2;
  std::vector<double> peaks;
  for (int t = 0; t < crop; ++t) {
    double mx = proj[t];
    for (int k = std::max(0, t - half); k <= std::min(crop - 1, t + half); ++k)
      mx = std::max(mx, proj[k]);
    if (proj[t] == mx && proj[t] > mean) {
      double p = t;
      if (t > 0 && t < crop - 1) {
        const double d = proj[t - 1] - 2 * proj[t] + proj[t + 1];
        if (d < 0) p += std::clamp(0.5 * (proj[t - 1] - proj[t + 1]) / d, -0.5, 0.5);
      }
      // A plateau gives equal neighbours: keep its first sample only.
      if (!peaks.empty() && p - peaks.back() < 1.0) continue;
      peaks.push_back(p);
    }
  }
  if (peaks.size() < 2) return 0;
  const double wl = (peaks.back() - peaks.front()) / (peaks.size() - 1);
  if (wl < min_wl || wl > max_wl) return 0;
  return wl;
}

// Even Gabor of Kovesi's ridgefilter for ridge direction `theta`.
cv::Mat RidgeKernel(double freq, double theta, const EnhanceOptions& o, int* half_out) {
  const double sx = o.kx / freq, sy = o.ky / freq;
  const int half = std::max(1, static_cast<int>(std::round(3 * std::max(sx, sy))));
  *half_out = half;
  cv::Mat k(2 * half + 1, 2 * half + 1, CV_32F);
  const double ux = std::cos(theta), uy = std::sin(theta);
  double sum = 0;
  for (int y = -half; y <= half; ++y) {
    for (int x = -half; x <= half; ++x) {
      const double along = x * ux + y * uy, across = -x * uy + y * ux;
      const double v = std::exp(-0.5 * (across * across / (sx * sx) + along * along / (sy * sy))) *
                       std::cos(2 * kPi * freq * across);
      k.at<float>(y + half, x + half) = static_cast<float>(v);
      sum += v;
    }
  }
  (void)sum;
  return k;
}

}  // namespace

void EnhanceOptions::Check() const {
  CheckRange("segment_block_px", segment_block_px, 2, 256);
  CheckRange("segment_threshold", segment_threshold, 0.0, 10.0);
  CheckRange("gradient_sigma_px", gradient_sigma_px, 0.0, 20.0);
  CheckRange("block_sigma_px", block_sigma_px, 0.5, 50.0);
  CheckRange("orient_smooth_sigma_px", orient_smooth_sigma_px, 0.0, 50.0);
  CheckRange("min_reliability", min_reliability, 0.0, 1.0);
  if (orientation_source != "gradient" && orientation_source != "gabor")
    Fail("orientation_source must be \"gradient\" or \"gabor\", got \"", orientation_source, "\"");
  CheckRange("freq_block_px", freq_block_px, 8, 512);
  CheckRange("freq_window_px", freq_window_px, 1, 63);
  CheckRange("min_wavelength_px", min_wavelength_px, 1.0, 200.0);
  CheckRange("max_wavelength_px", max_wavelength_px, min_wavelength_px, 400.0);
  CheckRange("fallback_wavelength_px", fallback_wavelength_px, 1.0, 400.0);
  CheckRange("kx", kx, 0.1, 4.0);
  CheckRange("ky", ky, 0.1, 4.0);
  CheckRange("angle_step_deg", angle_step_deg, 0.1, 45.0);
  CheckRange("scale", scale, 0.1, 1.0);
}

double MedianRidgeWavelength(const cv::Mat& im, const cv::Mat& orient, const cv::Mat& mask,
                             const EnhanceOptions& o, int* blocks_out) {
  const int b = o.freq_block_px;
  std::vector<cv::Point> cells;
  for (int y0 = 0; y0 + b <= im.rows; y0 += b)
    for (int x0 = 0; x0 + b <= im.cols; x0 += b) cells.push_back({x0, y0});
  std::vector<double> wl(cells.size(), 0.0);
  ParallelFor(0, static_cast<int64_t>(cells.size()), [&](int64_t i) {
    const cv::Rect r(cells[i].x, cells[i].y, b, b);
    if (!mask.empty() && cv::countNonZero(mask(r)) < b * b / 2) return;
    // Block orientation: doubled-angle mean (Kovesi's freqest).
    double c = 0, s = 0;
    for (int y = r.y; y < r.y + b; ++y)
      for (int x = r.x; x < r.x + b; ++x) {
        const float t = orient.at<float>(y, x);
        c += std::cos(2 * t);
        s += std::sin(2 * t);
      }
    const double dir = 0.5 * std::atan2(s, c);
    wl[i] = BlockWavelength(im, r.x + (b - 1) / 2.0, r.y + (b - 1) / 2.0, dir, b, o,
                            o.min_wavelength_px, o.max_wavelength_px);
  });
  std::vector<double> good;
  for (double w : wl)
    if (w > 0) good.push_back(1.0 / w);
  if (blocks_out) *blocks_out = static_cast<int>(good.size());
  if (good.empty()) return 0;
  std::nth_element(good.begin(), good.begin() + good.size() / 2, good.end());
  return 1.0 / good[good.size() / 2];  // 1 / median frequency
}

EnhanceResult EnhanceRidges(const EnhanceInputs& inputs, const EnhanceOptions& o_in,
                            EnhanceSummary* summary) {
  o_in.Check();
  const cv::Mat& grey_in = inputs.grey;
  const cv::Mat& mask_in = inputs.mask;
  const cv::Mat& gabor_orientation = inputs.gabor_orientation;
  EnhanceSummary local;
  EnhanceSummary* sum = summary ? summary : &local;
  sum->enabled = o_in.enabled;
  StageTimer timer(sum);
  HAIRLAB_CHECK(!grey_in.empty(), "enhance: empty image");
  cv::Mat grey_full = grey_in.type() == CV_32FC1 ? grey_in : GreyFloat(grey_in);
  cv::Mat mask_full = mask_in.empty() ? cv::Mat(grey_full.size(), CV_8U, cv::Scalar(255)) : mask_in;
  HAIRLAB_CHECK(mask_full.type() == CV_8UC1 && mask_full.size() == grey_full.size(),
                "enhance: mask must be CV_8UC1 of the image size");
  const cv::Size full_size = grey_full.size();
  EnhanceResult res;
  res.filtered = cv::Mat::zeros(full_size, CV_32F);
  res.binary = cv::Mat::zeros(full_size, CV_8U);
  res.region = cv::Mat::zeros(full_size, CV_8U);
  res.orientation = cv::Mat::zeros(full_size, CV_32F);
  res.reliability = cv::Mat::zeros(full_size, CV_32F);

  EnhanceOptions o = o_in;
  const double scale = o.scale;
  // Work on the mask's bounding box with a margin of real data.
  const int margin = static_cast<int>(std::ceil(3 * std::max(o.block_sigma_px, o.max_wavelength_px)));
  const cv::Rect box = PaddedMaskBox(mask_full, margin);
  if (box.empty()) {
    sum->region_pixels = 0;
    return res;
  }

  if (!o.enabled) {
    // Ablation: bright-above-local-mean inside the mask.
    cv::Mat g = grey_full(box), m;
    cv::blur(g, m, cv::Size(9, 9));
    cv::Mat bin = (g > m) & mask_full(box);
    bin.copyTo(res.binary(box));
    mask_full(box).copyTo(res.region(box));
    cv::Mat(g - m).copyTo(res.filtered(box), mask_full(box));
    sum->region_pixels = cv::countNonZero(res.region);
    return res;
  }

  cv::Mat grey, mask, gabor;
  if (scale < 1.0) {
    cv::resize(grey_full(box), grey, cv::Size(), scale, scale, cv::INTER_AREA);
    cv::resize(mask_full(box), mask, grey.size(), 0, 0, cv::INTER_NEAREST);
    if (!gabor_orientation.empty())
      cv::resize(gabor_orientation(box), gabor, grey.size(), 0, 0, cv::INTER_NEAREST);
    o.segment_block_px = std::max(2, static_cast<int>(std::round(o.segment_block_px * scale)));
    o.gradient_sigma_px *= scale;
    o.block_sigma_px *= scale;
    o.orient_smooth_sigma_px *= scale;
    o.freq_block_px = std::max(8, static_cast<int>(std::round(o.freq_block_px * scale)));
    o.freq_window_px = std::max(1, static_cast<int>(std::round(o.freq_window_px * scale)) | 1);
    o.min_wavelength_px *= scale;
    o.max_wavelength_px *= scale;
    o.fallback_wavelength_px *= scale;
  } else {
    grey = grey_full(box).clone();
    mask = mask_full(box).clone();
    if (!gabor_orientation.empty()) gabor = gabor_orientation(box);
  }
  mask = mask > 0;

  // 1. ridgesegment: normalise over the hair, block std, renormalise.
  double mean, stddev;
  MaskedMeanStd(grey, mask, &mean, &stddev);
  cv::Mat im = (grey - mean) / std::max(stddev, 1e-9);
  cv::Mat region = cv::Mat::zeros(im.size(), CV_8U);
  const int sb = o.segment_block_px;
  for (int y0 = 0; y0 < im.rows; y0 += sb) {
    for (int x0 = 0; x0 < im.cols; x0 += sb) {
      const cv::Rect r = cv::Rect(x0, y0, sb, sb) & cv::Rect(0, 0, im.cols, im.rows);
      cv::Scalar m, s;
      cv::meanStdDev(im(r), m, s);
      if (s[0] > o.segment_threshold) region(r).setTo(255);
    }
  }
  region &= mask;
  if (cv::countNonZero(region) < 16) region = mask.clone();
  MaskedMeanStd(im, region, &mean, &stddev);
  im = (im - mean) / std::max(stddev, 1e-9);

  // 2. ridgeorient (or the Gabor field).
  cv::Mat orient, rel;
  RidgeOrient(im, o, &orient, &rel);
  if (o.orientation_source == "gabor" && !gabor.empty()) {
    for (int y = 0; y < orient.rows; ++y)
      for (int x = 0; x < orient.cols; ++x) {
        const float t = gabor.at<float>(y, x);
        if (std::isfinite(t)) orient.at<float>(y, x) = t;
      }
  }
  if (o.min_reliability > 0) region &= (rel >= o.min_reliability);

  // 3. ridgefreq: the median wavelength over the region.
  int blocks = 0;
  double wl = MedianRidgeWavelength(im, orient, region, o, &blocks);
  res.frequency_blocks = blocks;
  if (wl <= 0) wl = o.fallback_wavelength_px;
  res.median_wavelength_px = wl / scale;
  const double freq = 1.0 / wl;

  // 4. ridgefilter: per-pixel even Gabor at the pixel's quantized orientation.
  const int nangles = std::max(1, static_cast<int>(std::round(180.0 / o.angle_step_deg)));
  std::vector<cv::Mat> kernels(nangles);
  int half = 1;
  for (int a = 0; a < nangles; ++a) kernels[a] = RidgeKernel(freq, a * kPi / nangles, o, &half);
  cv::Mat padded;
  cv::copyMakeBorder(im, padded, half, half, half, half, cv::BORDER_REFLECT);
  cv::Mat filtered = cv::Mat::zeros(im.size(), CV_32F);
  const int ksize = 2 * half + 1;
  ParallelFor(0, im.rows, [&](int64_t y) {
    const uchar* pr = region.ptr<uchar>(y);
    const float* po = orient.ptr<float>(y);
    float* out = filtered.ptr<float>(y);
    for (int x = 0; x < im.cols; ++x) {
      if (!pr[x]) continue;
      int a = static_cast<int>(std::lround(po[x] / kPi * nangles)) % nangles;
      if (a < 0) a += nangles;
      const cv::Mat& k = kernels[a];
      float acc = 0;
      for (int dy = 0; dy < ksize; ++dy) {
        const float* src = padded.ptr<float>(y + dy) + x;
        const float* kr = k.ptr<float>(dy);
        for (int dx = 0; dx < ksize; ++dx) acc += src[dx] * kr[dx];
      }
      out[x] = acc;
    }
  });

  // 5. binarise, back to full size.
  cv::Mat filtered_box, region_box, orient_box, rel_box;
  if (scale < 1.0) {
    cv::resize(filtered, filtered_box, box.size(), 0, 0, cv::INTER_LINEAR);
    cv::resize(region, region_box, box.size(), 0, 0, cv::INTER_NEAREST);
    cv::resize(orient, orient_box, box.size(), 0, 0, cv::INTER_NEAREST);
    cv::resize(rel, rel_box, box.size(), 0, 0, cv::INTER_LINEAR);
    region_box &= mask_full(box);
  } else {
    filtered_box = filtered;
    region_box = region;
    orient_box = orient;
    rel_box = rel;
  }
  filtered_box.copyTo(res.filtered(box), region_box);
  region_box.copyTo(res.region(box));
  orient_box.copyTo(res.orientation(box));
  rel_box.copyTo(res.reliability(box));
  cv::Mat bin = (filtered_box > 0) & region_box;
  bin.copyTo(res.binary(box));
  sum->region_pixels = cv::countNonZero(res.region);
  sum->ridge_pixels = cv::countNonZero(res.binary);
  sum->wavelength_px = res.median_wavelength_px;
  sum->frequency_blocks = blocks;
  return res;
}

}  // namespace hairlab
