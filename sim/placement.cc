#include "sim/placement.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/parallel.h"
#include "sim/scene.h"
#include "sim/wig.h"

namespace hairlab {

bool PlacementStats::Ok(double min_root_fraction) const {
  return strands > 0 && RootFraction() >= min_root_fraction && points_inside == 0;
}

std::string PlacementStats::Report() const {
  return StrCat("placement: ", roots_on_scalp, " of ", strands, " roots (", 100 * RootFraction(),
                " %) within ", root_tolerance_m * 1e3, " mm of the head (median ",
                median_root_distance_m * 1e3, " mm); ", points_inside, " of ", points,
                " points more than ", inside_tolerance_m * 1e3, " mm inside (deepest ",
                deepest_m * 1e3, " mm, strand ", deepest_strand, ")");
}

PlacementStats CheckPlacement(const Head& head, const HairModel& strands, double root_tolerance_m,
                              double inside_tolerance_m) {
  PlacementStats st;
  st.root_tolerance_m = root_tolerance_m;
  st.inside_tolerance_m = inside_tolerance_m;
  const int64_t n = strands.NumStrands();
  st.strands = n;
  st.points = strands.NumPoints();
  std::vector<float> root_distance(n, 0.0f);
  std::vector<int64_t> inside(n, 0);
  std::vector<float> deepest(n, 0.0f);
  ParallelFor(
      0, n,
      [&](int64_t i) {
        const auto s = strands.Strand(i);
        if (s.empty()) return;
        root_distance[i] = std::abs(head.SignedDistance(s[0]));
        for (const Eigen::Vector3f& p : s) {
          const float d = head.SignedDistance(p);
          if (d < -inside_tolerance_m) ++inside[i];
          deepest[i] = std::max(deepest[i], -d);
        }
      },
      256);
  for (int64_t i = 0; i < n; ++i) {
    if (strands.StrandSize(i) > 0 && root_distance[i] <= root_tolerance_m) ++st.roots_on_scalp;
    st.points_inside += inside[i];
    if (deepest[i] > st.deepest_m) {
      st.deepest_m = deepest[i];
      st.deepest_strand = i;
    }
  }
  if (n > 0) {
    std::nth_element(root_distance.begin(), root_distance.begin() + n / 2, root_distance.end());
    st.median_root_distance_m = root_distance[n / 2];
  }
  return st;
}

PlacementStats CheckScenePlacement(const std::filesystem::path& scene_file,
                                   const std::vector<std::string>& sets) {
  const Scene scene = LoadScene(scene_file, sets);
  const SceneOptions& o = scene.options;
  HAIRLAB_CHECK(o.head_enabled && o.wig.enabled, scene_file.string(),
                ": a placement check needs a head and a wig");
  const Head head = Head::Build(o.head, scene.base_dir);
  const Wig wig = GenerateWig(o.wig, head, o.seed, scene.base_dir);
  return CheckPlacement(head, wig.strands);
}

}  // namespace hairlab
