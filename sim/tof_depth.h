// The Kinect v2 time-of-flight depth model (docs/simulator.md, "Depth";
// the Kinect v2 facts it meets are in docs/references.md).
//
// Each 512x424 depth pixel integrates `sub_rays` stratified rays over its
// footprint, traced through the distorted depth camera. A sub-ray's first hit
// is one return: amplitude = gain * IR reflectance * shading / r^2 with the
// emitter at the camera (shading = cos(incidence) for surfaces, pi/4 *
// sin(fibre, ray) for a hair fibre, the mean cosine over a cylinder's visible
// half), path length 2r. Rays that slip between 40 um fibres hit fibres behind,
// the head or the wall, so a hair pixel mixes several returns. Per modulation
// frequency (80, 16, 120 MHz) the returns sum as phasors; noise is added to
// each phasor (additive complex noise, so a weak return has a noisy phase, and
// a small phase jitter), the footprint itself jitters laterally, and the phase
// becomes distance by multi-frequency unwrapping: the wrap counts (up to the
// 18.75 m unambiguous range) whose unwrapped phase vector lies nearest the line
// phi_f = 4 pi f d / c, as in libfreenect2, whose perpendicular distance is also
// its de-aliasing confidence test. Before the unwrapping the phasors pass
// libfreenect2's joint bilateral filter (optional; on in libfreenect2, off by
// default here, sim/scene.h): a
// 3x3 average weighted by phase similarity per frequency, which mixes a
// silhouette's foreground and background differently at each frequency, and
// whose max-edge test drops pixels among very different neighbours. Radial distance becomes planar Z, the sensor's
// systematic offset is added, and pixels are invalidated as libfreenect2 does:
// smallest per-frequency amplitude < 3 or sum < 10, inconsistent unwrapping,
// optionally its flying-pixel edge filter, and the 0.5-4.5 m clip. Flying
// pixels at silhouettes and the bias of hair depth into the hair volume are not
// painted on: they come from the phasor sums of mixed returns.
//
// With depth.fibre_transmission > 0 a sub-ray that hits a fibre also
// continues past it (near-infrared transmission, FibreTransmittance below):
// its returns from behind are weighted by the product of T^2 of the fibres in
// front (out and back through each), and each fibre's own return by (1 - T^2),
// so a hair volume too dense to see through still returns its
// hair.ir_reflectance in total while the return's depth spreads into it.
//
// Noise defaults are fitted so that a matte plane of IR reflectance 0.8 follows
// Fankhauser et al. 2015, sigma_z(z, theta) (tof_depth_test checks it).
#pragma once

#include <array>
#include <complex>
#include <cstdint>
#include <memory>

#include <opencv2/core.hpp>

#include "core/progress.h"
#include "sim/embree_scene.h"
#include "sim/scene.h"

namespace hairlab {

inline constexpr std::array<double, 3> kKinectV2FrequenciesHz{80e6, 16e6, 120e6};
inline constexpr double kSpeedOfLight = 299792458.0;

// One depth sensor as the renderer sees it.
struct DepthView {
  CameraModel camera;        // the depth camera (intrinsics and distortion)
  Rigid3 world_from_depth;   // true pose
  double true_offset_mm = 0; // the sensor reads this much too far
  int sensor_index = 0;      // random stream
  // The depth camera's ray table, CameraRays(camera, world_from_depth): a fixed
  // sensor's rays are the same in every frame, so the caller may build it once
  // per sensor and share it (Simulate does, across board poses; so does
  // bench_sim_render, outside its timing). Empty: RenderDepth builds it.
  std::shared_ptr<const CameraRays> rays;
};

struct DepthFrame {
  cv::Mat depth_mm;       // CV_16UC1, 0 = invalid
  cv::Mat ir;             // CV_16UC1 amplitude
  cv::Mat truth_depth_m;  // CV_32FC1, noise-free planar depth of the pixel-centre ray, 0 = none
  int64_t rays = 0;
  int64_t pixels = 0, valid = 0;
  int64_t dropped_amplitude = 0, dropped_dealias = 0, dropped_edge = 0, clipped = 0;
  double seconds = 0;
  std::string BriefReport() const;
};

// The phasor-to-distance step of one pixel (exposed for tests).
struct TofResolve {
  double distance_m = 0;                 // radial, from the unwrapped phases
  std::array<double, 3> amplitude{};     // per frequency
  double dealias_distance_rad = 0;       // distance of the phase vector from the line
  bool dealias_ok = true;
};
TofResolve ResolveTofPhasors(const std::array<std::complex<double>, 3>& phasors);
// libfreenect2's de-aliasing tolerance (radians) for the largest amplitude.
double DealiasTolerance(double max_amplitude);

// Near-infrared transmission through a hair fibre (docs/references.md, "Hair
// fibres at 850 nm"). The fibre's absorption coefficient at 850 nm, per fibre
// radius (pbrt's and d'Eon et al.'s normalisation), from the hair's
// reflectance at 850 nm (hair.ir_reflectance) by Chiang et al. 2016's map from
// a hair colour to its absorption, sigma_a = (ln c / D(beta_n))^2, D the
// quintic in the azimuthal roughness beta_n = 0.3 (pbrt's default), applied
// at one wavelength as pbrt applies it per spectral sample. For the bundled
// colours it gives 0.02 (blonde, 0.4) to 0.28 (dark, 0.045) per radius,
// 0.13 for medium brown (0.12): through the eumelanin absorption of d'Eon et
// al. 2011 (0.419 per radius per unit concentration in red) and melanin's
// lambda^-3.33 fall (Donner and Jensen 2006; Jacques' melanosome fit,
// lambda^-3.48), concentrations 0.2, 2 and 0.9, pbrt's blonde (0.3), dark brown
// (between 1.3 and 8) and brown (1.3).
double FibreAbsorptionPerRadius(double ir_reflectance);
// The share of the light that passes a fibre straight through (Marschner et
// al. 2003's TT path): averaged over the impact parameter h in [-1, 1], the
// Fresnel transmittance in and out, (1 - F)^2 (unpolarised, eta 1.55), times
// exp(-sigma_a 2 cos(gamma_t) / cos(theta_t)), the chord through the fibre in
// radii (pbrt's Ap), with Bravais' index for the azimuthal refraction.
// sin_theta = |fibre tangent . ray| (0: the ray crosses the fibre at right
// angles). At most 0.86 (Fresnel alone); 0.68 for medium brown, 0.51 dark, 0.82 blonde.
double FibreTransmittance(double sigma_a_per_radius, double sin_theta);
// depth.fibre_transmission's recommended value: the model as published.
inline constexpr double kRecommendedFibreTransmission = 1.0;

// Renders one sensor's depth and IR. `roi` (empty: the whole image) limits the
// pixels rendered (tests); the rest stay 0. `progress` gets one unit per row.
DepthFrame RenderDepth(const EmbreeScene& scene, const DepthView& view,
                       const DepthModelOptions& options, uint64_t seed, cv::Rect roi = {},
                       Progress* progress = nullptr);

}  // namespace hairlab
