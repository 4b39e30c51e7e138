#include "sim/tof_depth.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <optional>
#include <vector>

#include "core/error.h"
#include "core/parallel.h"
#include "core/rng.h"
#include "sim/fast_math.h"

namespace hairlab {
namespace {

constexpr double kTwoPi = 2.0 * M_PI;
// Wrap counts within the 18.75 m unambiguous range (8 MHz = gcd of the three).
constexpr std::array<int, 3> kWraps{10, 2, 15};

// libfreenect2's edge_ab_avg_min_value: the edge filter's least mean
// amplitude sum (depth_packet_processor.cpp).
constexpr double kEdgeAmplitudeFloor = 50.0;

// Stream tags of Rng(seed, {sensor, tag, pixel}).
constexpr uint64_t kDepthStream = 1;

// Twelve standard normals (float) by Box-Muller from six 64-bit draws
// (AVX2 where available: identical results, as below).
__attribute__((target_clones("avx2", "default"))) void TwelveNormalsFrom(const uint64_t* draws,
                                                                         float* out) {
  NormalPairsF(6, draws, out);
}
inline void TwelveNormals(Rng& rng, float* out) {
  uint64_t draws[6];
  rng.NextU64s(draws, 6);
  TwelveNormalsFrom(draws, out);
}

// The footprint offsets of a packet's m sub-rays (lanes >= m: 0) from one
// 64-bit draw each: its upper 24 bits place the sub-ray in x within its
// stratum, the next 24 in y. draws and the strata are read for all 16 lanes
// (padded), so the loop vectorises (AVX2 too: the same IEEE operations).
__attribute__((target_clones("avx2", "default"))) void SubRayOffsets(
    int m, const uint64_t* draws, const float* stratum_x, const float* stratum_y, float inv_cols,
    float inv_rows, float footprint, float* off_x, float* off_y) {
  for (int k = 0; k < 16; ++k) {
    const uint64_t u = draws[k];
    const float ux = static_cast<float>(static_cast<int32_t>(u >> 40)) * 0x1.0p-24f;
    const float uy = static_cast<float>(static_cast<int32_t>((u >> 16) & 0xFFFFFF)) * 0x1.0p-24f;
    off_x[k] = k < m ? ((stratum_x[k] + ux) * inv_cols - 0.5f) * footprint : 0.0f;
    off_y[k] = k < m ? ((stratum_y[k] + uy) * inv_rows - 0.5f) * footprint : 0.0f;
  }
}

// The packet's returns summed as phasors into sum_f (re, im of 80, 16 and 120
// MHz). Lane-wise; compiled for AVX2 too where the CPU has it (the same IEEE
// operations on wider registers, no FMA: identical results).
__attribute__((target_clones("avx2", "default"))) void AddPacketPhasors(
    const ReturnPacket16& ret, float gain, float fibre_factor, float k8f, const float* weight,
    float* sum_f) {
  alignas(64) float amp[16];
  alignas(64) float acc[6][16];
  // Each hit is one return of amplitude gain * rho * shading / t^2 (0: none).
  for (int i = 0; i < 16; ++i) {
    const float c = ret.cosine[i];
    const float fibre = fibre_factor * std::sqrt(std::max(0.0f, 1.0f - c * c));
    const float shading = ret.hair[i] ? fibre : c;
    const float t = ret.t[i];
    const float t2 = t > 0 ? t * t : 1.0f;
    amp[i] = gain * ret.ir[i] * shading / t2;
  }
  // Fibre transmission's weights (the returns' shares of the light).
  if (weight != nullptr)
    for (int i = 0; i < 16; ++i) amp[i] *= weight[i];
  // The three phasors of each return from one sincos: 80, 16 and 120 MHz
  // are 10, 2 and 15 times 8 MHz, so exp(i k_f t) = z^10, z^2, z^15 with
  // z = exp(i k_8 t) (path length 2t is in k_8).
  for (int i = 0; i < 16; ++i) {
    float zr, zi;
    SinCosF(k8f * ret.t[i], &zi, &zr);
    const float z2r = zr * zr - zi * zi, z2i = 2 * zr * zi;
    const float z4r = z2r * z2r - z2i * z2i, z4i = 2 * z2r * z2i;
    const float z8r = z4r * z4r - z4i * z4i, z8i = 2 * z4r * z4i;
    const float z10r = z8r * z2r - z8i * z2i, z10i = z8r * z2i + z8i * z2r;
    const float z14r = z10r * z4r - z10i * z4i, z14i = z10r * z4i + z10i * z4r;
    const float z15r = z14r * zr - z14i * zi, z15i = z14r * zi + z14i * zr;
    const float a = amp[i];
    acc[0][i] = a * z10r;
    acc[1][i] = a * z10i;
    acc[2][i] = a * z2r;
    acc[3][i] = a * z2i;
    acc[4][i] = a * z15r;
    acc[5][i] = a * z15i;
  }
  // Sum over the lanes as a fixed tree (element-wise steps: vectorised,
  // and the same order on every run).
  for (int f = 0; f < 6; ++f) {
    float* v = acc[f];
    for (int i = 0; i < 8; ++i) v[i] += v[i + 8];
    for (int i = 0; i < 4; ++i) v[i] += v[i + 4];
    sum_f[f] += (v[0] + v[2]) + (v[1] + v[3]);
  }
}

// libfreenect2's joint bilateral filter of the phasors (filterPixelStage1 in
// cpu_depth_packet_processor.cpp, EnableBilateralFilter on by default, its
// parameters those of depth_packet_processor.cpp): per frequency, the 3x3
// neighbourhood's phasors averaged with a Gaussian kernel times
// exp(-5 log2(e) d), d = (1 - cos(phase difference)) / 2, over the neighbours
// whose amplitude reaches 3 (when the pixel's own amplitude is below 3, every
// neighbour with the kernel weight alone). Across a depth edge the three
// frequencies' phases differ by different amounts, so they mix in different
// proportions: that is where a real Kinect's flying pixels come from. The
// summed d over the neighbours is the max-edge test: a pixel with 2.5 or more
// at any frequency is invalid. Border pixels pass unfiltered.
std::array<std::complex<double>, 3> BilateralPhasors(
    const std::vector<std::array<double, 6>>& phasors, int w, int h, int x, int y,
    bool* max_edge_ok) {
  constexpr double kKernel[9] = {0.1069973, 0.1131098, 0.1069973, 0.1131098, 0.1195716,
                                 0.1131098, 0.1069973, 0.1131098, 0.1069973};
  constexpr double kAbThreshold = 3.0;  // joint_bilateral_ab_threshold (amplitude)
  constexpr double kExp = 5.0;          // joint_bilateral_exp
  constexpr double kMaxEdge = 2.5;      // joint_bilateral_max_edge
  constexpr double kLog2E = 1.442695;
  const std::array<double, 6>& own = phasors[static_cast<size_t>(y) * w + x];
  std::array<std::complex<double>, 3> out;
  *max_edge_ok = true;
  if (x < 1 || y < 1 || x > w - 2 || y > h - 2) {
    for (int f = 0; f < 3; ++f) out[f] = {own[2 * f], own[2 * f + 1]};
    return out;
  }
  auto unit = [](double re, double im, double norm2) {
    const double inv = norm2 > 0 ? 1.0 / std::sqrt(norm2) : 0.0;
    return std::pair<double, double>{re * inv, im * inv};
  };
  for (int f = 0; f < 3; ++f) {
    const double re = own[2 * f], im = own[2 * f + 1];
    const double norm2 = re * re + im * im;
    const auto [ur, ui] = unit(re, im, norm2);
    double threshold2 = kAbThreshold * kAbThreshold, e = kExp;
    if (norm2 < threshold2) threshold2 = 0, e = 0;
    double wsum = kKernel[4], acc_re = kKernel[4] * re, acc_im = kKernel[4] * im, dist_acc = 0;
    int j = 0;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx, ++j) {
        if (dx == 0 && dy == 0) continue;
        const std::array<double, 6>& o = phasors[static_cast<size_t>(y + dy) * w + x + dx];
        const double ore = o[2 * f], oim = o[2 * f + 1];
        const double onorm2 = ore * ore + oim * oim;
        if (onorm2 < threshold2) continue;
        const auto [vr, vi] = unit(ore, oim, onorm2);
        const double dist = 0.5 * (1.0 - (vr * ur + vi * ui));
        const double weight = kKernel[j] * std::exp(-kLog2E * e * dist);
        dist_acc += dist;
        acc_re += weight * ore;
        acc_im += weight * oim;
        wsum += weight;
      }
    *max_edge_ok = *max_edge_ok && dist_acc < kMaxEdge;
    out[f] = {acc_re / wsum, acc_im / wsum};
  }
  return out;
}

// FibreTransmittance per |fibre tangent . ray| in [0, 1], linearly
// interpolated from kTransmittanceSteps + 1 samples.
constexpr int kTransmittanceSteps = 64;
struct TransmittanceTable {
  std::array<float, kTransmittanceSteps + 2> value{};  // one padding entry
  float At(float sin_theta) const {
    const float u = std::min(std::abs(sin_theta), 1.0f) * kTransmittanceSteps;
    const int i = static_cast<int>(u);
    const float f = u - static_cast<float>(i);
    return value[i] + f * (value[i + 1] - value[i]);
  }
};

// Sub-rays whose remaining share of the light is below this stop (the rest of
// their returns could move a pixel's phasor by < 1 %).
constexpr float kMinThroughput = 0.01f;

}  // namespace

