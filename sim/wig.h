// The wig generator: true hair strands on a head (docs/simulator.md, "Wigs").
// The paper captures real hair; this makes the synthetic ground truth whose
// strands and wisps eval scores reconstructions against.
//
// Procedural wig (strand_file empty):
//  1. Roots: num_strands (or density_per_cm2 * scalp area) points, area-uniform on
//     the head's scalp (Head::SampleScalp), root i from Rng(seed, {1, i}).
//  2. Wisps: k = ceil(strands / wisp_size) clusters by k-means on the roots
//     (see "Wisp ids" below); each wisp's centre strand is its member whose root
//     is closest to the wisp's root centroid.
//  3. Growth of each strand's axis as a chain of segment_length_m steps from the
//     root: the direction starts from the combing field tilted root_lift_deg off
//     the scalp, and relaxes each step toward
//        target = normalize(comb(p) * exp(-s / comb_length_m) + gravity * (-y) + face(p))
//     with d <- normalize(d + (step / bend_length_m) * (target - d)) (bending
//     stiffness: a strand turns toward its target over about bend_length_m), plus a
//     random walk of direction_noise_deg per sqrt(cm). comb(p) is tangent to the
//     head at the nearest surface point: away from the parting line on top,
//     radially out of the crown whorl (twisted by whorl_twist_deg), swept back at
//     the front (front_sweep), otherwise down; face(p) steers strands that enter
//     the space in front of the face sideways and back (face_avoidance), so long
//     hair frames the face instead of covering it. Every step is pushed out of the head
//     to the strand's clearance (collision), which grows from clearance_m at the
//     root by up to volume_thickness_m with the root's height on the scalp (crown
//     strands lie over nape strands: the hair volume has thickness).
//  4. Clumping: a member's axis point at arc length s moves toward the closest
//     point of its wisp centre strand's axis (a lateral pull: the arc length and
//     the tip's place along the wisp stay). The offset from that point is split
//     into its part across the hair layer (out of the head's vertical axis) and
//     along it, pulled by clump_normal_strength and clump_strength times a
//     profile: "tip" (clump_onset_m = 0) (s / L)^clump_power, so
//     strands gather only toward the tips; "wisp" (clump_onset_m > 0)
//     SmoothStep(0, clump_onset_m, s), so a wisp holds together along its whole
//     length as real wisps do. Then soft caps (tanh) bound the offsets by
//     wisp_radius_m along and wisp_thickness_m across the layer. The bundled
//     scenes use the wisp profile with elongated wisps (wisp_elongation): flat
//     ribbons of ~600 strands, ~1-2 cm wide, that a 1080p view resolves (the
//     truth strand-id map then shows one wisp over runs of many pixels along a
//     strand; tools/sim_wisps.cc measures that).
//  5. Wave (a sine of wave_amplitude_m, wave_period_m across the strand, tangent
//     to the hair layer) and curl (a helix of curl_radius_m, curl_period_m around
//     the axis), both ramped in over the first style_ramp_m and phase-locked per
//     wisp (jittered per strand by phase_jitter_rad), then collision again.
//  6. Resampling to equal segments of ~segment_length_m (within [1, 2] mm) over
//     exactly the strand's length: L ~ Normal(length_m, length_sigma_m) clamped to
//     [length_min_m, length_max_m], the arc length of the final (curly) strand
//     (the axis is grown 10% + 1 cm longer than needed, then cut), and a
//     follow-the-leader pass that keeps every segment at that length.
// Point 0 (the root) sits 0.3 mm above the scalp; no point has SignedDistance < 0.
// Every per-strand random choice comes from Rng(seed, {2, strand}); the result is
// identical at any thread count.
//
// Strand-file wig (strand_file or strand_files set; sim/strand_file_wig.h): the
// strands of the files (core/hair_io.h) as guides, placed by world =
// translation + R_xyz(rotation) * (strand_scale * unit * file), roots oriented
// to the end nearer the scalp (orient_roots), points pushed out of the head to
// strand_clearance_m, no growth, plus
// interpolated children for real density (`children`, sim/wig_children.h).
//
// Wisp ids: for both kinds, k-means (Lloyd, kmeans_iterations rounds) on the
// roots, k = ceil(strands / wisp_size). A root's feature is its position and its
// unit root direction times wisp_direction_weight_m (6D), so that roots side by
// side across a parting or a whorl, whose hair flows apart, fall in different
// wisps. With wisp_elongation e > 1 the position's component along the root
// direction is divided by e, so wisps are e times longer along the flow than
// across it: combed down, such a wisp lies as one ribbon of all its strands
// (optically thick, so its strands hide the wisps below it) instead of rows of
// its roots stacked under one another. The root direction is the combing direction at the root for the
// procedural wig, and the unit vector from point 0 to the point ~2 cm along the
// strand for a strand file. Initial centres: k distinct roots drawn with
// Rng(seed, {3}); empty clusters are dropped and the rest renumbered in order,
// so wisp_id[i] is in [0, number of wisps).
// eval scores 2D connections by these ids.
//
// Styles (style.kind, sim/wig_style.h): side_swept, layered, ponytail and
// messy steer the growth of step 3 (their combing field, per-strand pulls,
// layer lengths, the ponytail's tie) so that strands cross; "none" leaves
// every step as above.
//
// Presets (WigPreset): "long_straight" (30 cm), "wavy" (30 cm, 1 cm waves of 5 cm),
// "curly" (25 cm fibre, 8 mm helix of 2.5 cm period), "short" (6.5 cm, combed).
// A scene sets them as JSON with these field names, e.g. curly:
//   {"length_m": 0.25, "curl_radius_m": 0.008, "curl_period_m": 0.025,
//    "clump_strength": 0.7, "volume_thickness_m": 0.02, "bend_length_m": 0.02}
//
// The shared Sintel data (heads/sintel.obj, hair/sintel_hair.tfx, 228 guide
// strands) is in centimetres, face toward +z, y up; with mesh_units = strand_units
// = "cm" and translation (0, -0.335, 0) on both, its top of head is at y = 0.12.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "core/hair.h"
#include "core/options.h"
#include "sim/head.h"
#include "sim/wig_style.h"
#include "sim/wig_children.h"

