// Child strands around the guides (the paper's Section 5.2, Figure 10: "a
// particle system can be used to create a number of child hair strands
// surrounding each guide hair strand"; children "are colored according to the
// exact location where they are emitted").
//
// Takes the guides (world frame, root first) and the hair volume (the merged,
// aligned, colored point clouds; the paper uses the clouds as the volume);
// gives the children. Each child follows its guide at an offset in the
// guide's normal plane, drawn uniformly in a disc of radius `spread_m` at the
// root; `clumping` draws the offset toward the guide along the strand (0 =
// parallel, 1 = meets the guide at the tip); `noise_m` jitters each point.
// A child point outside the volume (no cloud point within `volume_tolerance_m`,
// tested on a voxel grid) has its offset halved until it is inside (at zero
// it lies on the guide). Colors: the mean color of the cloud points the
// color cameras saw in the voxel where a child point is emitted, else the
// nearest colored voxel along its guide, else grey. One Rng stream per child.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/hair.h"
#include "core/stage.h"
#include "recon/lift.h"

namespace hairlab {

struct ChildOptions {
  bool enabled = true;
  int count_per_guide = 8;
  double spread_m = 0.004;
  double clumping = 0.4;
  double noise_m = 0.0003;
  double volume_tolerance_m = 0.005;
  double voxel_m = 0.005;  // hair volume / color grid cell (= the tolerance: 27 cells a test)
  uint64_t seed = 1;

  template <class V>
  void Fields(V& v) {
    v("enabled", enabled, "child strands around every guide");
    v("count_per_guide", count_per_guide, "children per guide (density)");
    v("spread_m", spread_m, "root offset radius of children");
    v("clumping", clumping, "0 = parallel to the guide, 1 = meets it at the tip");
    v("noise_m", noise_m, "per-point jitter");
    v("volume_tolerance_m", volume_tolerance_m, "children stay this close to the clouds");
    v("voxel_m", voxel_m, "voxel of the volume and color grid");
    v("seed", seed, "random seed (one stream per child)");
  }
  void Check() const;
};

// The hair volume: occupied voxels of the merged cloud with mean colors.
class HairVolume {
 public:
  HairVolume(const std::vector<Eigen::Vector3f>& points, const std::vector<Eigen::Vector3f>& colors,
             const std::vector<uint8_t>& colored, double voxel_m, double tolerance_m);
  // Within the tolerance of some cloud point (voxel approximation).
  bool Inside(const Eigen::Vector3f& p) const;
  // Mean color of the colored cloud points in p's voxel (or its neighbours).
  bool Color(const Eigen::Vector3f& p, Eigen::Vector3f* rgb) const;

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

struct ChildSummary : Summary<ChildSummary> {
  ChildSummary() : Summary("children") {}
  int64_t children = 0;        // child strands grown
  int64_t points = 0;          // their points
  int64_t pulled_in = 0;       // child points pulled back into the hair volume
  int64_t colored_points = 0;  // child points colored from the volume
  template <class V>
  void Fields(V& v) {
    v("children", children, "child strands grown");
    v("points", points, "child points");
    v("pulled_in", pulled_in, "points pulled into the hair volume");
    v("colored_points", colored_points, "points colored from the volume");
  }
};

// Colors every guide point from the volume (grey where unknown).
std::vector<Eigen::Vector3f> ColorStrand(const std::vector<Eigen::Vector3f>& points,
                                         const HairVolume& volume);

// The full model: the guides first (in order), then their children.
HairModel GrowChildren(const Strands3D& guides, const HairVolume& volume,
                       const ChildOptions& options, ChildSummary* summary = nullptr);

}  // namespace hairlab
