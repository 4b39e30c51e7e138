#include "sim/tof_depth.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>

#include "core/error.h"
#include "core/parallel.h"
#include "core/rng.h"

namespace hairlab {
namespace {

constexpr double kTwoPi = 2.0 * M_PI;
// Wrap counts within the 18.75 m unambiguous range (8 MHz = gcd of the three).
constexpr std::array<int, 3> kWraps{10, 2, 15};

// Stream tags of Rng(seed, {sensor, tag, pixel}).
constexpr uint64_t kDepthStream = 1;

struct Cplx {
  double re, im;
};
inline Cplx Mul(Cplx a, Cplx b) { return {a.re * b.re - a.im * b.im, a.re * b.im + a.im * b.re}; }

// sin and cos of x (|x| up to ~1e5) to about 1e-15 absolute: reduction to
// [-pi/4, pi/4] by quadrant (pi/2 in two parts) and Taylor polynomials. About
// a quarter of libm's sincos here, where it ran once per return; the phases it
// feeds carry noise of ~1e-3 rad, so the last bits do not matter, but the
// result is a pure function of x (identical at any thread count).
inline void SinCos(double x, double* sin_x, double* cos_x) {
  constexpr double kPio2Hi = 1.57079632673412561417e+00;  // first 33 bits of pi/2
  constexpr double kPio2Lo = 6.07710050650619224932e-11;  // pi/2 - kPio2Hi
  const double q = std::floor(x * (2.0 / M_PI) + 0.5);
  const double r = (x - q * kPio2Hi) - q * kPio2Lo;
  const double r2 = r * r;
  const double s =
      r + r * r2 *
              (-1.0 / 6 +
               r2 * (1.0 / 120 +
                     r2 * (-1.0 / 5040 +
                           r2 * (1.0 / 362880 + r2 * (-1.0 / 39916800 + r2 * (1.0 / 6227020800.0))))));
  const double c =
      1 + r2 * (-0.5 +
                r2 * (1.0 / 24 +
                      r2 * (-1.0 / 720 +
                            r2 * (1.0 / 40320 +
                                  r2 * (-1.0 / 3628800 +
                                        r2 * (1.0 / 479001600 + r2 * (-1.0 / 87178291200.0)))))));
  switch (static_cast<int64_t>(q) & 3) {
    case 0: *sin_x = s; *cos_x = c; break;
    case 1: *sin_x = c; *cos_x = -s; break;
    case 2: *sin_x = -s; *cos_x = -c; break;
    default: *sin_x = -c; *cos_x = s; break;
  }
}

// The draws of one pixel, from its Rng stream: two 24-bit uniforms per 64-bit
// draw (sub-ray positions need no more), and normals by Box-Muller with the
// SinCos above (both values used).
class PixelDraws {
 public:
  explicit PixelDraws(Rng& rng) : rng_(rng) {}
  void Uniform2(float* a, float* b) {
    const uint64_t u = rng_.NextU64();
    *a = static_cast<float>(u >> 40) * 0x1.0p-24f;
    *b = static_cast<float>((u >> 16) & 0xFFFFFF) * 0x1.0p-24f;
  }
  double Normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    // u1 in (0, 1): the half offset keeps it off zero.
    const double u1 = (static_cast<double>(rng_.NextU64() >> 11) + 0.5) * 0x1.0p-53;
    const double u2 = static_cast<double>(rng_.NextU64() >> 11) * 0x1.0p-53;
    const double r = std::sqrt(-2.0 * std::log(u1));
    double s, c;
    SinCos(kTwoPi * u2, &s, &c);
    spare_ = r * s;
    has_spare_ = true;
    return r * c;
  }

 private:
  Rng& rng_;
  double spare_ = 0;
  bool has_spare_ = false;
};

}  // namespace

