// Procedural hairstyles of the wig generator (sim/wig.h): the styles whose
// strands cross one another, as real hair does. The plain procedural wig
// combs every strand of a wisp the same way, so neighbouring fibres are
// parallel (the true orientation map agrees with its own 2 px smoothing to
// 0.2-0.3 deg); artist-made styles measure 2.0-6.5 deg (eval/difficulty.h).
// Each style here adds geometry that makes strands cross, never direction
// noise:
//
//  - "side_swept": a side parting at parting_x_m; the strands rooted above
//    sweep_min_height are swept, on the parting's far side across the crown
//    (a tangent flow toward -x and back), on its near side back behind the
//    ear, held over sweep_length_m of arc, then fall: they lie over the hair
//    rooted below them and cross it. The sweep turns by sweep_fan_deg from
//    the front of the parting to its back. Swept hair lies in wisps that
//    each take the sweep their own way: a wisp's hold is drawn around
//    sweep_length_m (sweep_length_spread) and its sweep turned by its own
//    angle (sweep_wisp_deg, a normal draw), its strands' holds spread by a
//    tenth of that around the wisp's, so wisps leave the sweep at different
//    places and directions and fall across one another.
//  - "layered": the scalp in layers by root height (VolumeOffset's height
//    share, boundaries jittered per strand), each layer with its length
//    (layer_lengths_m, top first) and its flow turned by layer_angle_deg
//    around the head's normal, alternately one way and the other (the lowest
//    layer by half), over layer_hold_m of arc: each layer lies over and
//    across the one below, its ends scattered over the lower layer.
//  - "ponytail": every strand runs over the scalp to a tie behind the head
//    (tie_back_deg from the top toward the back, tie_radius_m), converging
//    from all around (strands from the front, top and sides stack over one
//    another at different angles), and below the tie the tail falls, its
//    strands fanning by up to tail_spread_deg and wound around its axis at
//    tail_twist_deg (a twisted tail: its near side crosses its far side).
//    Each strand has its slot in the band: a point of the tie's disc (across
//    the tail's axis) on the side it arrives from, give or take 45 deg
//    around the band (a normal draw), at a radius whose square is uniform
//    (the disc filled evenly), as a gathering hand keeps the hair from each
//    side on that side; neighbouring strands converge on slots apart, so
//    they cross at small angles on the way. Over the scalp the strand heads for the
//    slot along the head's surface; within tie_guide_m of it the gathering
//    hand leads it straight in (the step turns toward the slot by a weight
//    growing from 0 at tie_guide_m to 1 at a third of it: the band bends
//    hair sharply), so every strand long enough passes through the band.
//  - "messy": wisps that cross (below) and a flyaway_share of strands that
//    leave the hair surface (flyaway_lift_deg, little gravity) and arc over
//    the others, each on its own turn.
//
// In every style each wisp's flow is turned around the head's normal by its
// own angle (wisp_turn_deg, a normal draw per wisp) over its first
// turn_length_m of arc: neighbouring wisps lie across one another, as the
// wisps of real hair do, instead of side by side (a ponytail's turn again
// below the tie, around the tail's surface normal). And a stray_share of the
// strands (not the flyaways) are strays: fibres that left their wisp in the
// combing, not clumped into it, each turned by its own angle (stray_turn_deg,
// a normal draw) over its own arc (turn_length_m times 0.5-1.5), so single
// fibres cross the wisps they lie on at small angles, as in real hair
// (where neighbouring fibres are never all parallel).
//
// Draws: per strand from Rng(seed, {5, strand}), per wisp from
// Rng(seed, {6, wisp}); "none" draws nothing, so the plain wig is unchanged.
#pragma once

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "sim/head.h"

namespace hairlab {

// Geometry shared by the wig generator (sim/wig.cc) and its styles.
namespace wig_geometry {

// Hermite smooth step: 0 at e0, 1 at e1 (either order), smooth between.
inline float SmoothStep(float e0, float e1, float x) {
  const float t = std::clamp((x - e0) / (e1 - e0), 0.0f, 1.0f);
  return t * t * (3 - 2 * t);
}

// The part of v tangent to the plane of unit normal n.
inline Eigen::Vector3f Tangential(const Eigen::Vector3f& v, const Eigen::Vector3f& n) {
  return v - v.dot(n) * n;
}

}  // namespace wig_geometry

struct WigStyleOptions {
  std::string kind = "none";  // none, side_swept, layered, ponytail, messy