namespace hairlab {

struct WigOptions {
  bool enabled = true;  // false: no hair (a bald head, for ablations)

  // External strands.
  std::string strand_file;         // empty (and no strand_files): the procedural wig
  std::vector<std::string> strand_files;  // more files of one wig (layers), same placement
  std::string strand_units = "m";  // m, cm, mm
  std::array<double, 3> strand_translation_m{0, 0, 0};
  std::array<double, 3> strand_rotation_deg{0, 0, 0};  // XYZ Euler: R = Rz * Ry * Rx
  double strand_scale = 1.0;
  bool orient_roots = true;
  // Strand files: points nearer the head than this are pushed out to it (artist
  // hair often passes through its bust a little); < 0 keeps the files' points.
  double strand_clearance_m = 0.0003;
  ChildrenOptions children;  // strand-file wigs: interpolated children (real density)

  // Roots.
  int64_t num_strands = 30000;   // used when density_per_cm2 == 0
  double density_per_cm2 = 0.0;  // real scalps: ~150-250 / cm^2 (we default lower)

  // Lengths (fibre arc length).
  double length_m = 0.30;
  double length_sigma_m = 0.015;
  double length_min_m = 0.01;
  double length_max_m = 1.0;
  double segment_length_m = 0.0015;  // the specification's 1-2 mm segments

  // Combing field and dynamics.
  double root_lift_deg = 20.0;       // root direction above the scalp tangent plane
  double parting_x_m = 0.0;          // parting line's x offset from the midline
  double crown_back_deg = 40.0;      // crown whorl: angle from the top toward the back
  double crown_radius_m = 0.04;      // extent of the whorl's radial flow
  double whorl_twist_deg = 30.0;     // twist of the radial flow around the whorl
  double front_sweep = 0.8;          // backward combing at the forehead (0: hair falls forward)
  double face_avoidance = 3.0;       // steering of strands out of the space in front of the face
  double comb_length_m = 0.08;       // arc length over which combing fades
  double gravity = 1.0;              // weight of -y in the target direction
  double bend_length_m = 0.03;       // turning length (bending stiffness)
  double direction_noise_deg = 2.0;  // random walk of the direction, per sqrt(cm)
  double root_noise_deg = 8.0;       // random turn of the root direction