std::string DepthFrame::BriefReport() const {
  return StrCat("depth: ", pixels, " px, ", valid, " valid, dropped amplitude ", dropped_amplitude,
                " dealias ", dropped_dealias, " edge ", dropped_edge, " clip ", clipped, ", ", rays,
                " rays, ", seconds, " s");
}

double DealiasTolerance(double max_amplitude) {
  // libfreenect2 (cpu_depth_packet_processor.cpp): 10^(log10(ab) * slope + offset),
  // slope -0.5330578, offset 0.7694894 (in log2 units), clamped to [20, 35] deg.
  const double a = std::max(max_amplitude, 1e-6);
  const double tol = std::exp(std::log(a) * -0.5330578 + 0.7694894 * 3.321928);
  return std::clamp(tol, 0.3490659, 0.6108653);
}

TofResolve ResolveTofPhasors(const std::array<std::complex<double>, 3>& phasors) {
  TofResolve r;
  std::array<double, 3> phase{};
  for (int f = 0; f < 3; ++f) {
    r.amplitude[f] = std::sqrt(std::norm(phasors[f]));  // no hypot: no overflow here
    double p = std::arg(phasors[f]);
    if (p < 0) p += kTwoPi;
    phase[f] = p;
  }
  const double fnorm = std::sqrt(80.0 * 80.0 + 16.0 * 16.0 + 120.0 * 120.0);
  const std::array<double, 3> u{80.0 / fnorm, 16.0 / fnorm, 120.0 / fnorm};
  // Unwrapped phase = 4 pi f d / c: per metre of distance, in radians.
  std::array<double, 3> k{};
  for (int f = 0; f < 3; ++f) k[f] = 4.0 * M_PI * kKinectV2FrequenciesHz[f] / kSpeedOfLight;
  const double knorm = std::sqrt(k[0] * k[0] + k[1] * k[1] + k[2] * k[2]);
  // The search over the 10 x 2 wrap counts of 80 and 16 MHz (and three 120 MHz
  // counts each) is pruned exactly: the squared distance of (p0, p1) from the
  // line's projection onto those two axes is a lower bound of the 3D squared
  // distance (an orthogonal projection never lengthens a distance), so a pair
  // whose bound exceeds the smallest 3D distance found cannot win. The
  // threshold comes from the pair with the smallest bound; the pairs are then
  // visited in the full search's order, so the winner (and its tie-breaking)
  // is the full search's, bit for bit.
  const double wn = std::sqrt(u[0] * u[0] + u[1] * u[1]);
  const double w0 = u[0] / wn, w1 = u[1] / wn;
  // Far above the rounding error of perp2 (|p|^2 < 1.3e4, so ~1e-11).
  constexpr double kMargin = 1e-6;
  double bound[kWraps[1]][kWraps[0]];
  int best_n0 = 0, best_n1 = 0;
  double min_bound = 1e300;
  for (int n1 = 0; n1 < kWraps[1]; ++n1) {
    for (int n0 = 0; n0 < kWraps[0]; ++n0) {
      const double p0 = phase[0] + kTwoPi * n0;
      const double p1 = phase[1] + kTwoPi * n1;
      const double q = p0 * w0 + p1 * w1;
      const double lb = p0 * p0 + p1 * p1 - q * q;
      bound[n1][n0] = lb;
      if (lb < min_bound) {
        min_bound = lb;
        best_n0 = n0;
        best_n1 = n1;
      }
    }
  }
  // The full search's candidate (n0, n1, n0's three 120 MHz counts).
  auto visit = [&](int n0, int n1, double* best_perp2, double* best_proj) {
    const double p0 = phase[0] + kTwoPi * n0;
    const double p1 = phase[1] + kTwoPi * n1;
    // The 120 MHz wrap count nearest the 80 MHz estimate.
    const double d0 = p0 / k[0];
    int n2 = static_cast<int>(std::lround((d0 * k[2] - phase[2]) / kTwoPi));
    n2 = std::clamp(n2, 0, kWraps[2] - 1);
    for (int dn = -1; dn <= 1; ++dn) {
      const int m2 = n2 + dn;
      if (m2 < 0 || m2 >= kWraps[2]) continue;
      const double p2 = phase[2] + kTwoPi * m2;
      const double proj = p0 * u[0] + p1 * u[1] + p2 * u[2];
      const double perp2 = p0 * p0 + p1 * p1 + p2 * p2 - proj * proj;
      if (perp2 < *best_perp2) {
        *best_perp2 = perp2;
        *best_proj = proj;
      }
    }
  };
  double threshold = 1e300, unused = 0;
  visit(best_n0, best_n1, &threshold, &unused);
  double best_perp2 = 1e300, best_proj = 0;
  for (int n1 = 0; n1 < kWraps[1]; ++n1)
    for (int n0 = 0; n0 < kWraps[0]; ++n0)
      if (bound[n1][n0] <= threshold + kMargin) visit(n0, n1, &best_perp2, &best_proj);
  r.dealias_distance_rad = std::sqrt(std::max(0.0, best_perp2));
  r.distance_m = best_proj / knorm;
  const double amax = std::max({r.amplitude[0], r.amplitude[1], r.amplitude[2]});
  r.dealias_ok = r.dealias_distance_rad <= DealiasTolerance(amax);
  return r;
}

