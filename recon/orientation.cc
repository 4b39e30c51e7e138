#include "recon/orientation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/parallel.h"
#include "recon/mask_box.h"
#include "recon/orientation_bins.h"

namespace hairlab {
namespace {

constexpr double kPi = 3.14159265358979323846;

// A 2D kernel as a sum of rank-1 terms: K(y, x) = sum_k col_k(y) * row_k(x).
struct SeparableKernel {
  std::vector<cv::Mat> rows;  // CV_32F 1 x n, applied along x
  std::vector<cv::Mat> cols;  // CV_32F n x 1, applied along y
  cv::Mat full;               // CV_32F, used when `rows` is empty
  // Sum of the approximation: the truncated terms leave a small DC answer,
  // removed with a shared local-mean image (a flat patch must answer 0).
  float dc = 0.f;
};

SeparableKernel Separate(const cv::Mat& kernel, double tolerance) {
  SeparableKernel out;
  if (tolerance <= 0) {
    kernel.convertTo(out.full, CV_32F);
    return out;
  }
  cv::Mat k64;
  kernel.convertTo(k64, CV_64F);
  cv::Mat w, u, vt;
  cv::SVD::compute(k64, w, u, vt);
  double total = 0;
  for (int i = 0; i < w.rows; ++i) total += w.at<double>(i) * w.at<double>(i);
  double residual = total;
  const int max_terms = kernel.rows / 2;  // beyond this the full kernel is cheaper
  for (int i = 0; i < w.rows; ++i) {
    if (residual <= tolerance * tolerance * total) break;
    if (i >= max_terms) {
      out.rows.clear();
      out.cols.clear();
      kernel.convertTo(out.full, CV_32F);
      return out;
    }
    const double s = std::sqrt(w.at<double>(i));
    cv::Mat row, col;
    cv::Mat(vt.row(i) * s).convertTo(row, CV_32F);
    cv::Mat(u.col(i) * s).convertTo(col, CV_32F);
    out.rows.push_back(row);
    out.cols.push_back(col);
    residual -= w.at<double>(i) * w.at<double>(i);
    out.dc += static_cast<float>(cv::sum(row)[0] * cv::sum(col)[0]);
  }
  return out;
}

int TermCount(const SeparableKernel& k) { return k.rows.empty() ? 1 : static_cast<int>(k.rows.size()); }

// dst = src (*) kernel (correlation, OpenCV's), CV_32F, same size; the border
// is replicated (callers pad their crops with real image data).
// `term` is scratch (kept by the caller so its pages are reused).
void Apply(const cv::Mat& src, const SeparableKernel& kernel, const cv::Mat& local_mean,
           cv::Mat* dst, cv::Mat* term) {
  if (kernel.rows.empty()) {
    cv::filter2D(src, *dst, CV_32F, kernel.full, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
    return;
  }
  for (size_t i = 0; i < kernel.rows.size(); ++i) {
    cv::sepFilter2D(src, i == 0 ? *dst : *term, CV_32F, kernel.rows[i], kernel.cols[i],
                    cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
    if (i > 0) *dst += *term;
  }
  if (kernel.dc != 0.f) cv::scaleAdd(local_mean, -kernel.dc, *dst, *dst);
}

int HalfSize(const OrientationOptions& o) {
  return std::max(1, static_cast<int>(std::ceil(o.half_size_sigmas * o.sigma_px / o.gamma)));
}

// A field of the image size with nothing on it: NaN orientation, zero
// confidence and response.
OrientationField EmptyField(int width, int height) {
  OrientationField field;
  field.orientation =
      cv::Mat(height, width, CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  field.confidence = cv::Mat::zeros(height, width, CV_32F);
  field.response = cv::Mat::zeros(height, width, CV_32F);
  return field;
}

// The bounding box of the mask's pixels into *box (left as given, the whole
// image, when there is no mask); false when the mask has no pixel.
bool MaskBox(const cv::Mat& mask, cv::Rect* box) {
  if (mask.empty()) return true;
  const cv::Rect b = PaddedMaskBox(mask, 0);
  if (b.empty()) return false;
  *box = b;
  return true;
}

OrientationField Downsampled(const cv::Mat& grey, const cv::Mat& mask,
                             const OrientationOptions& options, OrientationSummary* sum);

}  // namespace

void OrientationOptions::Check() const {
  CheckRange("num_orientations", num_orientations, 2, 180);
  CheckRange("sigma_px", sigma_px, 0.3, 20.0);
  CheckRange("gamma", gamma, 0.1, 4.0);
  CheckRange("lambda_px", lambda_px, 2.0, 60.0);
  CheckRange("half_size_sigmas", half_size_sigmas, 1.0, 6.0);
  CheckRange("presmooth_sigma_px", presmooth_sigma_px, 0.0, 10.0);
  CheckRange("separable_tolerance", separable_tolerance, 0.0, 0.2);
  CheckRange("downsample", downsample, 1, 4);
  CheckRange("pool_sigma_px", pool_sigma_px, 0.0, 50.0);
  CheckRange("pool_fine_sigma_px", pool_fine_sigma_px, 0.0, 50.0);
  CheckRange("pool_fine_min_confidence", pool_fine_min_confidence, 0.0, 1.0);
  if (downsample > 1 && lambda_px / downsample < 2.5)
    Fail("lambda_px / downsample must be at least 2.5 px (above Nyquist), got ", lambda_px, " / ",
         downsample);
}

cv::Mat GreyFloat(const cv::Mat& bgr) {
  HAIRLAB_CHECK(!bgr.empty(), "GreyFloat: empty image");
  cv::Mat grey;
  if (bgr.channels() == 3) {
    cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  } else {
    grey = bgr;
  }
  cv::Mat out;
  grey.convertTo(out, CV_32F, grey.depth() == CV_8U ? 1.0 / 255.0 : 1.0);
  return out;
}

void MakeGaborKernels(const OrientationOptions& o, double theta, cv::Mat* even, cv::Mat* odd) {
  const int h = HalfSize(o);
  const int n = 2 * h + 1;
  even->create(n, n, CV_64F);
  odd->create(n, n, CV_64F);
  const double c = std::cos(theta), s = std::sin(theta);
  const double inv2s2 = 1.0 / (2.0 * o.sigma_px * o.sigma_px);
  double sum_g = 0, sum_e = 0;
  cv::Mat g(n, n, CV_64F);
  for (int y = -h; y <= h; ++y) {
    for (int x = -h; x <= h; ++x) {
      const double along = x * c + y * s;    // along the strand
      const double across = -x * s + y * c;  // across it: the wave runs here
      const double gv = std::exp(-(across * across + o.gamma * o.gamma * along * along) * inv2s2);
      const double phase = 2.0 * kPi * across / o.lambda_px;
      g.at<double>(y + h, x + h) = gv;
      even->at<double>(y + h, x + h) = gv * std::cos(phase);
      odd->at<double>(y + h, x + h) = gv * std::sin(phase);
      sum_g += gv;
      sum_e += gv * std::cos(phase);
    }
  }
  // Zero DC: a flat patch answers 0 (the envelope-weighted mean is removed).
  *even -= g * (sum_e / sum_g);
  // The same normalisation for every orientation: the envelope's sum, which
  // sampling hardly changes with the angle (a norm of the modulated kernel,
  // e.g. L1, does, by ~10 % at lambda 4, and biases the argmax toward the axes).
  // A unit-amplitude grating along the kernel then answers about 1/2.
  *even /= sum_g;
  *odd /= sum_g;
}

OrientationField ComputeOrientationField(const cv::Mat& grey_in, const cv::Mat& mask,
                                         const OrientationOptions& options,
                                         OrientationSummary* summary) {
  options.Check();
  OrientationSummary local;
  OrientationSummary* sum = summary ? summary : &local;
  StageTimer timer(sum);
  HAIRLAB_CHECK(!grey_in.empty(), "orientation: empty image");
  HAIRLAB_CHECK(mask.empty() || (mask.type() == CV_8UC1 && mask.size() == grey_in.size()),
                "orientation: mask must be CV_8UC1 of the image size ", grey_in.cols, "x",
                grey_in.rows);
  cv::Mat grey = grey_in.type() == CV_32FC1 ? grey_in : GreyFloat(grey_in);
  const int W = grey.cols, H = grey.rows;
  if (options.downsample > 1) return Downsampled(grey, mask, options, sum);
  OrientationField field = EmptyField(W, H);
  cv::Rect box(0, 0, W, H);
  if (!MaskBox(mask, &box)) {
    sum->pixels = 0;
    return field;
  }

  const int half = HalfSize(options);
  const int n = options.num_orientations;

  // Kernels and their separable forms.
  std::vector<SeparableKernel> even(n), odd(n);
  int terms = 0;
  for (int i = 0; i < n; ++i) {
    const double theta = i * kPi / n;
    cv::Mat e, o;
    MakeGaborKernels(options, theta, &e, &o);
    even[i] = Separate(e, options.separable_tolerance);
    terms += TermCount(even[i]);
    if (options.quadrature) {
      odd[i] = Separate(o, options.separable_tolerance);
      terms += TermCount(odd[i]);
    }
  }

  // The box with `half` pixels of real image data around it (border
  // replicated only at the image's edge).
  const int py0 = std::max(0, box.y - half), py1 = std::min(H, box.y + box.height + half);
  const int px0 = std::max(0, box.x - half), px1 = std::min(W, box.x + box.width + half);
  cv::Mat src = grey(cv::Rect(px0, py0, px1 - px0, py1 - py0));
  if (options.presmooth_sigma_px > 0) {
    cv::Mat smooth;
    cv::GaussianBlur(src, smooth, cv::Size(), options.presmooth_sigma_px, 0, cv::BORDER_REPLICATE);
    src = smooth;
  }
  cv::Mat local_mean;
  cv::blur(src, local_mean, cv::Size(2 * half + 1, 2 * half + 1), cv::Point(-1, -1),
           cv::BORDER_REPLICATE);
  const cv::Rect inner(box.x - px0, box.y - py0, box.width, box.height);
  const int bw = box.width, bh = box.height;
  // The energy images of a group of orientations at a time, the group's
  // orientations in parallel, each then folded into the per-pixel bin choice
  // in orientation order (OrientationBinReducer: the same arithmetic as
  // gathering every orientation's energy per pixel, for any group size), so
  // the bank holds a group's images instead of n. With pool_sigma_px each
  // energy is averaged over a Gaussian window first: energy pooling, which
  // averages the noise of the quadrature energy down without blurring the
  // orientation itself; with two scales also over the finer window
  // (pool_fine_sigma_px), folded into a second choice.
  const bool pooled = options.pool_sigma_px > 0;
  const bool two_scales = pooled && options.pool_fine_sigma_px > 0;
  const cv::Mat box_mask = mask.empty() ? cv::Mat() : mask(box);
  OrientationBinReducer coarse(n, bw, bh, box_mask);
  std::unique_ptr<OrientationBinReducer> fine;
  if (two_scales) fine = std::make_unique<OrientationBinReducer>(n, bw, bh, box_mask);
  // The paper's response image: the largest unpooled energy.
  cv::Mat response = cv::Mat::zeros(bh, bw, CV_32F);
  // A group's images, one set per orientation, and the filtering's
  // temporaries, one set per task running (kept, so their pages are reused).
  struct Images {
    cv::Mat raw, energy, fine;
  };
  struct Scratch {
    cv::Mat re, ro, term, power, pooled;
  };
  constexpr int kGroup = 16;  // orientations per group: the reducer's state is read once a group
  const int group = std::min(n, kGroup);
  std::vector<Images> images(group);
  std::vector<std::unique_ptr<Scratch>> free_scratch;
  std::mutex scratch_mutex;
  for (int g0 = 0; g0 < n; g0 += group) {
    const int g1 = std::min(n, g0 + group);
    ParallelFor(g0, g1, [&](int64_t i) {
      std::unique_ptr<Scratch> s;
      {
        std::lock_guard<std::mutex> lock(scratch_mutex);
        if (!free_scratch.empty()) {
          s = std::move(free_scratch.back());
          free_scratch.pop_back();
        }
      }
      if (!s) s = std::make_unique<Scratch>();
      Images& im = images[i - g0];
      Apply(src, even[i], local_mean, &s->re, &s->term);
      if (options.quadrature) Apply(src, odd[i], local_mean, &s->ro, &s->term);
      im.raw.create(bh, bw, CV_32F);
      for (int y = 0; y < bh; ++y) {
        const float* pe = s->re.ptr<float>(y + inner.y) + inner.x;
        const float* po = options.quadrature ? s->ro.ptr<float>(y + inner.y) + inner.x : nullptr;
        float* pr = im.raw.ptr<float>(y);
        for (int x = 0; x < bw; ++x)
          pr[x] = po ? std::sqrt(pe[x] * pe[x] + po[x] * po[x]) : std::abs(pe[x]);
      }
      if (pooled) {
        // Pool the power (squared energy), then back to an amplitude: for a
        // kernel off the grating's orientation the even and odd answers differ
        // in gain, so the energy ripples across the ridges; the power's mean is
        // the ripple-free value (pooling amplitudes or log amplitudes biased the
        // sub-bin refinement more on gratings, and scored worse on the default
        // capture: right view 6.9 and 9.6 deg against 5.7).
        cv::multiply(im.raw, im.raw, s->power);
        cv::GaussianBlur(s->power, s->pooled, cv::Size(), options.pool_sigma_px, 0,
                         cv::BORDER_REPLICATE);
        cv::sqrt(s->pooled, im.energy);
        if (two_scales) {
          cv::GaussianBlur(s->power, s->pooled, cv::Size(), options.pool_fine_sigma_px, 0,
                           cv::BORDER_REPLICATE);
          cv::sqrt(s->pooled, im.fine);
        }
      }
      std::lock_guard<std::mutex> lock(scratch_mutex);
      free_scratch.push_back(std::move(s));
    });
    std::vector<const cv::Mat*> coarse_in, fine_in;
    for (int i = g0; i < g1; ++i) {
      const Images& im = images[i - g0];
      coarse_in.push_back(pooled ? &im.energy : &im.raw);
      fine_in.push_back(&im.fine);
    }
    constexpr int kRowGrain = 8;
    ParallelForRange(0, bh, kRowGrain, [&](int64_t y0, int64_t y1) {
      coarse.AddRows(g0, coarse_in, static_cast<int>(y0), static_cast<int>(y1));
      if (fine) fine->AddRows(g0, fine_in, static_cast<int>(y0), static_cast<int>(y1));
      for (int i = g0; i < g1; ++i) {
        const cv::Mat& raw = images[i - g0].raw;
        for (int64_t y = y0; y < y1; ++y) {
          const float* pr = raw.ptr<float>(y);
          float* r = response.ptr<float>(y);
          for (int x = 0; x < bw; ++x) r[x] = std::max(r[x], pr[x]);
        }
      }
    });
  }
  ParallelFor(0, bh, [&](int64_t yy) {
    const int y = static_cast<int>(yy);
    const int gy = box.y + y;
    const uchar* pm = mask.empty() ? nullptr : mask.ptr<uchar>(gy) + box.x;
    float* out_o = field.orientation.ptr<float>(gy) + box.x;
    float* out_c = field.confidence.ptr<float>(gy) + box.x;
    float* out_r = field.response.ptr<float>(gy) + box.x;
    const float* r = response.ptr<float>(y);
    for (int x = 0; x < bw; ++x) {
      if (pm && !pm[x]) continue;
      out_r[x] = r[x];
      BinChoice c = coarse.Choose(x, y, options.continuous);
      if (fine) {
        // The fine scale where its texture alone is conclusive (OrientationOptions).
        const BinChoice f = fine->Choose(x, y, options.continuous);
        if (f.confidence >= options.pool_fine_min_confidence) c = f;
      }
      out_o[x] = static_cast<float>(c.theta);
      out_c[x] = static_cast<float>(c.confidence);
    }
  });
  int64_t pixels = mask.empty() ? static_cast<int64_t>(W) * H : cv::countNonZero(mask);
  sum->pixels = pixels;
  sum->box_pixels = box.area();
  sum->orientations = n;
  sum->kernel_terms = terms;
  return field;
}

namespace {

// The field at 1/d resolution over the mask's box, interpolated back.
OrientationField Downsampled(const cv::Mat& grey, const cv::Mat& mask,
                             const OrientationOptions& options, OrientationSummary* sum) {
  const int d = options.downsample;
  const int W = grey.cols, H = grey.rows;
  OrientationField field = EmptyField(W, H);
  cv::Rect box(0, 0, W, H);
  if (!MaskBox(mask, &box)) {
    sum->pixels = 0;
    return field;
  }
  OrientationOptions small = options;
  small.downsample = 1;
  small.sigma_px /= d;
  small.lambda_px /= d;
  small.pool_sigma_px /= d;
  small.pool_fine_sigma_px /= d;
  // Real data around the box for the kernel, aligned to the grid.
  const int margin = d * (static_cast<int>(std::ceil(small.half_size_sigmas * small.sigma_px / small.gamma)) + 2);
  cv::Rect outer(box.x - margin, box.y - margin, box.width + 2 * margin, box.height + 2 * margin);
  outer &= cv::Rect(0, 0, W, H);
  outer.width -= outer.width % d;
  outer.height -= outer.height % d;
  const cv::Size ssize(outer.width / d, outer.height / d);
  cv::Mat g_small, m_small;
  cv::resize(grey(outer), g_small, ssize, 0, 0, cv::INTER_AREA);
  cv::Mat m_box = mask.empty() ? cv::Mat(outer.size(), CV_8U, cv::Scalar(255)) : mask(outer);
  cv::resize(m_box, m_small, ssize, 0, 0, cv::INTER_AREA);
  m_small = m_small > 0;
  // Dilate so that bilinear interpolation at the rim has valid neighbours.
  cv::dilate(m_small, m_small, cv::Mat());
  OrientationSummary inner;
  OrientationField f = ComputeOrientationField(g_small, m_small, small, &inner);
  cv::Mat c2(ssize, CV_32F), s2(ssize, CV_32F);
  for (int y = 0; y < ssize.height; ++y)
    for (int x = 0; x < ssize.width; ++x) {
      const float t = f.orientation.at<float>(y, x);
      const bool ok = std::isfinite(t);
      c2.at<float>(y, x) = ok ? std::cos(2 * t) : 0.f;
      s2.at<float>(y, x) = ok ? std::sin(2 * t) : 0.f;
    }
  cv::Mat c2u, s2u, cu, ru;
  // Sample positions: full-res pixel centre x maps to (x + 0.5) / d - 0.5.
  cv::resize(c2, c2u, outer.size(), 0, 0, cv::INTER_LINEAR);
  cv::resize(s2, s2u, outer.size(), 0, 0, cv::INTER_LINEAR);
  cv::resize(f.confidence, cu, outer.size(), 0, 0, cv::INTER_LINEAR);
  cv::resize(f.response, ru, outer.size(), 0, 0, cv::INTER_LINEAR);
  ParallelFor(0, outer.height, [&](int64_t y) {
    const int gy = outer.y + static_cast<int>(y);
    const uchar* pm = mask.empty() ? nullptr : mask.ptr<uchar>(gy) + outer.x;
    float* po = field.orientation.ptr<float>(gy) + outer.x;
    float* pc = field.confidence.ptr<float>(gy) + outer.x;
    float* pr = field.response.ptr<float>(gy) + outer.x;
    for (int x = 0; x < outer.width; ++x) {
      if (pm && !pm[x]) continue;
      double t = 0.5 * std::atan2(s2u.at<float>(y, x), c2u.at<float>(y, x));
      if (t < 0) t += kPi;
      if (t >= kPi) t -= kPi;
      po[x] = static_cast<float>(t);
      pc[x] = cu.at<float>(y, x);
      pr[x] = ru.at<float>(y, x);
    }
  });
  const int64_t pixels = mask.empty() ? static_cast<int64_t>(W) * H : cv::countNonZero(mask);
  sum->pixels = pixels;
  sum->box_pixels = box.area();
  sum->orientations = options.num_orientations;
  sum->downsample = d;
  sum->kernel_terms = inner.kernel_terms;
  return field;
}

}  // namespace

OrientationField ReferenceGaborBank(const cv::Mat& grey_in, const OrientationOptions& options) {
  options.Check();
  cv::Mat grey = grey_in.type() == CV_32FC1 ? grey_in : GreyFloat(grey_in);
  const int n = options.num_orientations;
  const int half = HalfSize(options);
  OrientationField field;
  field.response = cv::Mat(grey.size(), CV_32F, cv::Scalar(-1.f));
  field.orientation = cv::Mat::zeros(grey.size(), CV_32F);
  cv::Mat r;
  for (int i = 0; i < n; ++i) {
    const double theta = i * kPi / n;
    // getGaborKernel's theta is the wave's direction: the strand's plus 90 deg.
    cv::Mat k = cv::getGaborKernel(cv::Size(2 * half + 1, 2 * half + 1), options.sigma_px,
                                   theta + kPi / 2, options.lambda_px, options.gamma, 0, CV_32F);
    cv::filter2D(grey, r, CV_32F, k);
    r = cv::abs(r);
    cv::Mat better = r > field.response;
    r.copyTo(field.response, better);
    field.orientation.setTo(static_cast<float>(theta), better);
  }
  return field;
}

}  // namespace hairlab