  // Collision and volume.
  double clearance_m = 0.002;         // distance kept from the head
  double volume_thickness_m = 0.012;  // extra clearance for crown strands over nape strands
  double volume_ramp_m = 0.03;        // arc length over which that extra clearance grows in

  // Wisps.
  int64_t wisp_size = 60;  // strands per wisp (k-means k = strands / wisp_size)
  int kmeans_iterations = 8;
  double wisp_direction_weight_m = 0.02;  // root direction's weight in the clustering
  double wisp_elongation = 1.0;           // wisp roots' extent along the flow / across it
  double clump_strength = 0.6;            // pull toward the wisp centre, [0, 1]
  double clump_power = 1.5;               // "tip" profile: pull = strength * (s / L)^power
  double clump_onset_m = 0.0;             // > 0: "wisp" profile, pull grows in over this arc
  double clump_normal_strength = -1;      // pull across the hair layer; < 0: clump_strength
  double wisp_radius_m = 0.0;             // > 0: soft cap of the offset along the layer
  double wisp_thickness_m = 0.0;          // > 0: soft cap of the offset across the layer

  // Wave and curl.
  double wave_amplitude_m = 0.0;
  double wave_period_m = 0.05;
  double curl_radius_m = 0.0;
  double curl_period_m = 0.025;
  double curl_radius_sigma = 0.1;  // relative per-strand spread of the curl radius
  double style_ramp_m = 0.02;      // arc length over which wave and curl grow in
  double phase_jitter_rad = 0.4;   // per-strand phase spread within a wisp

  // A hairstyle whose strands cross (sim/wig_style.h); "none": the plain wig.
  WigStyleOptions style;

