#include "recon/hair_mask.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "core/error.h"
#include "core/log.h"
#include "core/math.h"
#include "core/parallel.h"
#include "recon/mask_box.h"

namespace hairlab {
namespace {

cv::Mat Disc(int r) {
  return cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * r + 1, 2 * r + 1});
}

// 255 where the label of `labels` (CV_32S) is kept.
cv::Mat KeptLabels(const cv::Mat& labels, const std::vector<uchar>& keep) {
  cv::Mat out = cv::Mat::zeros(labels.size(), CV_8U);
  for (int y = 0; y < labels.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    uchar* o = out.ptr<uchar>(y);
    for (int x = 0; x < labels.cols; ++x) o[x] = keep[l[x]] ? 255 : 0;
  }
  return out;
}

// Keeps components at least `share` of the largest one's area.
cv::Mat KeepLargeComponents(const cv::Mat& bin, double share) {
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(bin, labels, stats, centroids, 8, CV_32S);
  int largest = 0;
  for (int i = 1; i < n; ++i) largest = std::max(largest, stats.at<int>(i, cv::CC_STAT_AREA));
  std::vector<uchar> keep(n, 0);
  for (int i = 1; i < n; ++i)
    keep[i] = stats.at<int>(i, cv::CC_STAT_AREA) >= share * largest && largest > 0;
  return KeptLabels(labels, keep);
}

// Keeps the components (8-connected) of `bin` that share a pixel with `seed`.
cv::Mat KeepTouching(const cv::Mat& bin, const cv::Mat& seed) {
  cv::Mat labels;
  const int n = cv::connectedComponents(bin, labels, 8, CV_32S);
  std::vector<uchar> keep(n, 0);
  for (int y = 0; y < bin.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    const uchar* s = seed.ptr<uchar>(y);
    for (int x = 0; x < bin.cols; ++x)
      if (s[x] && l[x] > 0) keep[l[x]] = 1;
  }
  return KeptLabels(labels, keep);
}

// Fills holes: background regions not connected to the image border.
cv::Mat FillHoles(const cv::Mat& bin) {
  cv::Mat inv = bin == 0;
  cv::Mat padded;
  cv::copyMakeBorder(inv, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, 255);
  cv::floodFill(padded, cv::Point(0, 0), 0);
  return bin | padded(cv::Rect(1, 1, bin.cols, bin.rows));
}

}  // namespace

std::vector<Eigen::Vector3f> CachedPixelRays(const CameraModel& c) {
  static std::mutex mutex;
  static std::vector<std::pair<CameraModel, std::shared_ptr<const std::vector<Eigen::Vector3f>>>> cache;
  auto same = [](const CameraModel& a, const CameraModel& b) {
    return a.width == b.width && a.height == b.height && a.fx == b.fx && a.fy == b.fy &&
           a.cx == b.cx && a.cy == b.cy && a.distortion.k1 == b.distortion.k1 &&
           a.distortion.k2 == b.distortion.k2 && a.distortion.p1 == b.distortion.p1 &&
           a.distortion.p2 == b.distortion.p2 && a.distortion.k3 == b.distortion.k3;
  };
  {
    std::lock_guard<std::mutex> lock(mutex);
    for (const auto& [cam, rays] : cache)
      if (same(cam, c)) return *rays;
  }
  auto rays = std::make_shared<const std::vector<Eigen::Vector3f>>(c.PixelRays());
  std::lock_guard<std::mutex> lock(mutex);
  if (cache.size() > 8) cache.erase(cache.begin());
  cache.emplace_back(c, rays);
  return *rays;
}

