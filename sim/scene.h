// A simulator scene (docs/simulator.md, "Scenes"): the head, the wig, the hair and room
// materials, the lights, the rig of Kinect v2 sensors, the depth (ToF) and color
// sensor-model options, the calibration error to write, an optional
// calibration board, and the seed. Scene files (scenes/*.json) load strictly
// (core/options.h: an unknown key is an error listing the valid keys), and
// relative paths inside them (head.mesh_file, wig.strand_file) resolve against
// the scene file's folder.
//
// World frame: metres, +y up, the head near the origin with the face toward +z
// and x toward the head's left (sim/head.h). Default rig, as in the paper's
// Figure 1: three sensors about 0.8 m from the head, "back" (the reference, at
// -z), "left" (at +x, the head's left) and "right" (at -x), all looking at the
// head. A wall stands 1 m behind the head as the reference sensor sees it (the
// plane z = +1 m, facing -z), a floor at y = -1.25 m (a seated person).
//
// Calibration written into the capture: the reference sensor's pose exact; each
// other sensor's world_from_depth is the true one times a rotation of exactly
// rotation_error_deg about a random axis and a translation of exactly
// translation_error_mm in a random direction (both in the depth frame, so
// RotationDistance and TranslationDistance to the truth equal the configured
// values). Each sensor reads true_depth_offset_mm (+- a per-sensor spread) too far;
// it writes depth_offset_mm = -(its true offset) + N(0, depth_offset_error_mm).
// Every sensor's written intrinsics (focal length, principal point, k1) and
// color_from_depth carry errors of the configured magnitudes
// (CalibrationErrorOptions), drawn from their own stream.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "core/camera.h"
#include "core/options.h"
#include "core/sensor.h"
#include "sim/head.h"
#include "sim/wig.h"

namespace hairlab {

// A diffuse surface: visible albedo (linear RGB) and reflectance at 850 nm (the
// Kinect v2 emitter's wavelength).
struct SurfaceMaterial {
  std::array<double, 3> albedo_rgb{0.6, 0.6, 0.6};
  double ir_reflectance = 0.6;

  template <class V>
  void Fields(V& v) {
    v("albedo_rgb", albedo_rgb, "visible diffuse albedo, linear RGB in [0, 1]");
    v("ir_reflectance", ir_reflectance, "diffuse reflectance at 850 nm, [0, 1]");
  }
  void Check() const;
};

// Hair fibres: Kajiya-Kay diffuse plus two Marschner-style longitudinal lobes
// (the primary R highlight shifted toward the root by the cuticle tilt, and a
// tinted, wider, secondary TRT highlight shifted the other way; Marschner et al.
// 2003: shift -5..-10 deg, width 5..10 deg).
struct HairMaterial {
  // Medium brown (linear RGB): eumelanin-rich hair has albedo ~0.1-0.3 in red.
  std::array<double, 3> albedo_rgb{0.13, 0.07, 0.036};
  double albedo_variation = 0.25;  // per-strand relative spread (strand texture in color)
  // 850 nm: melanin absorbs less than in the visible; dark hair ~0.05, blonde ~0.3.
  double ir_reflectance = 0.12;
  double fibre_radius_m = 40e-6;  // a human fibre's ~40 um
  double highlight_shift_deg = -6.0;  // primary lobe shift (cuticle tilt)
  double highlight_width_deg = 7.0;   // primary lobe longitudinal width
  double primary_strength = 0.35;     // primary (white) lobe weight
  std::array<double, 3> secondary_tint{0.9, 0.6, 0.35};  // secondary (TRT) colour
  double secondary_strength = 0.3;

  template <class V>
  void Fields(V& v) {
    v("albedo_rgb", albedo_rgb, "visible fibre albedo, linear RGB");
    v("albedo_variation", albedo_variation, "relative per-strand albedo spread");
    v("ir_reflectance", ir_reflectance, "fibre reflectance at 850 nm");
    v("fibre_radius_m", fibre_radius_m, "fibre radius, metres (human hair: ~40 um)");
    v("highlight_shift_deg", highlight_shift_deg, "primary highlight shift along the tangent, deg");
    v("highlight_width_deg", highlight_width_deg, "primary highlight width, deg");
    v("primary_strength", primary_strength, "primary highlight weight");
    v("secondary_tint", secondary_tint, "secondary (TRT) highlight colour, linear RGB");
    v("secondary_strength", secondary_strength, "secondary highlight weight");
  }
  void Check() const;
};

struct WallOptions {
  std::array<double, 3> center_m{0, 0, 1.0};
  std::array<double, 3> normal{0, 0, -1};  // the side that faces the head
  double width_m = 5.0;
  double height_m = 3.5;
  SurfaceMaterial material{{0.62, 0.6, 0.56}, 0.75};