double FibreAbsorptionPerRadius(double ir_reflectance) {
  // Chiang, Bitterli, Tappan and Burley 2016, section 4.2 (pbrt-v3's
  // HairBSDF::SigmaAFromReflectance), beta_n = 0.3.
  constexpr double b = 0.3;
  const double d = 5.969 - 0.215 * b + 2.532 * b * b - 10.73 * std::pow(b, 3) +
                   5.574 * std::pow(b, 4) + 0.245 * std::pow(b, 5);
  const double c = std::clamp(ir_reflectance, 1e-4, 1.0);
  const double x = std::log(c) / d;
  return x * x;
}

double FibreTransmittance(double sigma_a_per_radius, double sin_theta) {
  constexpr double kEta = 1.55;  // keratin (Marschner et al. 2003)
  constexpr int kSteps = 256;
  const double st = std::clamp(std::abs(sin_theta), 0.0, 0.999);
  const double ct = std::sqrt(1.0 - st * st);
  // Refraction out of the normal plane (theta_t) and Bravais' index for the
  // refraction within it.
  const double sin_tt = st / kEta;
  const double cos_tt = std::sqrt(1.0 - sin_tt * sin_tt);
  const double eta_p = std::sqrt(kEta * kEta - st * st) / ct;
  double sum = 0;
  for (int k = 0; k < kSteps; ++k) {
    const double h = (k + 0.5) / kSteps;  // |h|: symmetric about the axis
    const double cos_gi = std::sqrt(1.0 - h * h);
    const double sin_gt = h / eta_p;
    const double cos_gt = std::sqrt(1.0 - sin_gt * sin_gt);
    // Unpolarised Fresnel reflectance at the true incidence angle (cos =
    // cos(theta) cos(gamma_i), as pbrt's FrDielectric is called).
    const double ci = ct * cos_gi;
    const double si = std::sqrt(std::max(0.0, 1.0 - ci * ci));
    const double sr = si / kEta;
    const double cr = std::sqrt(std::max(0.0, 1.0 - sr * sr));
    const double rs = (ci - kEta * cr) / (ci + kEta * cr);
    const double rp = (kEta * ci - cr) / (kEta * ci + cr);
    const double f = 0.5 * (rs * rs + rp * rp);
    sum += (1 - f) * (1 - f) * std::exp(-sigma_a_per_radius * 2.0 * cos_gt / cos_tt);
  }
  return sum / kSteps;
}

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