DepthFrame RenderDepth(const EmbreeScene& scene, const DepthView& view,
                       const DepthModelOptions& options, uint64_t seed, cv::Rect roi,
                       Progress* progress) {
  const auto start = std::chrono::steady_clock::now();
  const CameraModel& cam = view.camera;
  const int w = cam.width, h = cam.height;
  if (roi.area() == 0) roi = cv::Rect(0, 0, w, h);
  roi &= cv::Rect(0, 0, w, h);
  DepthFrame frame;
  frame.depth_mm = cv::Mat::zeros(h, w, CV_16UC1);
  frame.ir = cv::Mat::zeros(h, w, CV_16UC1);
  frame.truth_depth_m = cv::Mat::zeros(h, w, CV_32FC1);
  if (!options.enabled) return frame;

  const CameraRays rays(cam, view.world_from_depth);
  const Eigen::Vector3f origin = rays.origin();
  const Rigid3 depth_from_world = view.world_from_depth.Inverse();
  const Eigen::Matrix3f depth_rot = depth_from_world.rotation.cast<float>();
  const int n = options.sub_rays;
  const int cols = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n))));
  const int rows = (n + cols - 1) / cols;
  const double noise = options.noise_scale;
  const float gain = static_cast<float>(options.amplitude_gain);
  static_assert(kKinectV2FrequenciesHz[0] == 10 * 8e6 && kKinectV2FrequenciesHz[1] == 2 * 8e6 &&
                    kKinectV2FrequenciesHz[2] == 15 * 8e6,
                "the phasor powers below assume 80 = 10 x 8, 16 = 2 x 8, 120 = 15 x 8 MHz");
  const double k8 = 4.0 * M_PI * 8e6 / kSpeedOfLight;
  const float fibre_factor = static_cast<float>(M_PI / 4.0);
  const double hair_ir = scene.options().hair.ir_reflectance;

  // Amplitude sum per pixel, for the edge filter.
  cv::Mat amp_sum = cv::Mat::zeros(h, w, CV_32FC1);
  cv::Mat raw_depth = cv::Mat::zeros(h, w, CV_32FC1);  // mm, after offset; 0 = invalid
  std::atomic<int64_t> dropped_amp{0}, dropped_dealias{0}, clipped{0}, nrays{0};

  ParallelFor(roi.y, roi.y + roi.height, [&](int64_t y) {
    Eigen::Vector3f dirs[16], orgs[16];
    Hit hits[16];
    int64_t local_rays = 0, local_amp = 0, local_dealias = 0, local_clip = 0;
    for (int x = roi.x; x < roi.x + roi.width; ++x) {
      const uint64_t pixel = static_cast<uint64_t>(y) * w + x;
      Rng rng(seed, {static_cast<uint64_t>(view.sensor_index), kDepthStream, pixel});
      PixelDraws draw(rng);
      // Lateral noise: the footprint of this frame's pixel jitters.
      const float jx = static_cast<float>(draw.Normal() * options.lateral_jitter_px * noise);
      const float jy = static_cast<float>(draw.Normal() * options.lateral_jitter_px * noise);
      double sum_re[3] = {0, 0, 0}, sum_im[3] = {0, 0, 0};
      for (int base = 0; base < n; base += 16) {
        const int m = std::min(16, n - base);
        for (int i = 0; i < m; ++i) {
          const int s = base + i;
          float ux, uy;
          draw.Uniform2(&ux, &uy);
          const float sx = ((s % cols) + ux) / cols - 0.5f;
          const float sy = ((s / cols) + uy) / rows - 0.5f;
          dirs[i] = rays.WorldDirection(x + jx + sx, static_cast<float>(y) + jy + sy);
          orgs[i] = origin;
        }
        scene.Intersect16(m, orgs, dirs, 0.0f, hits);
        local_rays += m;
        for (int i = 0; i < m; ++i) {
          const Hit& hit = hits[i];
          if (!hit.Valid()) continue;
          float ir_reflectance, shading;
          if (hit.surface == Surface::kHair) {
            ir_reflectance = static_cast<float>(std::min(1.0, hair_ir * hit.albedo_scale));
            const float c = hit.tangent.dot(dirs[i]);
            shading = fibre_factor * std::sqrt(std::max(0.0f, 1.0f - c * c));
          } else {
            ir_reflectance = scene.IrReflectance(hit);
            shading = std::abs(hit.normal.dot(dirs[i]));
          }
          const double a = gain * ir_reflectance * shading / (hit.t * hit.t);
          // The three phasors from one sincos: 80, 16 and 120 MHz are 10, 2 and
          // 15 times 8 MHz, so exp(i k_f t) = z^10, z^2, z^15 with z = exp(i k_8 t).
          Cplx z;
          SinCos(k8 * hit.t, &z.im, &z.re);
          const Cplx z2 = Mul(z, z), z4 = Mul(z2, z2), z8 = Mul(z4, z4);
          const Cplx z10 = Mul(z8, z2);
          const Cplx z15 = Mul(Mul(z10, z4), z);
          sum_re[0] += a * z10.re;
          sum_im[0] += a * z10.im;
          sum_re[1] += a * z2.re;
          sum_im[1] += a * z2.im;
          sum_re[2] += a * z15.re;
          sum_im[2] += a * z15.im;
        }
      }
      std::array<std::complex<double>, 3> sum;
      for (int f = 0; f < 3; ++f) {
        // Additive phasor noise, then phase jitter (a rotation by cos + i sin).
        const double re = sum_re[f] / n + draw.Normal() * options.phasor_noise * noise;
        const double im = sum_im[f] / n + draw.Normal() * options.phasor_noise * noise;
        Cplx rot;
        SinCos(draw.Normal() * options.phase_jitter_rad * noise, &rot.im, &rot.re);
        const Cplx p = Mul({re, im}, rot);
        sum[f] = {p.re, p.im};
      }
      // Noise-free planar depth of the pixel-centre ray (truth).
      {
        const Eigen::Vector3f d = rays.WorldDirection(static_cast<float>(x), static_cast<float>(y));
        const Hit hit = scene.Intersect(origin, d);
        ++local_rays;
        if (hit.Valid())
          frame.truth_depth_m.at<float>(y, x) = (depth_rot * (hit.position - origin)).z();
      }
      const TofResolve r = ResolveTofPhasors(sum);
      const double asum = r.amplitude[0] + r.amplitude[1] + r.amplitude[2];
      const double amin = std::min({r.amplitude[0], r.amplitude[1], r.amplitude[2]});
      amp_sum.at<float>(y, x) = static_cast<float>(asum);
      frame.ir.at<uint16_t>(y, x) = static_cast<uint16_t>(
          std::clamp(std::lround(options.ir_output_scale * asum / 3.0), 0L, 65535L));
      if (amin < options.min_amplitude || asum < options.min_amplitude_sum) {
        ++local_amp;
        continue;
      }
      if (options.dealias_check && !r.dealias_ok) {
        ++local_dealias;
        continue;
      }
      const Eigen::Vector3f c = rays.CameraRay(static_cast<float>(x), static_cast<float>(y));
      const double z_mm = r.distance_m * (1.0 / c.norm()) * 1000.0 + view.true_offset_mm;
      if (z_mm < options.min_depth_m * 1000.0 || z_mm > options.max_depth_m * 1000.0) {
        ++local_clip;
        continue;
      }
      raw_depth.at<float>(y, x) = static_cast<float>(z_mm);
    }
    nrays += local_rays;
    dropped_amp += local_amp;
    dropped_dealias += local_dealias;
    clipped += local_clip;
    if (progress) progress->Add(1);
  });

  // libfreenect2's edge-aware flying-pixel filter (depth_packet_processor.cpp
  // defaults): drop a pixel whose 3x3 amplitude spread is >= 5 % of the mean and
  // whose depth is far from both the nearest (> 50 mm) and the farthest (> 30 mm)
  // valid neighbour, the largest difference exceeding 100 mm.
  // The depth tests come first (cheap, and they drop almost every pixel from
  // consideration); the amplitude spread is computed only where they pass. Rows
  // run in parallel: each reads raw_depth and amp_sum and writes its own row of out.
  std::atomic<int64_t> dropped_edge{0};
  cv::Mat out = raw_depth.clone();
  if (options.edge_filter) {
    const int y0 = std::max(1, roi.y), y1 = std::min(h - 1, roi.y + roi.height);
    const int x0 = std::max(1, roi.x), x1 = std::min(w - 1, roi.x + roi.width);
    ParallelFor(y0, std::max(y0, y1), [&](int64_t y) {
      int64_t local = 0;
      for (int x = x0; x < x1; ++x) {
        const float d = raw_depth.at<float>(y, x);
        if (d <= 0) continue;
        float dmin = d, dmax = d;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const float nd = raw_depth.at<float>(y + dy, x + dx);
            if (nd > 0) {
              dmin = std::min(dmin, nd);
              dmax = std::max(dmax, nd);
            }
          }
        const double dn = std::abs(d - dmin), df = std::abs(d - dmax);
        if (!(dn > 50 && df > 30 && std::max(dn, df) > 100)) continue;
        double s = 0, s2 = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const double a = amp_sum.at<float>(y + dy, x + dx);
            s += a;
            s2 += a * a;
          }
        const double spread = std::sqrt(std::max(0.0, 9 * s2 - s * s)) / 9.0;
        const double rel = spread / std::max(s / 9.0, 50.0 / options.ir_output_scale);
        if (rel >= 0.05) {
          out.at<float>(y, x) = 0;
          ++local;
        }
      }
      dropped_edge += local;
    });
  }
  int64_t valid = 0;
  for (int y = roi.y; y < roi.y + roi.height; ++y)
    for (int x = roi.x; x < roi.x + roi.width; ++x) {
      const float d = out.at<float>(y, x);
      if (d > 0) {
        frame.depth_mm.at<uint16_t>(y, x) = static_cast<uint16_t>(std::lround(d));
        ++valid;
      }
    }
  frame.rays = nrays;
  frame.pixels = static_cast<int64_t>(roi.area());
  frame.valid = valid;
  frame.dropped_amplitude = dropped_amp;
  frame.dropped_dealias = dropped_dealias;
  frame.dropped_edge = dropped_edge;
  frame.clipped = clipped;
  frame.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return frame;
}

}  // namespace hairlab