namespace {

// Flips connected components (8-connected) of `value` smaller than `min_px`.
void RemoveSmallBlobs(cv::Mat* bin, int min_px, bool value) {
  cv::Mat sel = value ? (*bin > 0) : (*bin == 0);
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(sel, labels, stats, centroids, 8, CV_32S);
  std::vector<uchar> flip(n, 0);
  for (int i = 1; i < n; ++i) flip[i] = stats.at<int>(i, cv::CC_STAT_AREA) < min_px;
  for (int y = 0; y < bin->rows; ++y) {
    const int* l = labels.ptr<int>(y);
    uchar* b = bin->ptr<uchar>(y);
    for (int x = 0; x < bin->cols; ++x)
      if (flip[l[x]]) b[x] = value ? 0 : 255;
  }
}

// BGR colour of each pixel as a bin of a dims[0] x dims[1] x dims[2] grid
// (chromaticity bins were worse: MaskOptions::refine).
cv::Mat ColorBins(const cv::Mat& color, const int dims[3]) {
  cv::Mat idx(color.size(), CV_32S);
  for (int y = 0; y < color.rows; ++y) {
    const cv::Vec3b* c = color.ptr<cv::Vec3b>(y);
    int* o = idx.ptr<int>(y);
    for (int x = 0; x < color.cols; ++x)
      o[x] = ((c[x][0] * dims[0] / 256) * dims[1] + c[x][1] * dims[1] / 256) * dims[2] +
             c[x][2] * dims[2] / 256;
  }
  return idx;
}

// Normalised histogram of the bins `idx` under `sel`, smoothed by a Gaussian
// of `sigma` bins along each axis of the dims grid.
std::vector<float> BinHistogram(const cv::Mat& idx, const cv::Mat& sel, const int dims[3],
                                double sigma) {
  std::vector<float> h(static_cast<size_t>(dims[0]) * dims[1] * dims[2], 0.f);
  for (int y = 0; y < idx.rows; ++y) {
    const int* i = idx.ptr<int>(y);
    const uchar* s = sel.ptr<uchar>(y);
    for (int x = 0; x < idx.cols; ++x)
      if (s[x]) h[i[x]] += 1.f;
  }
  if (sigma > 0) {
    const int rad = std::max(1, static_cast<int>(std::ceil(2.5 * sigma)));
    std::vector<float> k(2 * rad + 1);
    for (int i = -rad; i <= rad; ++i)
      k[i + rad] = static_cast<float>(std::exp(-0.5 * i * i / (sigma * sigma)));
    const ptrdiff_t strides[3] = {static_cast<ptrdiff_t>(dims[1]) * dims[2], dims[2], 1};
    std::vector<float> tmp(h.size());
    for (int axis = 0; axis < 3; ++axis) {
      for (int a = 0; a < dims[0]; ++a)
        for (int b = 0; b < dims[1]; ++b)
          for (int c = 0; c < dims[2]; ++c) {
            const int at3[3] = {a, b, c};
            const ptrdiff_t at = a * strides[0] + b * strides[1] + c * strides[2];
            float acc = 0;
            for (int i = -rad; i <= rad; ++i) {
              const int q = at3[axis] + i;
              if (q >= 0 && q < dims[axis]) acc += k[i + rad] * h[at + i * strides[axis]];
            }
            tmp[at] = acc;
          }
      h.swap(tmp);
    }
  }
  double sum = 0;
  for (float v : h) sum += v;
  if (sum > 0)
    for (float& v : h) v = static_cast<float>(v / sum);
  return h;
}

// Step 2d: full-resolution colour refinement of `mask` (see MaskOptions::refine).
// `color_ir` (CV_32FC1 range-corrected IR in color pixels, 0 = none; may be
// empty) gives the gap sample (MaskOptions::refine_ir_ratio).
// The upper median of `values`' positive pixels under `where` (CV_8UC1), or 0 when
// there are fewer than `min_count` of them.
float ValidMedian(const cv::Mat& values, const cv::Mat& where, size_t min_count = 1) {
  std::vector<float> v;
  for (int y = 0; y < values.rows; ++y) {
    const float* a = values.ptr<float>(y);
    const uchar* w = where.ptr<uchar>(y);
    for (int x = 0; x < values.cols; ++x)
      if (w[x] && a[x] > 0) v.push_back(a[x]);
  }
  if (v.size() < std::max<size_t>(1, min_count)) return 0.f;
  return MedianHigh(std::move(v));
}

// `ir_reference` (CV_8UC1 colour size; may be empty) is a second place, within
// the mask, to take the hair's IR level from; with fewer than
// kMinIrReferencePx valid pixels there it is not used.
constexpr size_t kMinIrReferencePx = 200;
void RefineMask(const cv::Mat& color, const cv::Mat& color_ir, const MaskOptions& o,
                cv::Mat* mask, const cv::Mat& ir_reference = cv::Mat()) {
  const cv::Rect roi = PaddedMaskBox(*mask, o.refine_band_px + o.refine_ring_px + 2);
  if (roi.empty()) return;
  const cv::Mat m = (*mask)(roi), c = color(roi);
  cv::Mat din, dout;
  cv::distanceTransform(m, din, cv::DIST_L2, 3);
  cv::distanceTransform(m == 0, dout, cv::DIST_L2, 3);
  cv::Mat sure_hair = din > o.refine_inset_px;
  const cv::Mat sure_bg = (dout > o.refine_band_px) & (dout <= o.refine_band_px + o.refine_ring_px);
  // The gap sample: pixels of the mask and its band whose registered IR is far
  // brighter than the hair's IR level (skin, scalp or wall seen between wisps,
  // skin at the rim; see refine_ir_ratio). `bright` are the same pixels,
  // penalised whatever the sample's size.
  cv::Mat gap, bright;
  if (o.refine_ir_ratio > 0 && !color_ir.empty()) {
    const cv::Mat ir = color_ir(roi);
    // The hair's IR level: the mask's median, or the reference's where that
    // is lower (a face filling the mask raises the mask's; scalp seen through
    // a thin crown raises the reference's).
    float level = ValidMedian(ir, m);
    if (!ir_reference.empty()) {
      const float r = ValidMedian(ir, m & ir_reference(roi), kMinIrReferencePx);
      if (r > 0 && (level <= 0 || r < level)) level = r;
    }
    if (level > 0) {
      gap = (ir > o.refine_ir_ratio * level) & (dout <= o.refine_band_px);
      bright = gap.clone();
      if (cv::countNonZero(gap) < o.refine_ir_min_px) {
        gap.release();
      } else {
        sure_hair &= ~gap;
      }
    }
  }
  if (cv::countNonZero(sure_hair) < 100 || cv::countNonZero(sure_bg) < 100) return;
  const int dims[3] = {o.refine_bins, o.refine_bins, o.refine_bins};
  const cv::Mat bins = ColorBins(c, dims);
  const std::vector<float> hh = BinHistogram(bins, sure_hair, dims, o.refine_bin_sigma);
  std::vector<float> hb = BinHistogram(bins, sure_bg, dims, o.refine_bin_sigma);
  if (!gap.empty() && o.refine_ir_weight > 0) {
    // What is left of the gap sample once hair-like colours are taken out: the
    // IR pixel is coarse and beside the color camera, so a share of the
    // sample is strands next to or in front of the gap.
    std::vector<float> hg = BinHistogram(bins, gap, dims, o.refine_bin_sigma);
    const float a = static_cast<float>(o.refine_ir_hair_share);
    double sum = 0;
    for (size_t i = 0; i < hg.size(); ++i) sum += hg[i] = std::max(0.f, hg[i] - a * hh[i]);
    if (sum > 0) {
      const float w = static_cast<float>(o.refine_ir_weight);
      for (size_t i = 0; i < hb.size(); ++i) hb[i] += w * static_cast<float>(hg[i] / sum);
    }
  }
  const float eps = 1e-6f;
  std::vector<float> llr(hh.size());
  for (size_t i = 0; i < hh.size(); ++i) llr[i] = std::log((hh[i] + eps) / (hb[i] + eps));
  // Coherence of the structure tensor at a few fibres' scale, in [0, 1].
  constexpr int kCohBins = 32;
  cv::Mat coh;
  std::vector<float> coh_llr(kCohBins, 0.f);
  if (o.refine_texture_weight > 0) {
    cv::Mat grey, gx, gy, jxx, jyy, jxy;
    cv::cvtColor(c, grey, cv::COLOR_BGR2GRAY);
    grey.convertTo(grey, CV_32F, 1.0 / 255);
    cv::Sobel(grey, gx, CV_32F, 1, 0, 3, 0.125);
    cv::Sobel(grey, gy, CV_32F, 0, 1, 3, 0.125);
    const double sg = o.refine_texture_sigma_px;
    cv::GaussianBlur(gx.mul(gx), jxx, cv::Size(), sg);
    cv::GaussianBlur(gy.mul(gy), jyy, cv::Size(), sg);
    cv::GaussianBlur(gx.mul(gy), jxy, cv::Size(), sg);
    cv::Mat diff = jxx - jyy;
    cv::sqrt(diff.mul(diff) + 4 * jxy.mul(jxy), coh);
    coh = coh / (jxx + jyy + 1e-9f);
    std::vector<double> ch(kCohBins, 1.0), cb(kCohBins, 1.0);  // +1: no empty bin
    double nh = kCohBins, nb = kCohBins;
    for (int y = 0; y < roi.height; ++y) {
      const float* cp = coh.ptr<float>(y);
      const uchar* sh = sure_hair.ptr<uchar>(y);
      const uchar* sb = sure_bg.ptr<uchar>(y);
      for (int x = 0; x < roi.width; ++x) {
        const int b = std::clamp(static_cast<int>(cp[x] * kCohBins), 0, kCohBins - 1);
        if (sh[x]) ch[b] += 1, nh += 1;
        if (sb[x]) cb[b] += 1, nb += 1;
      }
    }
    for (int b = 0; b < kCohBins; ++b)
      coh_llr[b] =
          static_cast<float>(o.refine_texture_weight * std::log((ch[b] / nh) / (cb[b] / nb)));
  }
  cv::Mat score(roi.size(), CV_32F);
  const float prior = static_cast<float>(o.refine_prior),
              prior_px = static_cast<float>(o.refine_prior_px);
  const float bias = static_cast<float>(o.refine_bias);
  const float ir_penalty = static_cast<float>(o.refine_ir_penalty);
  for (int y = 0; y < roi.height; ++y) {
    const int* bp = bins.ptr<int>(y);
    const float* di = din.ptr<float>(y);
    const float* dd = dout.ptr<float>(y);
    float* s = score.ptr<float>(y);
    for (int x = 0; x < roi.width; ++x) {
      const int bin = bp[x];
      const float sd = di[x] > 0 ? di[x] : -dd[x];
      s[x] = llr[bin] + prior * std::clamp(sd / prior_px, -1.f, 1.f) - bias;
      if (!coh.empty())
        s[x] +=
            coh_llr[std::clamp(static_cast<int>(coh.at<float>(y, x) * kCohBins), 0, kCohBins - 1)];
      if (!bright.empty() && bright.at<uchar>(y, x)) s[x] -= ir_penalty;
    }
  }
  if (o.refine_smooth_px > 0) cv::GaussianBlur(score, score, cv::Size(), o.refine_smooth_px);
  cv::Mat refined = (score > 0) & (dout <= o.refine_band_px);
  if (o.refine_min_blob_px > 0) {
    RemoveSmallBlobs(&refined, o.refine_min_blob_px, true);
    RemoveSmallBlobs(&refined, o.refine_min_blob_px, false);
  }
  refined.copyTo((*mask)(roi));
}

}  // namespace

