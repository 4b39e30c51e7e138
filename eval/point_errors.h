// Per-point errors of a predicted strand set against the true strands: for
// every point of the prediction (each point of guides.hair, in file order),
// its distance to the nearest true sample (mm), the angle between its tangent
// and that sample's tangent (deg), and the strand it belongs to. This is the
// strand metrics' own query (eval/point_matcher.h, against the truth prepared
// in eval/strand_metrics.h) run at the prediction's points instead of at its
// 1 mm resamples, so that the values map one to one onto the strand file a
// user opens (Blender, the report's 3D view).
//
// `hairlab evaluate ... --errors FILE.ply` writes them as a PLY in the strand
// convention of core/hair_io.h (element vertex, then element strand with
// nsegs), so the file is itself a strand file every hairlab reader opens; the
// vertex element carries, beside x y z (metres, the truth's world frame):
//
//   error_mm            float  distance to the nearest true sample
//   angle_deg           float  undirected tangent angle to it, [0, 90]
//   directed_angle_deg  float  root-to-tip tangent angle to it, [0, 180]
//   strand              int    index of the point's strand in the scored file
//   true_strand         int    index of the nearest true sample's strand
//   matched             uchar  bit k: matched at kMatchThresholds[k]
//                              (2mm_20deg, 3mm_30deg, 4mm_40deg, 4mm_90deg)
//
// `matched` is the test precision counts (some true sample within d whose
// angle is below theta), which need not be the nearest sample. The angles are
// NaN at a point without a tangent (a single-point or zero-length strand).
// Strands without points are not written; `strand` keeps the input indices.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

#include "core/hair.h"
#include "eval/strand_metrics.h"

namespace hairlab {

struct PointErrors {
  HairModel points;  // the scored strands (geometry only)
  std::vector<float> error_mm;
  std::vector<float> angle_deg;
  std::vector<float> directed_angle_deg;
  std::vector<int32_t> strand;
  std::vector<int32_t> true_strand;
  std::vector<uint8_t> matched;
};

// One entry per point of `pred` (world frame, metres). Throws Error when the
// truth has no sample (cannot happen for a prepared truth).
PointErrors ComputePointErrors(const HairModel& pred, const StrandMetricsTruth& truth);

// Binary little-endian PLY, written atomically.
void WritePointErrors(const std::filesystem::path& path, const PointErrors& errors);
// Reads a file WritePointErrors wrote (any PLY format); throws Error naming
// the file when a property is missing or the counts disagree.
PointErrors ReadPointErrors(const std::filesystem::path& path);

}  // namespace hairlab
