// 3D connection analysis (the paper's Section 5.2, Figures 7-9): joining 3D
// strand pieces whose ends meet, first at short distance, then along a cone.
//
// Takes 3D strands, each ordered root (head, c(0)) to tip (tail, c(n)); gives
// the joined strands. For every strand's head (the reference strand) the tail
// of another strand (the target) is sought; a connection puts the target
// before the reference (target tail -> reference head).
//
// Short distance (tail within `short_distance_m` of the head, tangents within
// `short_max_tangent_angle_deg`), with g = head - tail and t the target's tail
// tangent (root-to-tip), the paper's three cases (Figure 7):
//  - overlapped: g . t < 0 (the ends have passed each other): delete
//    `delete_points` (3) points from the reference's head and from the
//    target's tail, then join;
//  - missed: g . t >= 0 but the angle between g and t exceeds
//    `missed_angle_deg` (the target's last points bend away from the head):
//    delete `delete_points` from the target's tail, join;
//  - regular separated: otherwise, join directly.
// The nearest tail wins (the paper: "the strand segment whose tail is the
// closest").
//
// Long distance: a cone with its apex at the reference head A, axis V = the
// head tangent pointing away from the strand (-t_head, where the missing root
// part should be), full apex angle `cone_angle_deg` (30); a tail B is a
// candidate when angle(AB, V) <= cone_angle_deg / 2, it passes the paper's
// angle test angle(AB, V) < `angle_test_deg` (15; with the paper's values the
// two coincide, they stay separate so a sweep can vary each) and |AB| <=
// `long_max_distance_m`. Among candidates the highest weight
//   w = a / (|S_rh - S_tt| + eps_slope) + b / (d + eps_distance)
//       + g / (|K_rh - K_tt| + eps_curvature)
// is connected, where
//  - slope S: the unit tangent at the end (chord over the last `end_points`
//    points, root-to-tip), |S_rh - S_tt| = the angle between the two end
//    tangents in radians;
//  - curvature K: the mean discrete curvature (turning angle between
//    successive chords over the mean chord length, 1/m) over the last
//    `end_points` points; |K_rh - K_tt| the absolute difference, 1/m;
//  - d: |AB| in millimetres.
// A zero difference would make a term infinite: eps_* are added to the
// denominators (options), so a perfect match scores high but finite.
// Connections are made greedily, best first (nearest for short, highest
// weight for long), each head and each tail used once, never closing a cycle.
#pragma once

#include <string>
#include <vector>

#include "core/stage.h"
#include "recon/lift.h"

namespace hairlab {

struct Connect3DOptions {
  bool enabled = true;
  // The paper's short-distance connection (true in configs/paper.json). Off
  // by default: on the nine tune scenes (simulator model 7, seeds 1 and 2)
  // every scene's guides' F1 2mm_20deg rose without it, by 0.004-0.018
  // (mean 0.365 -> 0.377; results/ablations, results/generalization).
  bool short_enabled = false;
  bool long_enabled = true;
  double short_distance_m = 0.006;          // ~4 lifting samples (the paper leaves d open)
  double short_max_tangent_angle_deg = 35;  // ends must run the same way
  double missed_angle_deg = 45;
  int delete_points = 3;                    // the paper's "delete three points"
  // The paper's coefficients (Section 5.2).
  double a = 5.0;
  double b = 40.0;
  double g = 0.5;
  double cone_angle_deg = 30.0;  // the paper's cone (full apex angle)
  double angle_test_deg = 15.0;  // the paper's angle test
  // m; the paper gives no limit. 12 cm (of 3, 8, 12 cm on `default`) gave
  // longer guides at the same precision (results/connect3d_distances).
  double long_max_distance_m = 0.12;
  int end_points = 4;  // points over which slope and curvature are measured
  // Long bridges as cubic Hermite curves sampled every bridge_step_m (0 =
  // the paper's straight chord). Off: the end tangents (chords over 4
  // points) are too noisy to extrapolate over centimetres (F1 2mm_20deg
  // 0.004-0.008 lower on `default` and `wavy`).
  double bridge_step_m = 0.0;
  double eps_slope = 0.01;       // radians
  double eps_distance = 0.1;     // millimetres
  double eps_curvature = 0.1;    // 1/m
  // Bridge support (not in the paper; 0 radius = off, as in
  // configs/paper.json): a long connection is refused when the observed hair
  // along its chord runs another way, so a guide stops there instead of
  // bridging. The chord is sampled every support_step_m (its first and last
  // support_radius_m left out); a sample is observed when another strand
  // (neither of the two joined) has a point within support_radius_m, and it
  // contradicts when none of those points' tangents is within
  // support_max_angle_deg of the chord. More than support_max_contradiction
  // of the observed samples contradicting (and at least two observed):
  // refused, and the head takes its next candidate. On the nine tune scenes
  // (simulator model 7, seeds 1 and 2) 4 mm and 0.6 kept the mean F1
  // 2mm_20deg (0.377 -> 0.378; `wavy` -0.012, `default` and `straight_dark`
  // +0.005 to +0.008) and raised the guides' precision 0.547 -> 0.562 and
  // lowered their mean error 1.64 -> 1.62 mm; 2 mm or 0.3 lowered F1.
  double support_radius_m = 0.004;
  double support_step_m = 0.002;
  double support_max_angle_deg = 30.0;
  double support_max_contradiction = 0.6;
  // Bridges onto the hair (not in the paper; 0 = off): a long bridge is
  // sampled every bridge_snap_step_m (on its Hermite curve when
  // bridge_step_m > 0, else on the chord) and each sample is moved along the
  // normal of the strand points within bridge_snap_radius_m (at least six)
  // onto their plane, the offsets smoothed along the bridge. A chord across
  // a head's curve runs inside the hair (a 12 cm chord of a 10 cm sphere,
  // 2 cm deep); the observed strands around it lie on the hair's surface.
  // Off: on the nine tune scenes (seed 1) radii of 6 and 12 mm lowered the
  // mean error 1.60 -> 1.52-1.56 mm but the mean F1 2mm_20deg 0.382 ->
  // 0.361-0.366 (taking the centroid instead, 0.357-0.359).
  double bridge_snap_radius_m = 0.0;
  double bridge_snap_step_m = 0.002;
  int bridge_snap_smooth = 3;  // offsets averaged over this many samples each side (triangle)

