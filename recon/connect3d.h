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
  template <class V>
  void Fields(V& v) {
    v("strands_in", strands_in, "strands in");
    v("strands_out", strands_out, "strands out");
    v("overlapped", overlapped, "short case: overlapped ends");
    v("missed", missed, "short case: missed ends");
    v("regular", regular, "short case: regular ends");
    v("long", long_connections, "long connections");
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