// std::lround for |x| < 2^62 (the 120 MHz wrap estimate below), without the
// libm call: truncation and the exact remainder, rounding half away from zero.
inline long RoundHalfAway(double x) {
  long t = static_cast<long>(x);
  const double f = x - static_cast<double>(t);  // exact
  t += f >= 0.5 ? 1 : 0;
  t -= f <= -0.5 ? 1 : 0;
  return t;
}

// Floor and ceiling of |x| < 2^31 (no libm call).
inline int FloorInt(double x) {
  const int t = static_cast<int>(x);
  return t - (x < t ? 1 : 0);
}
inline int CeilInt(double x) {
  const int t = static_cast<int>(x);
  return t + (x > t ? 1 : 0);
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
  // The full search: over the 10 x 2 wrap counts (n0, n1) of 80 and 16 MHz
  // (n1 outer), and for each the 120 MHz count nearest the 80 MHz estimate and
  // its two neighbours, the candidate whose unwrapped phase vector lies
  // nearest the line (the first such in that order). visit() gives one
  // pair's best candidate (the first nearest of its three): its squared
  // distance from the line and its projection on it.
  struct Candidate {
    double perp2 = 1e300, proj = 0;
  };
  auto visit = [&](int n0, int n1) {
    Candidate c;
    const double p0 = phase[0] + kTwoPi * n0;
    const double p1 = phase[1] + kTwoPi * n1;
    const double d0 = p0 / k[0];
    long n2 = RoundHalfAway((d0 * k[2] - phase[2]) / kTwoPi);
    n2 = std::clamp<long>(n2, 0, kWraps[2] - 1);
    for (int dn = -1; dn <= 1; ++dn) {
      const long m2 = n2 + dn;
      if (m2 < 0 || m2 >= kWraps[2]) continue;
      const double p2 = phase[2] + kTwoPi * m2;
      const double proj = p0 * u[0] + p1 * u[1] + p2 * u[2];
      const double perp2 = p0 * p0 + p1 * p1 + p2 * p2 - proj * proj;
      if (perp2 < c.perp2) c = {perp2, proj};
    }
    return c;
  };
  // The search is pruned exactly: the distance of (p0, p1) from the line's
  // projection onto those two axes, |p0 w1 - p1 w0| (w the unit direction of
  // (u0, u1)), is a lower bound of the 3D distance (an orthogonal projection
  // never lengthens a distance), so a pair whose bound exceeds the distance of
  // some candidate cannot win. The bound is linear in n0: e(n0, n1) = a +
  // 2 pi (n0 w1 - n1 w0). Per n1, the pair of smallest bound is the rounded
  // root; both are visited and the better sets the threshold, then per n1
  // only the n0 whose bound lies within it (an interval, widened far beyond
  // rounding) are visited, in the full search's order, so the winner (and its
  // tie-breaking) is the full search's, bit for bit (tof_depth_test compares
  // with the full search).
  const double wn = std::sqrt(u[0] * u[0] + u[1] * u[1]);
  const double w0 = u[0] / wn, w1 = u[1] / wn;
  const double a = phase[0] * w1 - phase[1] * w0;
  Candidate best;
  if (!std::isfinite(a)) {  // NaN phasors: the full search
    for (int n1 = 0; n1 < kWraps[1]; ++n1)
      for (int n0 = 0; n0 < kWraps[0]; ++n0) {
        const Candidate c = visit(n0, n1);
        if (c.perp2 < best.perp2) best = c;
      }
  } else {
    const double step0 = kTwoPi * w1;  // e per unit of n0
    auto bound_root = [&](int n1) { return (kTwoPi * n1 * w0 - a) / step0; };  // e = 0
    // Per n1, the pair of smallest bound, visited: the better of the two sets
    // the threshold (both: their bounds are equal up to rounding, as 80 MHz
    // = 5 x 16, but the 3D distances are not).
    int root_n0[kWraps[1]];
    Candidate root_c[kWraps[1]];
    double threshold = 1e300;
    for (int n1 = 0; n1 < kWraps[1]; ++n1) {
      root_n0[n1] =
          static_cast<int>(std::clamp<long>(RoundHalfAway(bound_root(n1)), 0, kWraps[0] - 1));
      root_c[n1] = visit(root_n0[n1], n1);
      threshold = std::min(threshold, root_c[n1].perp2);
    }
    // |e| <= sqrt(threshold + margin): the margin far above the rounding of
    // the squared distances (|p|^2 < 1.3e4, so ~1e-11) and of e (~1e-13).
    const double reach = std::sqrt(std::max(0.0, threshold) + 1e-6) / step0 + 1e-9;
    for (int n1 = 0; n1 < kWraps[1]; ++n1) {
      const double root = bound_root(n1);
      const int lo = std::max(0, CeilInt(root - reach));
      const int hi = std::min(kWraps[0] - 1, FloorInt(root + reach));
      for (int n0 = lo; n0 <= hi; ++n0) {
        const Candidate c = n0 == root_n0[n1] ? root_c[n1] : visit(n0, n1);
        if (c.perp2 < best.perp2) best = c;
      }
    }
  }
  r.dealias_distance_rad = std::sqrt(std::max(0.0, best.perp2));
  r.distance_m = best.proj / knorm;
  const double amax = std::max({r.amplitude[0], r.amplitude[1], r.amplitude[2]});
  // The tolerance is never below 20 deg: below that, no need to compute it.
  r.dealias_ok = r.dealias_distance_rad <= 0.3490659 ||
                 r.dealias_distance_rad <= DealiasTolerance(amax);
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

  std::optional<CameraRays> own_rays;
  const CameraRays& rays =
      CameraRays::SharedOrOwn(view.rays, cam, view.world_from_depth, &own_rays, "RenderDepth: DepthView::rays");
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

  // Amplitude sum per pixel, for the edge filter.
  cv::Mat amp_sum = cv::Mat::zeros(h, w, CV_32FC1);
  cv::Mat raw_depth = cv::Mat::zeros(h, w, CV_32FC1);  // mm, after offset; 0 = invalid
  std::atomic<int64_t> dropped_amp{0}, dropped_dealias{0}, clipped{0}, nrays{0};

  // Each pixel's noisy phasor sums (re, im at 80, 16, 120 MHz), for pass 2.
  std::vector<std::array<double, 6>> phasors(static_cast<size_t>(w) * h,
                                             std::array<double, 6>{});
  // Sub-ray s sits in stratum (s % cols, s / cols) of the pixel.
  std::vector<float> stratum_x(n + 16, 0.0f), stratum_y(n + 16, 0.0f);  // padded: 16-lane reads
  for (int s = 0; s < n; ++s) {
    stratum_x[s] = static_cast<float>(s % cols);
    stratum_y[s] = static_cast<float>(s / cols);
  }
  const float inv_cols = 1.0f / cols, inv_rows = 1.0f / rows;
  const float footprint = static_cast<float>(options.footprint_px);
  const float k8f = static_cast<float>(k8);
  const float lateral = static_cast<float>(options.lateral_jitter_px * noise);
  const double phasor_sigma = options.phasor_noise * noise;
  const float jitter_sigma = static_cast<float>(options.phase_jitter_rad * noise);
  // Fibre transmission (off: the sub-rays stop at their first hit).
  const bool transmit = options.fibre_transmission > 0 && scene.geometry().hair.NumStrands() > 0;
  TransmittanceTable transmittance;
  if (transmit) {
    const double sigma = FibreAbsorptionPerRadius(scene.options().hair.ir_reflectance);
    for (int k = 0; k <= kTransmittanceSteps; ++k)
      transmittance.value[k] = static_cast<float>(
          options.fibre_transmission *
          FibreTransmittance(sigma, static_cast<double>(k) / kTransmittanceSteps));
    transmittance.value[kTransmittanceSteps + 1] = transmittance.value[kTransmittanceSteps];
  }
  // A continuing sub-ray starts this far past the fibre it crossed, along
  // the ray (times 1 / sin of its angle to the fibre: the chord grows as the
  // ray turns along the fibre), so it leaves a round fibre's far side too.
  const float skip = 2.2f * scene.geometry().fibre_radius_m;
  const int max_passes = options.max_fibre_passes;

  ParallelFor(roi.y, roi.y + roi.height, [&](int64_t y) {
    // Lane-wise (structure-of-arrays) state of one packet of sub-rays: the
    // loops over 16 lanes without branches are vectorised.
    alignas(64) float off_x[16], off_y[16];
    alignas(64) float dir_x[16], dir_y[16], dir_z[16];
    ReturnPacket16 ret;
    int64_t local_rays = 0;
    for (int x = roi.x; x < roi.x + roi.width; ++x) {
      const uint64_t pixel = static_cast<uint64_t>(y) * w + x;
      Rng rng(seed, {static_cast<uint64_t>(view.sensor_index), kDepthStream, pixel});
      // The pixel's normals: 0-1 the lateral jitter (this frame's footprint
      // jitters), 2-7 the additive phasor noise, 8-10 the phase jitter.
      alignas(16) float normal[12];
      TwelveNormals(rng, normal);
      const float px = static_cast<float>(x) + normal[0] * lateral;
      const float py = static_cast<float>(y) + normal[1] * lateral;
      // Phasor sums (re, im per frequency): float is ample, the returns carry
      // noise far above its rounding.
      float sum_f[6] = {0, 0, 0, 0, 0, 0};
      for (int base = 0; base < n; base += 16) {
        const int m = std::min(16, n - base);
        // One 64-bit draw per sub-ray (SubRayOffsets).
        uint64_t draws[16] = {};
        rng.NextU64s(draws, m);
        SubRayOffsets(m, draws, &stratum_x[base], &stratum_y[base], inv_cols, inv_rows,
                      footprint, off_x, off_y);
        rays.WorldDirections16(px, py, off_x, off_y, dir_x, dir_y, dir_z);
        scene.IntersectReturns16(m, origin, dir_x, dir_y, dir_z, 0.0f, &ret);
        local_rays += m;
        if (!transmit) {
          AddPacketPhasors(ret, gain, fibre_factor, k8f, nullptr, sum_f);
          continue;
        }
        // Each fibre keeps (1 - T^2) of the light reaching it as its own
        // return; T^2 (through it and back) goes on to what lies behind.
        alignas(64) float weight[16], through[16], tnear[16];
        alignas(16) uint8_t active[16];
        auto pass = [&](const float* reaching) {
          int more = 0;
          for (int k = 0; k < 16; ++k) {
            const float r = reaching != nullptr ? reaching[k] : 1.0f;
            const float c = ret.cosine[k];
            const float tt = ret.hair[k] ? transmittance.At(c) : 0.0f;
            const float t2 = tt * tt;
            weight[k] = r * (1.0f - t2);
            through[k] = r * t2;
            active[k] = k < m && ret.hair[k] && through[k] >= kMinThroughput;
            const float across = std::sqrt(std::max(0.0f, 1.0f - c * c));
            tnear[k] = ret.t[k] + skip / std::max(across, 0.05f);
            more += active[k];
          }
          AddPacketPhasors(ret, gain, fibre_factor, k8f, weight, sum_f);
          return more;
        };
        int more = pass(nullptr);
        for (int p = 0; p < max_passes && more > 0; ++p) {
          scene.IntersectReturnsBeyond16(m, origin, dir_x, dir_y, dir_z, tnear, active, &ret);
          local_rays += more;
          alignas(64) float reaching[16];
          for (int k = 0; k < 16; ++k) reaching[k] = active[k] ? through[k] : 0.0f;
          more = pass(reaching);
        }
      }
      std::array<std::complex<double>, 3> sum;
      for (int f = 0; f < 3; ++f) {
        // Additive phasor noise, then phase jitter (a rotation by cos + i sin).
        const double re = sum_f[2 * f] / n + normal[2 + 2 * f] * phasor_sigma;
        const double im = sum_f[2 * f + 1] / n + normal[3 + 2 * f] * phasor_sigma;
        float rs, rc;
        SinCosF(normal[8 + f] * jitter_sigma, &rs, &rc);
        sum[f] = {re * rc - im * rs, re * rs + im * rc};
      }
      // Noise-free planar depth of the pixel-centre ray (truth).
      {
        const Eigen::Vector3f d = rays.WorldDirection(static_cast<float>(x), static_cast<float>(y));
        float t = 0;
        ++local_rays;
        if (scene.IntersectDistance(origin, d, &t)) {
          const Eigen::Vector3f position = origin + t * d;  // as Intersect's hit record has it
          frame.truth_depth_m.at<float>(y, x) = (depth_rot * (position - origin)).z();
        }
      }
      // The IR image is the unfiltered mean amplitude (libfreenect2's ir_out).
      double asum_raw = 0;
      for (int f = 0; f < 3; ++f) asum_raw += std::sqrt(std::norm(sum[f]));
      frame.ir.at<uint16_t>(y, x) = static_cast<uint16_t>(
          std::min(options.ir_output_scale * asum_raw / 3.0 + 0.5, 65535.0));
      std::array<double, 6>& stored = phasors[pixel];
      for (int f = 0; f < 3; ++f) {
        stored[2 * f] = sum[f].real();
        stored[2 * f + 1] = sum[f].imag();
      }
    }
    nrays += local_rays;
    if (progress) progress->Add(1);
  });

  // Pass 2: libfreenect2's joint bilateral filter of the phasors (optional),
  // the unwrapping and the invalidation. Rows in parallel: each reads the
  // phasors and writes its own row.
  cv::Mat max_edge_failed = cv::Mat::zeros(h, w, CV_8UC1);
  ParallelFor(roi.y, roi.y + roi.height, [&](int64_t y) {
    int64_t local_amp = 0, local_dealias = 0, local_clip = 0;
    for (int x = roi.x; x < roi.x + roi.width; ++x) {
      const size_t pixel = static_cast<size_t>(y) * w + x;
      std::array<std::complex<double>, 3> sum;
      bool edge_ok = true;
      if (options.bilateral_filter) {
        sum = BilateralPhasors(phasors, w, h, x, static_cast<int>(y), &edge_ok);
      } else {
        const std::array<double, 6>& p = phasors[pixel];
        for (int f = 0; f < 3; ++f) sum[f] = {p[2 * f], p[2 * f + 1]};
      }
      const TofResolve r = ResolveTofPhasors(sum);
      const double asum = r.amplitude[0] + r.amplitude[1] + r.amplitude[2];
      const double amin = std::min({r.amplitude[0], r.amplitude[1], r.amplitude[2]});
      amp_sum.at<float>(y, x) = static_cast<float>(asum);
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
      if (!edge_ok) max_edge_failed.at<uint8_t>(y, x) = 1;
    }
    dropped_amp += local_amp;
    dropped_dealias += local_dealias;
    clipped += local_clip;
  });

  // libfreenect2's edge-aware flying-pixel filter (filterPixelStage2 in
  // cpu_depth_packet_processor.cpp and opencl_depth_packet_processor.cl, the
  // constants of depth_packet_processor.cpp): drop a pixel whose 3x3 standard
  // deviation of the amplitude sum is >= 5 % (edge_ab_std_dev_threshold) of
  // the mean, the mean taken as at least 50 (edge_ab_avg_min_value, in the
  // same amplitude units as the 3 / 10 dropout thresholds, not ir.png's), and
  // whose depth is far from both the nearest (> 50 mm) and the farthest
  // (> 30 mm) valid neighbour, the largest difference exceeding 100 mm. So a
  // pixel midway across a 100-200 mm step survives as a flying pixel, as in
  // real frames (docs/simulator.md, "Matching the real sensor").
  // The depth tests come first (cheap, and they drop almost every pixel from
  // consideration); the amplitude spread is computed only where they pass. Rows
  // run in parallel: each reads raw_depth and amp_sum and writes its own row of dropped.
  std::atomic<int64_t> dropped_edge{0};
  cv::Mat dropped = cv::Mat::zeros(h, w, CV_8UC1);  // 1 = removed by the edge filter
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
        const double rel = spread / std::max(s / 9.0, kEdgeAmplitudeFloor);
        if (rel >= 0.05) {
          dropped.at<uint8_t>(y, x) = 1;
          ++local;
        }
      }
      dropped_edge += local;
    });
  }
  int64_t valid = 0;
  for (int y = roi.y; y < roi.y + roi.height; ++y)
    for (int x = roi.x; x < roi.x + roi.width; ++x) {
      const float d = raw_depth.at<float>(y, x);
      if (d > 0 && max_edge_failed.at<uint8_t>(y, x) && !dropped.at<uint8_t>(y, x)) ++dropped_edge;
      if (d > 0 && !dropped.at<uint8_t>(y, x) && !max_edge_failed.at<uint8_t>(y, x)) {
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