  template <class V>
  void Fields(V& v) {
    v("center_m", center_m, "wall centre, metres");
    v("normal", normal, "wall normal (toward the head)");
    v("width_m", width_m, "wall width, metres");
    v("height_m", height_m, "wall height, metres");
    v("material", material, "wall material");
  }
  void Check() const;
};

// A furniture-sized box standing on the floor (a cabinet, a sofa, a desk, a
// monitor on it): five faces (no bottom), turned by yaw_deg about +y.
struct BoxOptions {
  std::array<double, 3> center_m{0, 0, 0};
  std::array<double, 3> size_m{1, 1, 1};  // along x, y, z before the yaw
  double yaw_deg = 0;
  SurfaceMaterial material;

  template <class V>
  void Fields(V& v) {
    v("center_m", center_m, "box centre, metres");
    v("size_m", size_m, "box extent along x, y, z (before the yaw), metres");
    v("yaw_deg", yaw_deg, "rotation about +y, degrees");
    v("material", material, "box material");
  }
  void Check() const;
};

// The furniture of the default closed room, placed where each sensor's view
// of the room holds some of it: a desk and a black monitor behind the head
// (seen by `back`), a dark fabric sofa against the wall the `left` sensor faces,
// a cabinet and a black television against the wall `right` faces. 850 nm
// reflectances: black plastic and screens ~0.04, dark fabric ~0.06, painted or
// veneered wood ~0.5 (the dark clothing's 0.08 as in the real iai_kinect2
// frame, whose dark clothes drop out). These dark surfaces are where a real
// room's depth drops out besides hair and clothes.
std::vector<BoxOptions> DefaultFurniture();

struct RoomOptions {
  bool enabled = true;
  std::vector<WallOptions> walls{WallOptions{}};  // default: 1 m behind the head
  bool floor = true;
  double floor_y_m = -1.25;  // a seated person's head ~1.25 m above the floor
  double floor_size_m = 6.0;
  SurfaceMaterial floor_material{{0.35, 0.3, 0.25}, 0.5};
  // The closed room: `walls` and the floor, plus side walls at x = +-half_width_m,
  // a wall at z = front_z_m (behind the rig's back sensor), a ceiling, and the
  // furniture; the side walls and the ceiling span z from front_z_m to back_z_m
  // (the default wall's plane). A 3.6 x 3.2 m room 2.6 m high: the sensors then
  // see walls 1.8-2.6 m away, as in a living room or lab (the real iai_kinect2
  // frame's room: 1-3.5 m). closed = false is the one-wall room (walls + floor):
  // rays past its edges escape and drop out.
  bool closed = true;
  double half_width_m = 1.8;
  double front_z_m = -2.2;
  double back_z_m = 1.0;
  double ceiling_y_m = 1.35;  // 2.6 m above the default floor
  SurfaceMaterial ceiling_material{{0.8, 0.8, 0.78}, 0.8};
  std::vector<BoxOptions> furniture = DefaultFurniture();
  std::array<double, 3> background_rgb{0.05, 0.05, 0.06};  // radiance where rays escape

  template <class V>
  void Fields(V& v) {
    v("enabled", enabled, "false: no walls or floor");
    v("walls", walls, "wall rectangles");
    v("floor", floor, "add a floor");
    v("floor_y_m", floor_y_m, "floor height, metres");
    v("floor_size_m", floor_size_m, "floor square side, metres");
    v("floor_material", floor_material, "floor material");
    v("closed", closed,
      "close the room: side walls, a front wall, a ceiling and furniture (false: walls + floor)");
    v("half_width_m", half_width_m, "closed room: side walls at x = +- this, metres");
    v("front_z_m", front_z_m, "closed room: the wall behind the rig at this z, metres");
    v("back_z_m", back_z_m, "closed room: side walls and ceiling end at this z, metres");
    v("ceiling_y_m", ceiling_y_m, "closed room: ceiling height, metres");
    v("ceiling_material", ceiling_material, "closed room: ceiling material");
    v("furniture", furniture, "closed room: boxes standing in it");
    v("background_rgb", background_rgb, "color radiance of rays that escape the room");
  }
  void Check() const;
};

struct LightOptions {
  // Key light above and behind-left of the head (toward the sensors), a small
  // area light: shadow rays aim at random points of a disc of key_radius_m.
  std::array<double, 3> key_position_m{0.7, 1.2, -1.0};
  std::array<double, 3> key_rgb{2.6, 2.5, 2.35};  // irradiance at 1 m, linear RGB
  double key_radius_m = 0.05;
  bool shadows = true;
  std::array<double, 3> ambient_rgb{0.16, 0.16, 0.175};  // fill light (uniform)