  // side_swept (the parting is WigOptions::parting_x_m, on the head's left at > 0)
  double sweep_length_m = 0.12;      // arc over which a swept strand holds the sweep
  double sweep_length_spread = 0.4;  // relative per-strand spread (uniform +-) of that hold
  double sweep_back_deg = 30.0;      // the sweep's turn from straight across toward the back
  double sweep_strength = 3.0;       // weight of the sweep against gravity
  double sweep_min_height = 0.45;    // swept roots: root height share (0 nape .. 1 top) above this
  double sweep_fan_deg = 30.0;       // sweep turn between the front and the back of the parting
  double sweep_wisp_deg = 12.0;      // sd of a swept wisp's own sweep turn (wisps cross by ~this)

  // layered
  std::vector<double> layer_lengths_m{0.13, 0.21, 0.32};  // fibre length per layer, top first
  double layer_angle_deg = 30.0;      // flow turn of a layer (the lowest: half), degrees
  double layer_jitter = 0.06;         // per-strand jitter of the layer boundaries (height share)
  double layer_length_sigma_m = 0.02; // per-strand spread of a layer's length
  double layer_hold_m = 0.10;         // arc over which a layer's turned flow holds

  // ponytail
  double tie_back_deg = 95.0;     // tie: angle on the head from the top toward the back, degrees
  double tie_radius_m = 0.012;    // radius of the gathered bundle at the tie
  double tie_pull = 4.0;          // weight of the pull toward the tie against gravity
  double tail_spread_deg = 10.0;  // fan of the tail's strands below the tie, degrees
  double tail_lift_m = 0.04;      // arc below the tie over which the tail leaves the head
  double tail_twist_deg = 20.0;   // helix angle of the tail's strands around its axis
  double tie_guide_m = 0.03;      // distance from its slot within which a strand is led in (~a hand)
  // Standard deviation of a slot's angle around the band from the side its
  // strand arrives from: neighbouring strands converge on slots apart, so they
  // cross at small angles on the way (0: every strand takes the slot it
  // arrives at, and none cross). With 45 the ponytail scene's truth
  // incoherence is 2.3-2.7 deg per view, within artist-made hair's 2.0-6.5
  // (scenes/README.md).
  double slot_jitter_deg = 45.0;

  // every style: wisps that cross one another
  double wisp_turn_deg = 25.0;    // standard deviation of a wisp's flow turn, degrees
  double turn_length_m = 0.12;    // arc over which that turn holds
  // Strays: 0.2 (one fibre in five out of its wisp) and 15 deg bring every
  // procedural style scene into the 2.0-6.5 deg truth incoherence of
  // artist-made hair (scenes/README.md), which wisp turns alone do not.
  double stray_share = 0.2;       // share of strands that are strays (not clumped, own turn)
  double stray_turn_deg = 15.0;   // standard deviation of a stray's own flow turn, degrees

  // messy
  double flyaway_share = 0.08;    // share of strands that leave the hair surface
  double flyaway_lift_deg = 40.0; // their root lift above the scalp, degrees
  double flyaway_gravity = 0.25;  // their weight of gravity (of WigOptions::gravity)