  template <class V>
  void Fields(V& v) {
    v("enabled", enabled, "false: no hair");
    v("strand_file", strand_file, "external strand file (core/hair_io.h); empty: procedural");
    v("strand_files", strand_files,
      "more strand files of the same wig (layers), placed as strand_file; children stay within a file");
    v("strand_units", strand_units, "unit of strand_file: m, cm or mm");
    v("strand_translation_m", strand_translation_m, "external strands: translation, metres");
    v("strand_rotation_deg", strand_rotation_deg, "external strands: XYZ Euler rotation, deg");
    v("strand_scale", strand_scale, "external strands: extra scale before rotation");
    v("orient_roots", orient_roots,
      "external strands: reverse strands whose end is nearer the head");
    v("strand_clearance_m", strand_clearance_m,
      "external strands: push points out of the head to this distance, metres (< 0: keep)");
    v("children", children, "strand-file wigs: interpolated children (sim/wig_children.h)");
    v("num_strands", num_strands, "strand count (when density_per_cm2 is 0)");
    v("density_per_cm2", density_per_cm2, "strands per cm^2 of scalp; 0: use num_strands");
    v("length_m", length_m, "mean strand (fibre) length, metres");
    v("length_sigma_m", length_sigma_m, "standard deviation of the length, metres");
    v("length_min_m", length_min_m, "shortest strand, metres");
    v("length_max_m", length_max_m, "longest strand, metres");
    v("segment_length_m", segment_length_m, "segment length, metres (1-2 mm)");
    v("root_lift_deg", root_lift_deg, "root direction's angle above the scalp, degrees");
    v("parting_x_m", parting_x_m, "x of the parting line (0: centre parting), metres");
    v("crown_back_deg", crown_back_deg, "crown whorl position: degrees from the top to the back");
    v("crown_radius_m", crown_radius_m, "radius of the whorl's radial flow, metres");
    v("whorl_twist_deg", whorl_twist_deg, "twist of the flow around the whorl, degrees");
    v("front_sweep", front_sweep, "backward combing at the forehead (0: falls forward)");
    v("face_avoidance", face_avoidance, "steering away from the face (0: hair may cover it)");
    v("comb_length_m", comb_length_m, "arc length over which the combing fades, metres");
    v("gravity", gravity, "weight of gravity in the growth direction");
    v("bend_length_m", bend_length_m, "length over which a strand turns (stiffness), metres");
    v("direction_noise_deg", direction_noise_deg, "direction random walk, degrees per sqrt(cm)");
    v("root_noise_deg", root_noise_deg, "random turn of the root direction, degrees");
    v("clearance_m", clearance_m, "distance strands keep from the head, metres");
    v("volume_thickness_m", volume_thickness_m, "extra clearance of crown over nape strands, m");
    v("volume_ramp_m", volume_ramp_m, "arc length over which the extra clearance grows, metres");
    v("wisp_size", wisp_size, "strands per wisp (k-means on roots)");
    v("kmeans_iterations", kmeans_iterations, "Lloyd iterations of the wisp clustering");
    v("wisp_direction_weight_m", wisp_direction_weight_m,
      "weight (metres) of the root direction in the wisp clustering");
    v("wisp_elongation", wisp_elongation,
      "extent of a wisp's roots along the combing direction over that across it (>= 1)");
    v("clump_strength", clump_strength, "pull toward the wisp centre strand, [0, 1]");
    v("clump_power", clump_power,
      "tip profile (clump_onset_m = 0): pull = strength * (s / L)^power");
    v("clump_onset_m", clump_onset_m,
      "wisp profile (> 0): pull = strength after this arc from the root, metres");
    v("clump_normal_strength", clump_normal_strength,
      "pull toward the wisp centre across the hair layer, [0, 1]; < 0: clump_strength");
    v("wisp_radius_m", wisp_radius_m,
      "soft cap on a strand's offset from its wisp centre along the hair layer, m (0: none)");
    v("wisp_thickness_m", wisp_thickness_m,
      "soft cap on a strand's offset from its wisp centre across the hair layer, m (0: none)");
    v("wave_amplitude_m", wave_amplitude_m, "wave amplitude, metres (0: no wave)");
    v("wave_period_m", wave_period_m, "wave period along the strand, metres");
    v("curl_radius_m", curl_radius_m, "curl helix radius, metres (0: no curl)");
    v("curl_period_m", curl_period_m, "curl helix period along the axis, metres");
    v("curl_radius_sigma", curl_radius_sigma, "relative per-strand spread of the curl radius");
    v("style_ramp_m", style_ramp_m, "arc length over which wave and curl grow in, metres");
    v("phase_jitter_rad", phase_jitter_rad, "per-strand wave/curl phase spread in a wisp, rad");
    v("style", style);
  }
  void Check() const;
  // Whether the wig comes from strand files (strand_file or strand_files).
  bool FromStrandFiles() const { return !strand_file.empty() || !strand_files.empty(); }
};

// Preset styles: "long_straight", "wavy", "curly", "short". Throws on other names.
WigOptions WigPreset(std::string_view name);
std::vector<std::string> WigPresetNames();

struct WigSummary {
  int64_t strands = 0;
  int64_t points = 0;
  int64_t wisps = 0;
  double mean_length_m = 0;
  double seconds = 0;
  std::string BriefReport() const;
};

struct Wig {
  HairModel strands;             // world frame, metres, point 0 = root
  std::vector<int32_t> wisp_id;  // one per strand
  WigSummary summary;
};

Wig GenerateWig(const WigOptions& options, const Head& head, uint64_t seed,
                const std::filesystem::path& base_dir);

// K-means wisp ids of the given roots (the clustering described above);
// `directions` is empty (positions only) or one unit vector per root.
std::vector<int32_t> ClusterRoots(const std::vector<Eigen::Vector3f>& roots,
                                  const std::vector<Eigen::Vector3f>& directions,
                                  double direction_weight_m, int64_t wisp_size, int iterations,
                                  uint64_t seed, double elongation = 1.0);

}  // namespace hairlab