  template <class V>
  void Fields(V& v) {
    v("key_position_m", key_position_m, "key light position, metres");
    v("key_rgb", key_rgb, "key light irradiance at 1 m (linear RGB)");
    v("key_radius_m", key_radius_m, "key light disc radius (soft shadows), metres");
    v("shadows", shadows, "cast shadow rays toward the key light");
    v("ambient_rgb", ambient_rgb, "fill/ambient light, linear RGB");
  }
  void Check() const;
};

struct SensorPlacement {
  std::string name;
  std::array<double, 3> eye_m{0, 0, -0.8};
  std::array<double, 3> target_m{0, -0.05, 0};
  std::array<double, 3> up{0, 1, 0};

  template <class V>
  void Fields(V& v) {
    v("name", name, "sensor name (a folder of the capture)");
    v("eye_m", eye_m, "depth camera centre, metres");
    v("target_m", target_m, "point the sensor looks at, metres");
    v("up", up, "up direction in the image");
  }
  void Check() const;
};

struct RigOptions {
  std::string reference = "back";
  std::vector<SensorPlacement> sensors{
      {"back", {0.0, 0.0, -0.8}, {0.0, -0.05, 0.0}, {0, 1, 0}},
      {"left", {0.8, 0.0, -0.05}, {0.0, -0.05, -0.02}, {0, 1, 0}},
      {"right", {-0.8, 0.0, -0.05}, {0.0, -0.05, -0.02}, {0, 1, 0}}};
  // Rigid color_from_depth of every sensor. Kinect v2: the color camera sits
  // ~52 mm along the depth camera's +x (docs/references.md: IR->color (-52.0, -0.5,
  // +0.9) mm, the translation of color_from_depth), rotation ~identity.
  std::array<double, 3> color_from_depth_translation_m{-0.0520, -0.0005, 0.0009};
  std::array<double, 3> color_from_depth_rotation_deg{0.0, 0.0, 0.0};  // axis-angle, deg
  // The color camera's lens distortion {k1, k2, p1, p2, k3} (OpenCV's order),
  // rendered through CameraModel::Distort like the depth camera's. Default: the
  // real device's board calibration in ../shared/data/kinect/iai_alberttjc/
  // calib_color.yaml (k1 0.0255, k2 0.0388, p1 0.00092, p2 -0.00198, k3 -0.1312,
  // of horizontally mirrored images: p2 changes sign unmirrored). All zero: a
  // distortion-free color camera (KinectV2Color's factory model).
  std::array<double, 5> color_distortion{0.0255, 0.0388, 0.00092, 0.00198, -0.1312};
  // Rig ablations (experiments): how many sensors, how far. sensor_count N > 0
  // keeps N sensors: the reference plus the first N - 1 others in the order of
  // `sensors` (so 1 = the reference alone, 2 = back + left by default). Each
  // kept sensor keeps its random streams (noise, calibration error) of the full
  // rig, so an N-sensor capture is the full capture minus the dropped sensors.
  int sensor_count = 0;    // 0 = all sensors
  // distance_m > 0 moves every sensor's eye along the line target -> eye to this
  // distance from its target (the paper's rig: ~0.8 m); 0 = as placed.
  double distance_m = 0.0;

