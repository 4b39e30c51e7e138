// A synthetic wig dense like real hair, shared by the eval benchmarks:
// `strands` strands of `points_per_strand` points `step_m` apart, rooted on the
// upper half of a 10 cm sphere, leaving along the scalp normal and bending
// down under gravity over the head, lying on a hair layer 2 to 20 mm thick.
// Deterministic (seeded per strand).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#include "core/hair.h"
#include "core/rng.h"

namespace hairlab {

inline HairModel DenseWig(int strands, int points_per_strand, double step_m) {
  HairModel hair;
  hair.Reserve(strands, int64_t{strands} * points_per_strand);
  const double radius = 0.1;
  std::vector<Eigen::Vector3f> pts;
  for (int s = 0; s < strands; ++s) {
    Rng rng(7, {static_cast<uint64_t>(s)});
    // Uniform on the upper half sphere (y > 0.2 R).
    const double y = rng.Uniform(0.2, 1.0);
    const double phi = rng.Uniform(0, 2 * std::numbers::pi);
    const double r = std::sqrt(1 - y * y);
    const Eigen::Vector3d n(r * std::cos(phi), y, r * std::sin(phi));
    Eigen::Vector3d p = n * radius;
    pts.clear();
    const double lift = radius + rng.Uniform(0.002, 0.02);  // hair layer thickness
    for (int k = 0; k < points_per_strand; ++k) {
      pts.push_back(p.cast<float>());
      const double w = std::min(1.0, k * step_m / 0.03);
      Eigen::Vector3d d = (1 - w) * n + w * Eigen::Vector3d(0, -1, 0);
      p += d.normalized() * step_m;
      // Lie on the hair layer around the head, not through it.
      if (p.norm() < lift) p = p.normalized() * lift;
    }
    hair.AddStrand(pts);
  }
  return hair;
}

}  // namespace hairlab
