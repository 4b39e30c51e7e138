// Ground truth that needs rays of its own (docs/simulator.md, "Ground truth"): which
// sensors see each true strand point. The per-pixel truth images come from the
// renders themselves (noise-free depth from sim/tof_depth.h, hair mask,
// orientation and strand id from sim/color_render.h).
//
// A true point is visible from a sensor when it projects into that sensor's
// color image and the first surface along the color camera's ray toward it lies
// within `tolerance_m` of it (docs/formats.md, truth/): an occlusion ray from the camera
// centre that stops tolerance_m short of the point finds nothing. Per point and
// sensor, an occlusion ray against the solids alone (head, room: a small BVH)
// first, and only where no solid is in the way one against the whole scene;
// both in Embree packets of 16. The answer is the whole-scene test's.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/hair.h"
#include "core/truth.h"
#include "sim/color_render.h"
#include "sim/embree_scene.h"

namespace hairlab {

struct VisibilitySummary {
  int64_t points = 0;
  int64_t rays = 0;              // solids-only and whole-scene occlusion rays
  int64_t culled_by_solids = 0;  // points a solid hides (no whole-scene ray)
  std::vector<int64_t> visible_per_sensor;
  double seconds = 0;
  std::string BriefReport() const;
};

Visibility ComputeVisibility(const EmbreeScene& scene, const HairModel& strands,
                             const std::vector<std::string>& sensor_names,
                             const std::vector<ColorView>& views, double tolerance_m,
                             VisibilitySummary* summary = nullptr);

}  // namespace hairlab