  template <class V>
  void Fields(V& v) {
    v("reference", reference, "reference sensor (its pose defines the world frame)");
    v("sensors", sensors, "sensors with their poses");
    v("sensor_count", sensor_count,
      "keep this many sensors: the reference and the first others in order (0: all)");
    v("distance_m", distance_m,
      "move every eye along target->eye to this distance from its target, metres (0: as placed)");
    v("color_from_depth_translation_m", color_from_depth_translation_m,
      "color_from_depth translation, metres");
    v("color_from_depth_rotation_deg", color_from_depth_rotation_deg,
      "color_from_depth rotation (axis-angle vector), degrees");
    v("color_distortion", color_distortion,
      "color camera distortion k1 k2 p1 p2 k3 (all 0: none)");
  }
  void Check() const;
};

// The Kinect v2 time-of-flight model (sim/tof_depth.h has the physics).
struct DepthModelOptions {
  bool enabled = true;
  int sub_rays = 16;  // per pixel, stratified (the specification asks at least 16)
  // Amplitude (libfreenect2 "ab" units) of a Lambertian return: gain * rho * cos / r^2.
  // Chosen so a 0.75-reflectance wall at 1 m gives ~150 per frequency and the
  // 3 / 10 dropout thresholds are reached by dark hair at 0.8 m and by ~0.3
  // reflectance at ~4 m.
  double amplitude_gain = 200.0;
  // Noise, fitted to Fankhauser et al. 2015 sigma_z(z, theta) for a 0.8-reflectance
  // plane (z in {0.7, 1, 2, 3} m x theta in {0, 45, 70} deg: every point within
  // 16 % of the model by a min-max fit of the three terms, tof_depth_test).
  double noise_scale = 1.0;           // multiplies all three noise terms
  double phasor_noise = 0.21;         // additive complex noise per component, ab units
  double phase_jitter_rad = 0.007;    // multiplicative phase noise (a range-independent floor)
  double lateral_jitter_px = 0.29;    // per-frame jitter of the pixel footprint (lateral noise)
  // Side of the square a pixel's sub-rays sample, pixels: the pixel's aperture
  // widened by the lens's blur, so that neighbouring pixels' footprints overlap.
  double footprint_px = 1.0;
  // Invalidation as libfreenect2's cpu_depth_packet_processor.
  double min_amplitude = 3.0;         // smallest per-frequency amplitude
  double min_amplitude_sum = 10.0;    // sum of the three
  bool dealias_check = true;          // inconsistent phase unwrapping -> 0
  bool edge_filter = true;            // libfreenect2's flying-pixel (edge-aware) filter
  // libfreenect2's joint bilateral filter of the phasors and its max-edge test
  // (EnableBilateralFilter, on by default there and so in iai_kinect2's real
  // frames; sim/tof_depth.cc). Off by default here: with it on, ICP's
  // alignment on regress_small goes from 6.2 / 2.4 mm to 8.5 / 18.2 mm (left
  // / right) and guides' F1 at 2 mm/20 deg from 0.428 to 0.409, not yet
  // understood (results/realism). The filter averages the noise over ~9 pixels, so with it on
  // the noise above must be refitted: phasor_noise 0.61, phase_jitter_rad
  // 0.025, lateral_jitter_px 0.4 keep Fankhauser within 0.86-1.18
  // (BilateralNoise in tests/sensor_realism_test.cc).
  bool bilateral_filter = false;
  // Near-infrared transmission through hair fibres (sim/tof_depth.h,
  // FibreTransmittance): each sub-ray that hits a fibre continues past it
  // with this share of the fibre's modelled transmittance, which follows the
  // hair's colour at 850 nm (hair.ir_reflectance: light hair transmits more).
  // 0: opaque fibres. Off by default: the captures of simulator model 8 are
  // made without it; kRecommendedFibreTransmission (sim/tof_depth.h) is the
  // model as the literature gives it (results/realism measures both).
  double fibre_transmission = 0.0;
  int max_fibre_passes = 8;  // fibres a sub-ray may pass (its share after 8 is < 0.01 for brown hair)
  double min_depth_m = 0.5;
  double max_depth_m = 4.5;
  double ir_output_scale = 16.0;      // ir.png = scale * mean amplitude (clamped to 65535)

