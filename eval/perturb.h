// Realistic perturbations of a strand set, to put a scale on the metrics
// (the truth scored against a jittered copy, a copy with
// strands dropped, a copy cut into pieces). Seeded: strand i draws from
// Rng(seed, {i}), so the result is the same at any thread count.
#pragma once

#include <cstdint>
#include <span>

#include "core/hair.h"

namespace hairlab {

// Smooth positional noise: independent N(0, sigma^2) offsets per axis at knots
// every `correlation_mm` of arc length along each strand, linearly
// interpolated between knots. A point moves by about sigma (rms per axis)
// while the strand stays a smooth curve (white noise per 1 mm sample would
// wreck every tangent, which no reconstruction error looks like).
HairModel JitterStrands(const HairModel& hair, double sigma_mm, double correlation_mm,
                        uint64_t seed);

// Drops each strand with probability `share`.
HairModel DropStrands(const HairModel& hair, double share, uint64_t seed);

// Cuts every strand into consecutive pieces of `piece_mm` arc length (the
// last piece of a strand may be shorter); neighbouring pieces share the
// cut point (taken at an input point: pieces are as long as the input
// sampling allows).
HairModel CutStrands(const HairModel& hair, double piece_mm);

// Keeps only what the sensors see: every run of consecutive points with
// visible[point] != 0 (one flag per point of `hair`, e.g. TruthCapture::visible)
// becomes a strand of its own; runs of fewer than `min_points` are dropped.
// Scored against the truth, it is the ceiling of any method that reconstructs
// the visible surface of the hair exactly (its recall is the share of the
// hair a rig can see at all).
HairModel VisibleRuns(const HairModel& hair, std::span<const uint8_t> visible, int min_points = 2);

}  // namespace hairlab