void MaskOptions::Check() const {
  CheckRange("min_depth_m", min_depth_m, 0.0, 20.0);
  CheckRange("max_depth_m", max_depth_m, min_depth_m, 50.0);
  CheckRange("near_percentile", near_percentile, 0.0, 50.0);
  CheckRange("subject_depth_m", subject_depth_m, 0.01, 10.0);
  CheckRange("head_front_margin_m", head_front_margin_m, 0.0, 2.0);
  CheckRange("splat_radius_px", splat_radius_px, 0, 20);
  CheckRange("foreground_close_px", foreground_close_px, 0, 200);
  CheckRange("texture_wavelength_px", texture_wavelength_px, 2.0, 50.0);
  CheckRange("texture_threshold", texture_threshold, 0.0, 10.0);
  if (refine_ir_reference != "head" && refine_ir_reference != "mask")
    Fail("refine_ir_reference must be \"head\" or \"mask\", got \"", refine_ir_reference, "\"");
  if (texture_reference != "head" && texture_reference != "foreground")
    Fail("texture_reference must be \"head\" or \"foreground\", got \"", texture_reference, "\"");
  CheckRange("grabcut_scale", grabcut_scale, 0.0, 1.0);
  CheckRange("grabcut_iterations", grabcut_iterations, 1, 20);
  CheckRange("grabcut_min_seed_share", grabcut_min_seed_share, 0.0, 1.0);
  CheckRange("min_component_share", min_component_share, 0.0, 1.0);
  CheckRange("clean_radius_px", clean_radius_px, 0, 50);
  CheckRange("refine_band_px", refine_band_px, 0, 200);
  CheckRange("refine_collapsed_band_px", refine_collapsed_band_px, 0, 1000);
  CheckRange("refine_inset_px", refine_inset_px, 0, 200);
  CheckRange("refine_ring_px", refine_ring_px, 1, 400);
  CheckRange("refine_prior", refine_prior, 0.0, 100.0);
  CheckRange("refine_prior_px", refine_prior_px, 0.5, 200.0);
  CheckRange("refine_bias", refine_bias, -50.0, 50.0);
  HAIRLAB_CHECK(refine_bins == 8 || refine_bins == 16 || refine_bins == 32 || refine_bins == 64,
                "mask.refine_bins: expected 8, 16, 32 or 64, got ", refine_bins);
  CheckRange("refine_bin_sigma", refine_bin_sigma, 0.0, 10.0);
  CheckRange("refine_smooth_px", refine_smooth_px, 0.0, 20.0);
  CheckRange("refine_min_blob_px", refine_min_blob_px, 0, 100000);
  CheckRange("refine_texture_weight", refine_texture_weight, 0.0, 10.0);
  CheckRange("refine_texture_sigma_px", refine_texture_sigma_px, 0.5, 20.0);
  CheckRange("refine_ir_ratio", refine_ir_ratio, 0.0, 1000.0);
  CheckRange("refine_ir_weight", refine_ir_weight, 0.0, 10.0);
  CheckRange("refine_ir_hair_share", refine_ir_hair_share, 0.0, 10.0);
  CheckRange("refine_ir_penalty", refine_ir_penalty, 0.0, 100.0);
  CheckRange("refine_ir_min_px", refine_ir_min_px, 0, 10000000);
}

