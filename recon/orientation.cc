#include "recon/orientation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/parallel.h"
#include "recon/mask_box.h"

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
void Apply(const cv::Mat& src, const SeparableKernel& kernel, const cv::Mat& local_mean,
           cv::Mat* dst) {
  if (kernel.rows.empty()) {
    cv::filter2D(src, *dst, CV_32F, kernel.full, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
    return;
  }
  cv::Mat term;
  for (size_t i = 0; i < kernel.rows.size(); ++i) {
    cv::sepFilter2D(src, i == 0 ? *dst : term, CV_32F, kernel.rows[i], kernel.cols[i],
                    cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
    if (i > 0) *dst += term;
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

struct BinChoice {
  double theta = 0;       // radians [0, pi)
  double confidence = 0;  // [0, 1]
};

// The orientation of one pixel from its energies rows[i][x] at the bins
// theta_i = i pi / n: the argmax bin (refined by the log-parabola through it
// and its neighbours when `continuous`), and the confidence.
BinChoice ChooseBin(const std::vector<const float*>& rows, int x, const std::vector<double>& cos2,
                    const std::vector<double>& sin2, bool continuous) {
  const int n = static_cast<int>(rows.size());
  const float tiny = 1e-12f;
  int bi = 0;
  float rb = -1.f, mn = std::numeric_limits<float>::max();
  double sr = 0, sc = 0, ss = 0;
  for (int i = 0; i < n; ++i) {
    const float v = rows[i][x];
    if (v > rb) {
      rb = v;
      bi = i;
    }
    mn = std::min(mn, v);
    sr += v;
    sc += v * cos2[i];
    ss += v * sin2[i];
  }
  BinChoice c;
  double theta = bi * kPi / n;
  if (continuous) {
    // Wrap-around neighbours: bin 0's previous is bin n-1.
    const float rm = rows[(bi + n - 1) % n][x], rp = rows[(bi + 1) % n][x];
    const double lm = std::log(std::max(rm, tiny)), l0 = std::log(std::max(rb, tiny)),
                 lp = std::log(std::max(rp, tiny));
    const double denom = lm - 2 * l0 + lp;
    if (denom < 0) {
      const double delta = std::clamp(0.5 * (lm - lp) / denom, -0.5, 0.5);
      theta += delta * kPi / n;
    }
  }
  theta = std::fmod(theta, kPi);
  if (theta < 0) theta += kPi;
  if (theta >= kPi) theta -= kPi;
  c.theta = theta;
  // Confidence: resultant length of the min-subtracted responses over
  // doubled angles; sum(cos2) and sum(sin2) over equidistant bins vanish,
  // so the minimum drops out of the vector sum.
  const double total = sr - n * static_cast<double>(mn);
  if (total > 1e-12) c.confidence = std::min(1.0, std::sqrt(sc * sc + ss * ss) / total);
  return c;
}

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
  std::vector<double> cos2(n), sin2(n);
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
    cos2[i] = std::cos(2 * theta);
    sin2[i] = std::sin(2 * theta);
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
  // One energy image per orientation over the box, orientations in parallel;
  // then (pool_sigma_px) each is averaged over a Gaussian window: energy
  // pooling, which averages the noise of the quadrature energy down without
  // blurring the orientation itself; with two scales also over the finer
  // window (pool_fine_sigma_px).
  const bool two_scales = options.pool_sigma_px > 0 && options.pool_fine_sigma_px > 0;
  std::vector<cv::Mat> energy(n), raw(options.pool_sigma_px > 0 ? n : 0);
  std::vector<cv::Mat> fine(two_scales ? n : 0);
  ParallelFor(0, n, [&](int64_t i) {
    cv::Mat re, ro;
    Apply(src, even[i], local_mean, &re);
    if (options.quadrature) Apply(src, odd[i], local_mean, &ro);
    cv::Mat e(bh, bw, CV_32F);
    for (int y = 0; y < bh; ++y) {
      const float* pe = re.ptr<float>(y + inner.y) + inner.x;
      const float* po = options.quadrature ? ro.ptr<float>(y + inner.y) + inner.x : nullptr;
      float* pr = e.ptr<float>(y);
      for (int x = 0; x < bw; ++x)
        pr[x] = po ? std::sqrt(pe[x] * pe[x] + po[x] * po[x]) : std::abs(pe[x]);
    }
    if (options.pool_sigma_px > 0) {
      // Pool the power (squared energy), then back to an amplitude: for a
      // kernel off the grating's orientation the even and odd answers differ
      // in gain, so the energy ripples across the ridges; the power's mean is
      // the ripple-free value (pooling amplitudes or log amplitudes biased the
      // sub-bin refinement more on gratings, and scored worse on the default
      // capture: right view 6.9 and 9.6 deg against 5.7).
      raw[i] = e;
      const cv::Mat power = e.mul(e);
      cv::Mat pooled;
      cv::GaussianBlur(power, pooled, cv::Size(), options.pool_sigma_px, 0, cv::BORDER_REPLICATE);
      cv::sqrt(pooled, energy[i]);
      if (two_scales) {
        cv::GaussianBlur(power, pooled, cv::Size(), options.pool_fine_sigma_px, 0,
                         cv::BORDER_REPLICATE);
        cv::sqrt(pooled, fine[i]);
      }
    } else {
      energy[i] = e;
    }
  });
  ParallelFor(0, bh, [&](int64_t yy) {
    const int y = static_cast<int>(yy);
    const int gy = box.y + y;
    const uchar* pm = mask.empty() ? nullptr : mask.ptr<uchar>(gy) + box.x;
    float* out_o = field.orientation.ptr<float>(gy) + box.x;
    float* out_c = field.confidence.ptr<float>(gy) + box.x;
    float* out_r = field.response.ptr<float>(gy) + box.x;
    std::vector<const float*> rows(n), fine_rows(fine.size()), raw_rows(raw.size());
    for (int i = 0; i < n; ++i) rows[i] = energy[i].ptr<float>(y);
    for (size_t i = 0; i < fine.size(); ++i) fine_rows[i] = fine[i].ptr<float>(y);
    for (size_t i = 0; i < raw.size(); ++i) raw_rows[i] = raw[i].ptr<float>(y);
    for (int x = 0; x < bw; ++x) {
      if (pm && !pm[x]) continue;
      // The response image is the paper's: the largest (unpooled) response.
      float r = 0.f;
      for (const float* row : raw_rows.empty() ? rows : raw_rows) r = std::max(r, row[x]);
      out_r[x] = r;
      BinChoice c = ChooseBin(rows, x, cos2, sin2, options.continuous);
      if (!fine_rows.empty()) {
        // The fine scale where its texture alone is conclusive (OrientationOptions).
        const BinChoice f = ChooseBin(fine_rows, x, cos2, sin2, options.continuous);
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