  template <class V>
  void Fields(V& v) {
    v("enabled", enabled, "false: depth.png and ir.png are all zero");
    v("sub_rays", sub_rays, "sub-rays per depth pixel (stratified; a square number is best)");
    v("amplitude_gain", amplitude_gain, "amplitude of a reflectance-1 head-on return at 1 m");
    v("noise_scale", noise_scale, "multiplies every noise term (0: noise-free)");
    v("phasor_noise", phasor_noise, "additive phasor noise per component (amplitude units)");
    v("phase_jitter_rad", phase_jitter_rad, "multiplicative phase noise, radians");
    v("lateral_jitter_px", lateral_jitter_px, "per-pixel footprint jitter, pixels (sigma)");
    v("footprint_px", footprint_px, "side of the square each pixel's sub-rays sample, pixels");
    v("min_amplitude", min_amplitude, "invalid below this smallest per-frequency amplitude");
    v("min_amplitude_sum", min_amplitude_sum, "invalid below this amplitude sum");
    v("dealias_check", dealias_check, "invalidate inconsistent multi-frequency unwrapping");
    v("edge_filter", edge_filter, "libfreenect2's flying-pixel filter");
    v("bilateral_filter", bilateral_filter,
      "libfreenect2's joint bilateral phasor filter and max-edge test");
    v("fibre_transmission", fibre_transmission,
      "share of a fibre's modelled 850 nm transmittance a sub-ray keeps past it (0: opaque)");
    v("max_fibre_passes", max_fibre_passes, "fibres a sub-ray may pass with transmission on");
    v("min_depth_m", min_depth_m, "clip: nearer is invalid, metres");
    v("max_depth_m", max_depth_m, "clip: farther is invalid, metres");
    v("ir_output_scale", ir_output_scale, "ir.png value per unit of mean amplitude");
  }
  void Check() const;
};

struct ColorModelOptions {
  bool enabled = true;
  int samples_per_pixel = 16;  // where a pixel needs it (the specification asks at least 16)
  bool adaptive = true;        // first pass, then the full count only where needed
  // First pass of adaptive sampling. One sample suffices because the refinement
  // test looks at the 3x3 neighbourhood: flat background (most of a 1920x1080
  // frame) costs one ray (and its shadow ray) per pixel, every hair, board,
  // silhouette and penumbra pixel gets samples_per_pixel more.
  int initial_samples = 1;
  double adaptive_threshold = 0.02;  // radiance spread over the 3x3 first pass that refines
  double exposure = 1.0;
  double noise_sigma = 0.01;    // sensor noise (of full scale, before gamma) per channel
  double shot_noise = 0.004;    // signal-dependent part: sigma^2 += shot_noise * value
  int jpeg_quality = 90;        // the device sends JPEG; ~90 is Kinect-like
  bool write_png = false;       // color.png instead of color.jpg (lossless)

  template <class V>
  void Fields(V& v) {
    v("enabled", enabled, "false: color.jpg is black");
    v("samples_per_pixel", samples_per_pixel, "samples per pixel where needed (stratified)");
    v("adaptive", adaptive, "refine only pixels whose 3x3 first pass disagrees or sees hair");
    v("initial_samples", initial_samples, "first-pass samples of adaptive sampling");
    v("adaptive_threshold", adaptive_threshold, "first-pass spread that triggers refinement");
    v("exposure", exposure, "multiplies radiance before the tone curve");
    v("noise_sigma", noise_sigma, "read noise, fraction of full scale");
    v("shot_noise", shot_noise, "shot-noise variance per unit of signal");
    v("jpeg_quality", jpeg_quality, "JPEG quality of color.jpg");
    v("write_png", write_png, "write color.png (lossless) instead of color.jpg");
  }
  void Check() const;
};

struct TruthOptions {
  bool enabled = true;
  double visibility_tolerance_m = 0.002;  // docs/formats.md: visible within 2 mm