void RefineHairMask(const cv::Mat& color, const MaskOptions& options, cv::Mat* mask,
                    const cv::Mat& color_ir, const cv::Mat& ir_reference) {
  options.Check();
  HAIRLAB_CHECK(color.type() == CV_8UC3, "mask refinement: color must be CV_8UC3");
  HAIRLAB_CHECK(mask != nullptr && mask->type() == CV_8UC1 && mask->size() == color.size(),
                "mask refinement: mask must be CV_8UC1 of the color image's size");
  *mask = *mask > 127;
  HAIRLAB_CHECK(
      color_ir.empty() || (color_ir.type() == CV_32FC1 && color_ir.size() == color.size()),
      "mask refinement: color_ir must be CV_32FC1 of the color image's size");
  HAIRLAB_CHECK(
      ir_reference.empty() || (ir_reference.type() == CV_8UC1 && ir_reference.size() == color.size()),
      "mask refinement: ir_reference must be CV_8UC1 of the color image's size");
  RefineMask(color, color_ir, options, mask, ir_reference);
}

cv::Mat DepthForegroundInColor(const Sensor& sensor, const cv::Mat& depth_mm,
                               const MaskOptions& o, cv::Mat* color_depth, const cv::Mat& ir,
                               cv::Mat* color_ir, double near_m) {
  const CameraModel& dc = sensor.depth_camera;
  const CameraModel& cc = sensor.color_camera;
  HAIRLAB_CHECK(depth_mm.type() == CV_16UC1 && depth_mm.cols == dc.width && depth_mm.rows == dc.height,
                "mask: sensor '", sensor.name, "': depth must be CV_16UC1 ", dc.width, "x", dc.height);
  // Corrected depths (metres) of valid pixels in range.
  cv::Mat z(depth_mm.size(), CV_32F, cv::Scalar(0.f));
  std::vector<float> valid;
  for (int y = 0; y < depth_mm.rows; ++y)
    for (int x = 0; x < depth_mm.cols; ++x) {
      const uint16_t d = depth_mm.at<uint16_t>(y, x);
      if (d == 0) continue;
      const float m = static_cast<float>((d + sensor.depth_offset_mm) * 1e-3);
      if (m < o.min_depth_m || m > o.max_depth_m) continue;
      z.at<float>(y, x) = m;
      valid.push_back(m);
    }
  const bool want_ir = color_ir != nullptr && !ir.empty();
  if (want_ir)
    HAIRLAB_CHECK(ir.type() == CV_16UC1 && ir.size() == depth_mm.size(), "mask: sensor '",
                  sensor.name, "': ir must be CV_16UC1 ", dc.width, "x", dc.height);
  cv::Mat fg_color = cv::Mat::zeros(cc.height, cc.width, CV_8U);
  if (color_depth) *color_depth = cv::Mat::zeros(cc.height, cc.width, CV_32F);
  if (color_ir) *color_ir = cv::Mat::zeros(cc.height, cc.width, CV_32F);
  if (valid.empty()) return fg_color;
  const size_t k = std::min(valid.size() - 1,
                            static_cast<size_t>(o.near_percentile / 100.0 * valid.size()));
  std::nth_element(valid.begin(), valid.begin() + k, valid.end());
  const float near = near_m > 0 ? static_cast<float>(near_m) : valid[k],
              far = static_cast<float>(near + o.subject_depth_m);
  // The subject's layer in the depth image, its large components, and the
  // invalid pixels it encloses or nearly encloses (dark hair drops out: the
  // Kinect v2 reports 0 on low amplitude), which take the layer's median depth.
  cv::Mat layer = (z >= near) & (z <= far);
  layer = KeepLargeComponents(layer, o.min_component_share);
  std::vector<float> lz;
  for (int y = 0; y < z.rows; ++y)
    for (int x = 0; x < z.cols; ++x)
      if (layer.at<uchar>(y, x)) lz.push_back(z.at<float>(y, x));
  if (lz.empty()) return fg_color;
  std::nth_element(lz.begin(), lz.begin() + lz.size() / 2, lz.end());
  const float median = lz[lz.size() / 2];
  const int close_depth_px = std::max(1, static_cast<int>(std::round(o.foreground_close_px / 3.0)));
  cv::Mat closed;
  cv::morphologyEx(layer, closed, cv::MORPH_CLOSE, Disc(close_depth_px));
  closed = FillHoles(closed);
  cv::Mat invalid = depth_mm == 0;
  cv::Mat holes = closed & invalid & ~layer;

  const std::vector<Eigen::Vector3f> rays = CachedPixelRays(dc);
  cv::Mat zbuf(cc.height, cc.width, CV_32F, cv::Scalar(0.f));
  cv::Mat irbuf;  // shares *color_ir's zeros
  if (want_ir) irbuf = *color_ir;
  const int r = o.splat_radius_px;
  for (int y = 0; y < z.rows; ++y) {
    for (int x = 0; x < z.cols; ++x) {
      float m;
      bool measured = false;
      if (layer.at<uchar>(y, x)) {
        m = z.at<float>(y, x);
        measured = true;
      } else if (holes.at<uchar>(y, x)) {
        m = median;
      } else {
        continue;
      }
      const Eigen::Vector3f& ray = rays[static_cast<size_t>(y) * dc.width + x];
      // Range-corrected IR of a measured pixel (rays have z = 1: range = m |ray|).
      const float refl =
          want_ir && measured ? ir.at<uint16_t>(y, x) * m * m * ray.squaredNorm() : 0.f;
      const Eigen::Vector3d p = sensor.color_from_depth * Eigen::Vector3d(ray.cast<double>() * m);
      if (p.z() <= 0) continue;
      const Eigen::Vector2d q = cc.Project(p);
      const int cx = static_cast<int>(std::lround(q.x())), cy = static_cast<int>(std::lround(q.y()));
      for (int dy = -r; dy <= r; ++dy)
        for (int dx = -r; dx <= r; ++dx) {
          const int u = cx + dx, v = cy + dy;
          if (u < 0 || v < 0 || u >= cc.width || v >= cc.height) continue;
          fg_color.at<uchar>(v, u) = 255;
          float& zb = zbuf.at<float>(v, u);
          const float pz = static_cast<float>(p.z());
          if (zb == 0.f || pz < zb) {
            zb = pz;
            if (want_ir) irbuf.at<float>(v, u) = refl;
          }
        }
    }
  }
  if (color_depth) *color_depth = zbuf;
  return fg_color;
}