  template <class V>
  void Fields(V& v) {
    v("enabled", enabled, "3D connection");
    v("short_enabled", short_enabled, "short-distance connection");
    v("long_enabled", long_enabled, "long-distance (cone) connection");
    v("short_distance_m", short_distance_m, "short connection: max head-tail distance");
    v("short_max_tangent_angle_deg", short_max_tangent_angle_deg, "short connection: tangent agreement");
    v("missed_angle_deg", missed_angle_deg, "short connection: missed vs regular");
    v("delete_points", delete_points, "points deleted at overlapped/missed ends (paper: 3)");
    v("a", a, "slope coefficient (paper: 5)");
    v("b", b, "distance coefficient (paper: 40; d in mm)");
    v("g", g, "curvature coefficient (paper: 0.5)");
    v("cone_angle_deg", cone_angle_deg, "cone apex angle (paper: 30)");
    v("angle_test_deg", angle_test_deg, "angle test between AB and V (paper: 15)");
    v("long_max_distance_m", long_max_distance_m, "long connection: max head-tail distance");
    v("end_points", end_points, "points used for end slope and curvature");
    v("bridge_step_m", bridge_step_m,
      "long connections: Hermite bridge sample step (0 = straight chord)");
    v("eps_slope", eps_slope, "added to |dS| (radians)");
    v("eps_distance", eps_distance, "added to d (mm)");
    v("eps_curvature", eps_curvature, "added to |dK| (1/m)");
    v("support_radius_m", support_radius_m,
      "long connections: observed hair this close to the chord is checked against it (0: off)");
    v("support_step_m", support_step_m, "long connections: chord sample step of the support check");
    v("support_max_angle_deg", support_max_angle_deg,
      "an observed sample agrees when a nearby tangent is this close to the chord, deg");
    v("support_max_contradiction", support_max_contradiction,
      "refuse a long connection when more of its observed samples contradict it");
    v("bridge_snap_radius_m", bridge_snap_radius_m,
      "long bridges: samples move onto the plane of the strand points this close (0: off)");
    v("bridge_snap_step_m", bridge_snap_step_m, "long bridges: sample step of the snapped bridge");
    v("bridge_snap_smooth", bridge_snap_smooth,
      "long bridges: snap offsets averaged over this many samples each side");
  }
  void Check() const;
};

// End descriptors (exposed for tests and figures).
struct StrandEnd {
  Eigen::Vector3f point;
  Eigen::Vector3f tangent;  // unit, root-to-tip
  double curvature = 0;     // 1/m
};
StrandEnd HeadEnd(const std::vector<Eigen::Vector3f>& s, int end_points);
StrandEnd TailEnd(const std::vector<Eigen::Vector3f>& s, int end_points);

enum class ShortCase { kOverlapped, kMissed, kRegular };
ShortCase ClassifyShort(const StrandEnd& target_tail, const StrandEnd& reference_head,
                        const Connect3DOptions& options);
// Whether the target tail lies in the reference head's cone and passes the angle test.
bool InCone(const StrandEnd& reference_head, const Eigen::Vector3f& target_tail,
            const Connect3DOptions& options);
double ConnectionWeight(const StrandEnd& reference_head, const StrandEnd& target_tail,
                        const Connect3DOptions& options);

struct Connect3DSummary : Summary<Connect3DSummary> {
  Connect3DSummary() : Summary("connect3d") {}
  int64_t strands_in = 0, strands_out = 0;
  // Connections by the paper's cases (Section 5.3).
  int64_t overlapped = 0, missed = 0, regular = 0, long_connections = 0;
  int64_t long_refused = 0;  // long candidates refused by the support check
  template <class V>
  void Fields(V& v) {
    v("strands_in", strands_in, "strands in");
    v("strands_out", strands_out, "strands out");
    v("overlapped", overlapped, "short case: overlapped ends");
    v("missed", missed, "short case: missed ends");
    v("regular", regular, "short case: regular ends");
    v("long", long_connections, "long connections");
    v("long_refused", long_refused, "long candidates refused: the observed hair runs another way");
  }
};

// The inner points of a cubic Hermite bridge from `from` to `to` with unit
// tangents (scaled by the gap), about every `step` (none when the gap is
// shorter than a step).
std::vector<Eigen::Vector3f> HermiteBridge(const Eigen::Vector3f& from, const Eigen::Vector3f& from_tangent,
                                           const Eigen::Vector3f& to, const Eigen::Vector3f& to_tangent,
                                           double step);

Strands3D Connect3D(const Strands3D& strands, const Connect3DOptions& options,
                    Connect3DSummary* summary = nullptr);

}  // namespace hairlab
