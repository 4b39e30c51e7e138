// Interpolated children for strand-file wigs: real density from guide strands.
//
// Artist and captured hair models hold guides (Ruby 4867, Sintel 11,400, some a
// few hundred); a head holds ~100k fibres. Every guide spawns the same number of
// children, chosen so the wig renders `fibres` fibres (guides + children) at the
// physical fibre radius: per guide round(fibres / guides) - 1 (at least 0), or
// `per_guide` when set. The default 90,000 lies in the 60k-120k range of real
// heads for any file with up to 90,000 guides (Ruby: 4867 x 18 = 87,606;
// Sintel full: 11,400 x 8 = 91,200; Bangs_100: 100 x 900 = 90,000); a file with
// more guides renders its guides alone.
//
// A child of guide g (its parent), after Blender's interpolated children and
// TressFX's follow hairs:
//  1. Root: between g's root and its neighbours' roots, (1 - u) r_g + u sum_j e_j r_j
//     over the other parents-1 nearest guide roots of the same layer (strand
//     file), u ~ root_mix * U(0, 1), e ~ normalised Exp(1) draws; then moved
//     along the head's gradient to the same interpolated distance from the
//     scalp as those roots (at least clearance_m), so children fill the scalp
//     between guides instead of a disc around each.
//  2. Shape: c(t) = root + sum_j w_j (g_j(t) - g_j(0)) over its `parents`
//     nearest guide roots of the layer, t the normalised arc length, w_j
//     proportional to 1 / (d_j^2 + (0.5 mm)^2) (Blender's interpolated
//     children follow their nearest parents the same way); the child has
//     its parent's point count and an interpolated length.
//  3. Clumping toward the parent: c(t) += clump * t^clump_shape * (g(t) - c(t)):
//     Blender's positive Clump with its Shape, tips gathering toward the
//     parent as the fibres of a wisp do.
//  4. Per-child noise: an offset noise_m * (a n1(t) + b n2(t)) * t, a, b ~ U(-1, 1),
//     in the parent's parallel-transported frame: TressFX's follow hairs, which
//     offset each follow hair from its guide by U(-r, r) on two perpendicular
//     axes with r = maxRadiusAroundGuideHair; the Ruby asset's own value is
//     1.5 units, i.e. 3.75 mm at its 4 units/cm (ruby_*_hair.tfx header), the
//     default here. hairlab ramps it in from the root (the root spread comes
//     from step 1), as TressFX's tipSeparationFactor spreads follow hairs
//     toward the tips.
//  5. Collision: every point at SignedDistance < clearance_m is pushed out to
//     clearance_m (Head::PushOut): no child enters the head.
// Child j of guide g draws from Rng(seed, {5, g, j}): the same children at any
// thread count.
#pragma once

#include <cstdint>
#include <vector>

#include "core/hair.h"
#include "core/options.h"
#include "sim/head.h"

namespace hairlab {

struct ChildrenOptions {
  bool enabled = true;         // strand-file wigs only; procedural wigs grow every fibre
  int64_t fibres = 90000;      // target of guides + children (real heads: ~100k)
  int64_t per_guide = -1;      // >= 0: children per guide, instead of `fibres`
  int parents = 4;             // guides a child interpolates (3-4: Blender, TressFX)
  double root_mix = 0.5;       // how far toward neighbouring guide roots a root may lie
  double clump = 0.2;          // pull toward the parent at the tip, [0, 1]
  double clump_shape = 1.0;    // pull = clump * t^clump_shape (Blender's clump Shape)
  double noise_m = 0.00375;    // per-child offset at the tip (TressFX maxRadius, Ruby asset)
  double clearance_m = 0.0003; // distance kept from the head (the wig's root offset)

  template <class V>
  void Fields(V& v) {
    v("enabled", enabled, "add interpolated children to strand-file wigs");
    v("fibres", fibres, "target rendered fibres, guides + children (per_guide < 0)");
    v("per_guide", per_guide, "children per guide; < 0: from fibres");
    v("parents", parents, "nearest guides each child interpolates");
    v("root_mix", root_mix, "how far toward neighbouring guides' roots a child root lies, [0, 1]");
    v("clump", clump, "pull toward the parent guide at the tip, [0, 1]");
    v("clump_shape", clump_shape, "clump profile exponent along the strand");
    v("noise_m", noise_m, "per-child offset at the tip, metres (TressFX follow-hair radius)");
    v("clearance_m", clearance_m, "distance children keep from the head, metres");
  }
  void Check() const;
};

// p moved out of the head until its signed distance is at least `clearance`
// (Head::PushOut, repeated where one pass stops short).
Eigen::Vector3f PushOutFully(const Head& head, Eigen::Vector3f p, float clearance);

// Children per guide for `guides` guides (0 when disabled).
int64_t ChildrenPerGuide(const ChildrenOptions& options, int64_t guides);

// The children of `guides` (point 0 = root, world frame), ordered guide by
// guide; `layer[i]` is guide i's strand file (children interpolate within a
// layer); `parent`, when given, receives each child's guide index.
HairModel MakeChildren(const HairModel& guides, const std::vector<int32_t>& layer,
                       const ChildrenOptions& options, const Head& head, uint64_t seed,
                       std::vector<int64_t>* parent = nullptr);

}  // namespace hairlab