  template <class V>
  void Fields(V& v) {
    v("kind", kind, "none, side_swept, layered, ponytail or messy");
    v("sweep_length_m", sweep_length_m, "side_swept: arc a swept strand holds the sweep, m");
    v("sweep_length_spread", sweep_length_spread,
      "side_swept: relative per-strand spread of that arc, [0, 1)");
    v("sweep_back_deg", sweep_back_deg, "side_swept: sweep direction's turn toward the back, deg");
    v("sweep_strength", sweep_strength, "side_swept: weight of the sweep against gravity");
    v("sweep_min_height", sweep_min_height,
      "side_swept: roots above this height share (0 nape, 1 top) are swept");
    v("sweep_fan_deg", sweep_fan_deg,
      "side_swept: turn of the sweep from the parting's front to its back, deg");
    v("sweep_wisp_deg", sweep_wisp_deg,
      "side_swept: standard deviation of a swept wisp's own sweep turn, deg");
    v("layer_lengths_m", layer_lengths_m, "layered: fibre length per layer, top layer first, m");
    v("layer_angle_deg", layer_angle_deg, "layered: flow turn of a layer (the lowest: half), deg");
    v("layer_jitter", layer_jitter, "layered: per-strand jitter of the layer boundaries");
    v("layer_length_sigma_m", layer_length_sigma_m, "layered: spread of a layer's length, m");
    v("layer_hold_m", layer_hold_m, "layered: arc over which a layer's turned flow holds, m");
    v("tie_back_deg", tie_back_deg, "ponytail: tie position, degrees from the top to the back");
    v("tie_radius_m", tie_radius_m, "ponytail: radius of the bundle at the tie, m");
    v("tie_pull", tie_pull, "ponytail: weight of the pull toward the tie");
    v("tail_spread_deg", tail_spread_deg, "ponytail: fan of the tail below the tie, deg");
    v("tail_lift_m", tail_lift_m, "ponytail: arc below the tie over which the tail leaves, m");
    v("tail_twist_deg", tail_twist_deg, "ponytail: helix angle of the tail's strands, deg");
    v("tie_guide_m", tie_guide_m,
      "ponytail: distance from its slot in the tie within which a strand is led in, m");
    v("slot_jitter_deg", slot_jitter_deg,
      "ponytail: standard deviation of a slot's angle around the band from the strand's side, deg");
    v("wisp_turn_deg", wisp_turn_deg, "standard deviation of a wisp's flow turn, deg (0: none)");
    v("turn_length_m", turn_length_m, "arc over which a wisp's turn holds, m");
    v("stray_share", stray_share, "share of strands that are strays (not clumped, own turn)");
    v("stray_turn_deg", stray_turn_deg, "standard deviation of a stray's flow turn, deg");
    v("flyaway_share", flyaway_share, "messy: share of strands that leave the hair surface");
    v("flyaway_lift_deg", flyaway_lift_deg, "messy: root lift of a flyaway, deg");
    v("flyaway_gravity", flyaway_gravity, "messy: a flyaway's share of the gravity");
  }
  void Check() const;
  bool active() const { return kind != "none"; }
};

// One strand's draws of its style.
struct StrandStyle {
  int layer = 0;            // layered: 0 = top
  float hold_m = 0;         // arc over which the style's flow holds
  float turn_rad = 0;       // flow turn around the head normal (sweep fan, layer)
  float wisp_turn_rad = 0;  // the wisp's (or a flyaway's own) flow turn
  float wisp_hold_m = 0;    // arc over which that turn holds
  float length_m = -1;      // > 0: the strand's length (layered)
  bool swept = false;       // side_swept: a swept strand
  bool flyaway = false;     // messy
  bool stray = false;       // a stray: not clumped, its own turn
  float lift_rad = -1;      // >= 0: root lift (flyaways)
  float gravity_scale = 1;  // of WigOptions::gravity
  Eigen::Vector3f fan = Eigen::Vector3f::Zero();   // ponytail: the tail's fan direction
  Eigen::Vector3f slot = Eigen::Vector3f::Zero();  // ponytail: its place in the tie, from the tie
};

// Strands of different groups (layers; swept or not; flyaways; strays, each
// its own) are not clumped into one wisp: their crossing is the style.
inline int StyleGroup(const StrandStyle& s) {
  return 8 * s.layer + 4 * static_cast<int>(s.stray) + 2 * static_cast<int>(s.swept) +
         static_cast<int>(s.flyaway);
}

// The state of one strand while it grows (ponytail: whether it reached the
// tie, and its last point, from which the next step is led to its slot).
struct StyleGrowth {
  bool tied = false;
  float tied_at_m = 0;
  bool has_last = false;
  Eigen::Vector3f last = Eigen::Vector3f::Zero();
};

// The field of a style on one head (read-only while strands grow).
class StyleField {
 public:
  StyleField(const WigStyleOptions& style, const Head& head, double parting_x_m,
             float crown_height_low_y);

  bool active() const { return o_.active(); }
  // Root height share of a scalp point: 0 at the nape hairline, 1 at the top.
  float HeightShare(const Eigen::Vector3f& p) const;
  // The style's combing direction at p (unit, tangent to normal n), from the
  // plain wig's `comb` there.
  Eigen::Vector3f Comb(const Eigen::Vector3f& p, const Eigen::Vector3f& n,
                       const Eigen::Vector3f& comb) const;
  StrandStyle Draw(uint64_t seed, int64_t strand, int32_t wisp, const ScalpPoint& root) const;
  // Adds the style's pull to a growth target at arc length s; `normal` is the
  // head's normal near p.
  void Steer(const StrandStyle& strand, StyleGrowth* growth, const Eigen::Vector3f& p, float s,
             const Eigen::Vector3f& normal, Eigen::Vector3f* target) const;
  // Where a step may go (ponytail: led into its slot, then held by the
  // band); q is the new point at arc length s. Called after every step.
  void Constrain(const StrandStyle& strand, StyleGrowth* growth, float s,
                 Eigen::Vector3f* q) const;
  const Eigen::Vector3f& tie() const { return tie_; }

 private:
  Eigen::Vector3f TurnAround(const Eigen::Vector3f& v, const Eigen::Vector3f& n,
                             float angle) const;
  const WigStyleOptions& o_;
  const Head& head_;
  float parting_x_ = 0;
  float low_y_ = 0;
  Eigen::Vector3f tie_ = Eigen::Vector3f::Zero();
  Eigen::Vector3f tail_dir_ = -Eigen::Vector3f::UnitY();
};

}  // namespace hairlab
