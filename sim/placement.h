// How well a wig sits on its head: the check every bundled hair scene's test
// makes (roots on the scalp, no strand inside the head), as statistics that a
// test asserts on and prints.
//
// A root counts as on the scalp when its distance to the head surface
// (|Head::SignedDistance|) is at most `root_tolerance_m`; a point counts as
// inside when its signed distance is below -inside_tolerance_m. The bundled
// scenes' tests require at least 95 % of the roots within 5 mm and no point
// more than 1 mm inside (ScenePlacementOk).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/hair.h"
#include "sim/head.h"

namespace hairlab {

struct PlacementStats {
  double root_tolerance_m = 0.005;
  double inside_tolerance_m = 0.001;
  int64_t strands = 0;
  int64_t roots_on_scalp = 0;  // |signed distance| <= root_tolerance_m
  int64_t points = 0;
  int64_t points_inside = 0;   // signed distance < -inside_tolerance_m
  double median_root_distance_m = 0;  // of |signed distance|
  double deepest_m = 0;        // largest depth inside the head (0: none inside)
  int64_t deepest_strand = -1;

  double RootFraction() const { return strands > 0 ? double(roots_on_scalp) / strands : 0.0; }
  // At least `min_root_fraction` of the roots on the scalp and no point inside.
  bool Ok(double min_root_fraction = 0.95) const;
  std::string Report() const;
};

// Point 0 of every strand is its root.
PlacementStats CheckPlacement(const Head& head, const HairModel& strands,
                              double root_tolerance_m = 0.005, double inside_tolerance_m = 0.001);

// Loads a scene file, builds its head and wig as `hairlab simulate` does, and
// checks the placement (the bundled scenes' placement tests).
PlacementStats CheckScenePlacement(const std::filesystem::path& scene_file,
                                   const std::vector<std::string>& sets = {});

}  // namespace hairlab