  template <class V>
  void Fields(V& v) {
    v("enabled", enabled, "write truth/ (true strands, rig, images, visibility)");
    v("visibility_tolerance_m", visibility_tolerance_m, "first surface within this of the point");
  }
  void Check() const;
};

struct CalibrationErrorOptions {
  double rotation_error_deg = 1.0;     // ~1 deg on each non-reference sensor, a rough rig
  double translation_error_mm = 10.0;  // ~10 mm, likewise
  double true_depth_offset_mm = 20.0;  // docs/references.md: +13..+25 mm typical
  double depth_offset_spread_mm = 4.0; // per-sensor uniform spread of the true offset
  // Sigma of the written offset's error. The written calibration stands for a
  // board calibration of the rig (`hairlab calibrate`), whose offsets come out within
  // 0.11-0.35 mm of truth (commit 8abf39e: four board captures, simulator
  // model 3): 0.3 mm. An
  // offset error moves a sensor's whole cloud along its rays, which for a
  // head 0.8 m away is a translation along the optical axis to within
  // 0.15 mm: no alignment from depth can see it, and it goes straight into
  // ICP's translation. Default seed 1 (written errors +1.06 / -1.24 / +0.09 mm
  // at 1 mm) gives left / right 3.53 / 1.69 mm after ICP; the same capture
  // with the errors scaled to 0.3 mm 1.22 / 1.58 mm, with the true offsets
  // 1.05 / 0.61 mm. experiments/studies/offset_error.json sweeps it.
  double depth_offset_error_mm = 0.3;
  // Intrinsics and registration as written (every sensor, the reference too;
  // exact magnitudes in random directions, like the pose errors). Factory and
  // board calibrations of one device differ by about 0.2 deg and 2 mm in
  // color_from_depth, 0.3 % in focal length, 1.5 px in principal point and
  // 0.5 px at the image corner through k1 (docs/references.md: factory depth
  // fx 368.10 vs board-calibrated 366.9; principal points of two devices'
  // factory calibrations 0.8-3 px apart; color_from_depth of a stereo board
  // calibration to a few tenths of a degree and a few mm; the k1 figure is
  // the order of a board calibration's RMS reprojection error, as no
  // published repeatability of k1 was found). Off by default: the rig
  // calibration and ICP take the written intrinsics as exact, and with those
  // magnitudes the board calibration of `calibration_board` misses by
  // 0.2-0.3 deg and 5-6 mm and ICP on regress_small by 13-14 mm (1.5-2 mm
  // without), so they stay a study's axis until the reconstruction copes.
  double color_from_depth_rotation_error_deg = 0;    // about a random axis (realistic: 0.2)
  double color_from_depth_translation_error_mm = 0;  // in a random direction (realistic: 2)
  double focal_error = 0;              // relative, sign random per camera, fx and fy alike (0.003)
  double principal_point_error_px = 0; // in a random image direction, per camera (1.5)
  double distortion_error_px = 0;      // k1 moves the image corner this far, px (0.5)

  template <class V>
  void Fields(V& v) {
    v("rotation_error_deg", rotation_error_deg, "written pose rotation error, degrees");
    v("color_from_depth_rotation_error_deg", color_from_depth_rotation_error_deg,
      "written color_from_depth rotation error, degrees");
    v("color_from_depth_translation_error_mm", color_from_depth_translation_error_mm,
      "written color_from_depth translation error, mm");
    v("focal_error", focal_error, "written focal length relative error (both cameras)");
    v("principal_point_error_px", principal_point_error_px,
      "written principal point error, pixels (both cameras)");
    v("distortion_error_px", distortion_error_px,
      "written k1 error as the image corner's displacement, pixels (both cameras)");
    v("translation_error_mm", translation_error_mm, "written pose translation error, mm");
    v("true_depth_offset_mm", true_depth_offset_mm, "sensors read this much too far, mm");
    v("depth_offset_spread_mm", depth_offset_spread_mm, "per-sensor spread of that, +- mm");
    v("depth_offset_error_mm", depth_offset_error_mm, "sigma of the written offset's error, mm");
  }
  void Check() const;
};

// A planar checkerboard pose: the board's centre, a point its printed side
// faces, and a roll about its normal.
struct BoardPose {
  std::array<double, 3> center_m{0, 0, 0};
  std::array<double, 3> facing_m{0, 0, -1};
  double roll_deg = 0.0;

  template <class V>
  void Fields(V& v) {
    v("center_m", center_m, "board centre, metres");
    v("facing_m", facing_m, "point the printed side faces, metres");
    v("roll_deg", roll_deg, "rotation about the board normal, degrees");
  }
  void Check() const;
};

// A checkerboard of (inner_cols + 1) x (inner_rows + 1) squares; each pose makes
// one capture (DIR/00, DIR/01, ...). Board frame: origin at the board's centre,
// x along a row of inner_cols corners, y down the board along inner_rows
// corners, z out of the printed side; BoardCorners() lists the inner corners
// row by row from the one at the most negative x and y. The square at that
// corner's upper left is black (OpenCV's pattern).
struct BoardOptions {
  bool enabled = false;
  int inner_cols = 5;
  int inner_rows = 7;
  double square_m = 0.030;
  double margin_m = 0.03;  // white border around the squares
  SurfaceMaterial white{{0.8, 0.8, 0.78}, 0.8};
  SurfaceMaterial black{{0.03, 0.03, 0.03}, 0.08};
  std::vector<BoardPose> poses;

