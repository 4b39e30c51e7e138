// A hair model: many strands stored as flat arrays (float32 xyz in metres and
// per-strand offsets), with optional per-point radius and color. This is the
// one strand container of hairlab: true strands, reconstructed guides and
// children, and every strand file format read or written.
//
// Strand i holds points [offsets[i], offsets[i + 1]). Point 0 of a strand is
// its root (scalp end) wherever the root is known.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/transform.h"

namespace hairlab {

struct HairModel {
  std::vector<Eigen::Vector3f> points;
  std::vector<int64_t> offsets{0};
  // Optional per-point attributes: empty, or one entry per point.
  std::vector<float> radius;             // metres
  std::vector<Eigen::Vector3f> colors;   // RGB in [0, 1]

  int64_t NumStrands() const { return static_cast<int64_t>(offsets.size()) - 1; }
  int64_t NumPoints() const { return static_cast<int64_t>(points.size()); }
  int64_t StrandSize(int64_t i) const { return offsets[i + 1] - offsets[i]; }
  std::span<const Eigen::Vector3f> Strand(int64_t i) const {
    return {points.data() + offsets[i], static_cast<size_t>(StrandSize(i))};
  }
  std::span<Eigen::Vector3f> MutableStrand(int64_t i) {
    return {points.data() + offsets[i], static_cast<size_t>(StrandSize(i))};
  }
  bool HasRadius() const { return !radius.empty(); }
  bool HasColors() const { return !colors.empty(); }

  void Clear();
  void Reserve(int64_t strands, int64_t points);
  // Appends a strand; `radius`/`colors` must be empty or match `pts` in size,
  // and must be given for every strand once given for one.
  void AddStrand(std::span<const Eigen::Vector3f> pts, std::span<const float> radius = {},
                 std::span<const Eigen::Vector3f> colors = {});
  // Appends all strands of another model (attributes must agree in presence).
  void Append(const HairModel& other);

  Eigen::AlignedBox3f Bounds() const;
  void Transform(const Rigid3& t);
  // Multiplies every coordinate (and radius) by `s`; e.g. 0.001 for mm -> m.
  void Scale(double s);
  // Arc length of each strand, metres.
  std::vector<double> StrandLengths() const;
  double TotalLength() const;

  // Throws Error naming `where` when offsets are not monotone from 0 to the
  // point count, attributes have the wrong size, or a value is not finite.
  void Validate(const std::string& where) const;
};

// Resamples every strand at equal arc length `step` (metres), from the root;
// the last point is the strand's end (the last interval may be shorter).
// Strands shorter than `step` keep their two end points; single-point strands
// are dropped. Attributes are interpolated linearly.
HairModel ResampleByArcLength(const HairModel& hair, double step);

// Unit tangents of a strand at each point (central differences; one-sided at
// the ends); zero for a degenerate strand.
void StrandTangents(std::span<const Eigen::Vector3f> strand, std::vector<Eigen::Vector3f>* tangents);

struct HairStats {
  int64_t strands = 0;
  int64_t points = 0;
  int64_t min_points = 0, max_points = 0;
  double mean_points = 0;
  double min_length_m = 0, median_length_m = 0, mean_length_m = 0, max_length_m = 0;
  double total_length_m = 0;
  Eigen::AlignedBox3f bounds;
};
HairStats ComputeHairStats(const HairModel& hair);

}  // namespace hairlab