cv::Mat ComputeHairMask(const Sensor& sensor, const SensorFrames& frames, const MaskOptions& o,
                        MaskSummary* summary, const HeadLocation* head) {
  o.Check();
  MaskSummary local;
  MaskSummary* sum = summary ? summary : &local;
  sum->enabled = o.enabled;
  StageTimer timer(sum);
  const CameraModel& cc = sensor.color_camera;
  HAIRLAB_CHECK(frames.color.type() == CV_8UC3 && frames.color.cols == cc.width &&
                    frames.color.rows == cc.height,
                "mask: sensor '", sensor.name, "': color must be CV_8UC3 ", cc.width, "x", cc.height);
  auto finish = [&](cv::Mat m, int source) {
    const double px = cv::countNonZero(m);
    sum->source = source;
    sum->pixels = static_cast<int64_t>(px);
    sum->share = px / (static_cast<double>(m.cols) * m.rows);
    return m;
  };
  if (!o.enabled) return finish(cv::Mat(cc.height, cc.width, CV_8U, cv::Scalar(255)), 0);
  if (o.use_capture_mask && !frames.mask.empty()) {
    HAIRLAB_CHECK(frames.mask.type() == CV_8UC1 && frames.mask.size() == frames.color.size(),
                  "mask: sensor '", sensor.name, "': mask.png must be 8-bit, the color image's size");
    return finish(frames.mask > 127, 1);
  }
  if (head != nullptr && !head->found) {
    LogWarning("mask: sensor '", sensor.name, "': ", head->reason, "; no hair in this view");
    sum->no_head = 1;
    return finish(cv::Mat::zeros(cc.height, cc.width, CV_8U), 2);
  }
  HAIRLAB_CHECK(head == nullptr || (head->region.size() == frames.color.size() &&
                                    head->disc.size() == frames.color.size()),
                "mask: sensor '", sensor.name, "': the head region must be of the color size");

  // (a) depth foreground in the color image.
  cv::Mat color_ir;
  const bool want_ir =
      o.refine && o.refine_ir_ratio > 0 && (o.refine_ir_weight > 0 || o.refine_ir_penalty > 0);
  const double head_front =
      head != nullptr ? head->centre_depth.z() - head->radius_m - o.head_front_margin_m : 0;
  const cv::Mat fg_full = DepthForegroundInColor(sensor, frames.depth_mm, o, nullptr, frames.ir,
                                                 want_ir ? &color_ir : nullptr,
                                                 std::max(0.0, head_front));
  const double s = o.grabcut_scale > 0 ? o.grabcut_scale : 0.25;
  cv::Mat fg;
  cv::resize(fg_full, fg, cv::Size(), s, s, cv::INTER_AREA);
  fg = fg > 64;
  const int close_px = std::max(1, static_cast<int>(std::round(o.foreground_close_px * s)));
  cv::morphologyEx(fg, fg, cv::MORPH_CLOSE, Disc(close_px));
  fg = FillHoles(fg);
  // The head's region and disc at the working scale: the subject outside the
  // region (shoulders, clothes, a chair) is sure background for GrabCut.
  cv::Mat region_s, disc_s;
  if (head != nullptr) {
    cv::resize(head->region, region_s, fg.size(), 0, 0, cv::INTER_AREA);
    cv::resize(head->disc, disc_s, fg.size(), 0, 0, cv::INTER_AREA);
    region_s = region_s > 127;
    disc_s = disc_s > 127;
    sum->outside_head_px = cv::countNonZero(fg & ~region_s);
    fg &= region_s;
  }
  fg = KeepLargeComponents(fg, o.min_component_share);
  if (head != nullptr) fg = KeepTouching(fg, disc_s);
  if (cv::countNonZero(fg) == 0) return finish(cv::Mat::zeros(cc.height, cc.width, CV_8U), 2);

  // (b) oriented texture at full resolution inside the foreground's box:
  // coherent gradient energy (structure tensor l1 - l2 over a window of about
  // two wavelengths) relative to the local brightness, so that dark and light
  // hair score alike; averaged down to the working scale.
  const cv::Rect box_s = PaddedMaskBox(fg, std::max(2, close_px));
  const int bx = static_cast<int>(std::floor(box_s.x / s)), by = static_cast<int>(std::floor(box_s.y / s));
  const cv::Rect box = cv::Rect(bx, by, static_cast<int>(std::ceil(box_s.width / s)),
                                static_cast<int>(std::ceil(box_s.height / s))) &
                       cv::Rect(0, 0, cc.width, cc.height);
  cv::Mat grey;
  cv::cvtColor(frames.color(box), grey, cv::COLOR_BGR2GRAY);
  grey.convertTo(grey, CV_32F, 1.0 / 255);
  cv::Mat gx, gy;
  cv::Sobel(grey, gx, CV_32F, 1, 0, 3, 0.125);
  cv::Sobel(grey, gy, CV_32F, 0, 1, 3, 0.125);
  const double win = 2 * o.texture_wavelength_px;
  cv::Mat jxx, jyy, jxy, mean;
  cv::GaussianBlur(gx.mul(gx), jxx, cv::Size(), win / 2);
  cv::GaussianBlur(gy.mul(gy), jyy, cv::Size(), win / 2);
  cv::GaussianBlur(gx.mul(gy), jxy, cv::Size(), win / 2);
  cv::GaussianBlur(grey, mean, cv::Size(), win);
  cv::Mat diff = jxx - jyy, coh;
  cv::sqrt(diff.mul(diff) + 4 * jxy.mul(jxy), coh);  // l1 - l2
  cv::sqrt(coh, coh);
  cv::Mat texture = coh / (mean + 0.05);
  cv::Mat texture_s;
  cv::resize(texture, texture_s, box_s.size(), 0, 0, cv::INTER_AREA);
  cv::Mat fg_box = fg(box_s);
  // Relative to a 90th percentile: of the head's disc (hair covers the top of
  // a head, so the disc says how textured this hair is under this light), or
  // of the whole foreground (the hair as its most textured part, which dark
  // clothes break).
  cv::Mat reference = fg_box;
  if (head != nullptr && o.texture_reference == "head") {
    const cv::Mat on_disc = fg_box & disc_s(box_s);
    if (cv::countNonZero(on_disc) >= 50) reference = on_disc;  // else too few to say
  }
  std::vector<float> tv;
  for (int y = 0; y < texture_s.rows; ++y)
    for (int x = 0; x < texture_s.cols; ++x)
      if (reference.at<uchar>(y, x)) tv.push_back(texture_s.at<float>(y, x));
  float p90 = 0;
  if (!tv.empty()) {
    std::nth_element(tv.begin(), tv.begin() + tv.size() * 9 / 10, tv.end());
    p90 = tv[tv.size() * 9 / 10];
  }
  const cv::Mat textured = (texture_s > o.texture_threshold * p90) & fg_box;

  // (c) GrabCut at the working scale: outside the foreground is background,
  // textured foreground probable hair, the rest probable background.
  cv::Mat result_s;
  bool collapsed = false;
  if (o.grabcut_scale > 0 && cv::countNonZero(textured) > 50 &&
      cv::countNonZero(fg_box & ~textured) > 50) {
    cv::Mat small;
    cv::resize(frames.color(box), small, box_s.size(), 0, 0, cv::INTER_AREA);
    cv::Mat gc(box_s.size(), CV_8U, cv::Scalar(cv::GC_BGD));
    gc.setTo(cv::GC_PR_BGD, fg_box);
    gc.setTo(cv::GC_PR_FGD, textured);
    cv::Mat bgd, fgd;
    // GrabCut seeds its colour models with cv::kmeans, which draws from the
    // calling thread's cv::theRNG(): left alone, the mask of a view depends
    // on which thread ran it and on what that thread drew before (the right
    // sensor's mask changed by 112 pixels between 1 and 2 threads). A fixed
    // state per call makes it a function of the image only; the thread's own
    // state is put back afterwards.
    const cv::RNG saved_rng = cv::theRNG();
    cv::theRNG() = cv::RNG(0x6861697266u);
    try {
      cv::grabCut(small, gc, cv::Rect(), bgd, fgd, o.grabcut_iterations, cv::GC_INIT_WITH_MASK);
      cv::theRNG() = saved_rng;
      result_s = GrabCutOrSeed(((gc == cv::GC_FGD) | (gc == cv::GC_PR_FGD)) & fg_box, textured,
                               o.grabcut_min_seed_share, &collapsed);
      sum->grabcut_collapsed = collapsed ? 1 : 0;
      if (collapsed)
        LogWarning("mask: GrabCut kept under ", o.grabcut_min_seed_share,
                   " of its seed on sensor '", sensor.name, "'; using texture");
    } catch (const cv::Exception& e) {
      cv::theRNG() = saved_rng;
      LogWarning("mask: GrabCut failed on sensor '", sensor.name, "' (", e.what(), "); using texture");
      result_s = textured;
    }
  } else {
    result_s = textured;
  }
  cv::morphologyEx(result_s, result_s, cv::MORPH_CLOSE, Disc(1));
  if (head != nullptr) result_s = KeepTouching(result_s & region_s(box_s), disc_s(box_s));
  result_s = FillHoles(KeepLargeComponents(result_s, o.min_component_share));

  // Back to full size, then clean at full resolution.
  cv::Mat up;
  cv::resize(result_s, up, box.size(), 0, 0, cv::INTER_LINEAR);
  cv::Mat mask = cv::Mat::zeros(cc.height, cc.width, CV_8U);
  cv::Mat(up > 127).copyTo(mask(box));
  if (o.clean_radius_px > 0) {
    cv::morphologyEx(mask, mask, cv::MORPH_OPEN, Disc(o.clean_radius_px));
    cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, Disc(o.clean_radius_px));
  }
  if (o.refine) {
    const auto t0 = std::chrono::steady_clock::now();
    MaskOptions ro = o;
    if (collapsed && o.refine_collapsed_band_px > 0) ro.refine_band_px = o.refine_collapsed_band_px;
    // The IR reference: the upper half of the head's disc, which hair covers
    // in every view (MaskOptions::refine_ir_reference).
    cv::Mat ir_ref;
    if (head != nullptr && o.refine_ir_reference == "head") {
      ir_ref = head->disc.clone();
      const cv::Rect db = PaddedMaskBox(ir_ref, 0);
      if (!db.empty()) {
        const int cut = db.y + db.height / 2;
        ir_ref(cv::Rect(0, cut, ir_ref.cols, ir_ref.rows - cut)).setTo(0);
      }
    }
    RefineMask(frames.color, color_ir, ro, &mask, ir_ref);
    if (ro.refine_band_px > o.refine_band_px) {
      // The wide reach stays within refine_band_px of the depth foreground.
      cv::Mat fg_up;
      cv::resize(fg, fg_up, mask.size(), 0, 0, cv::INTER_NEAREST);
      if (o.refine_band_px > 0) cv::dilate(fg_up, fg_up, Disc(o.refine_band_px));
      mask &= fg_up;
    }
    sum->refine_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  if (head != nullptr) mask = KeepTouching(mask & head->region, head->disc);
  sum->foreground_share = cv::countNonZero(fg) / (static_cast<double>(fg.cols) * fg.rows);
  return finish(mask, 2);
}

cv::Mat GrabCutOrSeed(const cv::Mat& grabcut, const cv::Mat& seed, double min_seed_share,
                      bool* collapsed) {
  HAIRLAB_CHECK(grabcut.size() == seed.size() && grabcut.type() == CV_8UC1 &&
                    seed.type() == CV_8UC1,
                "GrabCutOrSeed: the GrabCut result and its seed must be 8-bit masks of one size");
  const bool c = cv::countNonZero(grabcut) < min_seed_share * cv::countNonZero(seed);
  if (collapsed != nullptr) *collapsed = c;
  return c ? seed.clone() : grabcut;
}

}  // namespace hairlab