  template <class V>
  void Fields(V& v) {
    v("enabled", enabled, "add a checkerboard (one capture per pose)");
    v("inner_cols", inner_cols, "inner corners along the board's x");
    v("inner_rows", inner_rows, "inner corners along the board's y");
    v("square_m", square_m, "square side, metres");
    v("margin_m", margin_m, "white margin around the squares, metres");
    v("white", white, "white squares' material");
    v("black", black, "black squares' material");
    v("poses", poses, "board poses, one capture each");
  }
  void Check() const;
};

// How the geometry becomes Embree geometry (sim/embree_scene.h).
struct RenderGeometryOptions {
  // Embree curve type for hair, chosen by measurement (bench_sim_render):
  // "flat_linear" (ray-facing ribbons; fastest), "round_linear".
  std::string hair_curve = "flat_linear";
  // Resample strands for rendering at this arc length (0: the wig's own points).
  double hair_segment_m = 0.0;

  template <class V>
  void Fields(V& v) {
    v("hair_curve", hair_curve, "Embree curve type: flat_linear or round_linear");
    v("hair_segment_m", hair_segment_m, "render segment length, metres (0: as generated)");
  }
  void Check() const;
};

struct SceneOptions {
  std::string name = "scene";
  uint64_t seed = 1;
  bool head_enabled = true;
  HeadOptions head;
  WigOptions wig;
  HairMaterial hair;
  SurfaceMaterial skin{{0.55, 0.38, 0.3}, 0.55};  // light skin; 850 nm reflectance ~0.5-0.6
  // The body's clothes (head.body): a dark sweater, since dark clothes next to
  // dark hair is the hard case. Visible albedo ~0.03 (black knitwear); 850 nm
  // reflectance 0.08, as dark as dark hair, so its depth drops out as the dark
  // clothes of the real iai_kinect2 capture in ../shared/data/kinect do.
  SurfaceMaterial clothing{{0.03, 0.03, 0.035}, 0.08};
  RoomOptions room;
  LightOptions lights;
  RigOptions rig;
  DepthModelOptions depth;
  ColorModelOptions color;
  TruthOptions truth;
  CalibrationErrorOptions calibration;
  BoardOptions board;
  RenderGeometryOptions render;

  template <class V>
  void Fields(V& v) {
    v("name", name, "scene name (goes into capture.json's source)");
    v("seed", seed, "random seed of the wig, the sensors' noise and the calibration error");
    v("head_enabled", head_enabled, "render the head");
    v("head", head, "the head (sim/head.h)");
    v("wig", wig, "the wig (sim/wig.h)");
    v("hair", hair, "hair material");
    v("skin", skin, "skin material");
    v("clothing", clothing, "clothing material of the body (head.body)");
    v("room", room, "walls and floor");
    v("lights", lights, "key and fill light");
    v("rig", rig, "sensors and their poses");
    v("depth", depth, "Kinect v2 depth (ToF) model");
    v("color", color, "Kinect v2 color model");
    v("truth", truth, "ground truth");
    v("calibration", calibration, "calibration error written into the capture");
    v("board", board, "calibration checkerboard");
    v("render", render, "render geometry");
  }
  void Check() const;
};

// A loaded scene: options plus the folder relative paths resolve against.
struct Scene {
  SceneOptions options;
  std::filesystem::path base_dir;
};

// Reads a scene file strictly, then applies `sets` ("dotted.key=value") and checks.
Scene LoadScene(const std::filesystem::path& path, const std::vector<std::string>& sets = {});

// One sensor of the rig, true and as written.
struct SimSensor {
  Sensor truth;    // true world_from_depth and depth_offset_mm (= -true offset)
  Sensor written;  // what capture.json holds
  double true_offset_mm = 0;  // the sensor reads this much too far
  int index = 0;   // index in rig.sensors: its random streams (kept by sensor_count)
};

// The placements rig.sensor_count and rig.distance_m select, in rig order,
// with each one's index in rig.sensors.
std::vector<std::pair<int, SensorPlacement>> ActiveSensorPlacements(const RigOptions& rig);

// Builds the sensors (Kinect v2 factory cameras), their true poses and the
// calibration to write (see the header comment), for the sensors
// ActiveSensorPlacements selects. Deterministic in the seed.
std::vector<SimSensor> BuildRig(const SceneOptions& options);

// The board's world_from_board for a pose.
Rigid3 BoardPoseTransform(const BoardPose& pose);
// The inner corners in the board frame (z = 0), row-major from the top-left.
std::vector<Eigen::Vector3d> BoardCorners(const BoardOptions& board);

}  // namespace hairlab
