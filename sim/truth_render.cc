#include "sim/truth_render.h"

#include <atomic>
#include <chrono>

#include "core/error.h"
#include "core/parallel.h"

namespace hairlab {

std::string VisibilitySummary::BriefReport() const {
  std::string per;
  for (size_t i = 0; i < visible_per_sensor.size(); ++i)
    per += StrCat(i ? ", " : "", visible_per_sensor[i]);
  return StrCat("visibility: ", points, " points, visible per sensor [", per, "], ", rays,
                " rays (", culled_by_solids, " settled by the solids alone), ", seconds, " s");
}

Visibility ComputeVisibility(const EmbreeScene& scene, const HairModel& strands,
                             const std::vector<std::string>& sensor_names,
                             const std::vector<ColorView>& views, double tolerance_m,
                             VisibilitySummary* summary) {
  const auto start = std::chrono::steady_clock::now();
  HAIRLAB_CHECK(sensor_names.size() == views.size(), "visibility: names and views differ in count");
  HAIRLAB_CHECK(views.size() <= 8, "visibility holds at most 8 sensors");
  Visibility vis;
  vis.sensors = sensor_names;
  const int64_t n = strands.NumPoints();
  vis.mask.assign(n, 0);
  std::vector<Rigid3> color_from_world;
  for (const auto& v : views) color_from_world.push_back(v.world_from_color.Inverse());
  std::atomic<int64_t> rays{0};
  std::vector<std::atomic<int64_t>> visible(views.size());
  for (auto& v : visible) v = 0;
  const float tol = static_cast<float>(tolerance_m);
  std::atomic<int64_t> solid_culled{0};
  constexpr int64_t kChunk = 4096;
  ParallelFor(0, (n + kChunk - 1) / kChunk, [&](int64_t chunk) {
    const int64_t b = chunk * kChunk, e = std::min(n, b + kChunk);
    int64_t local_rays = 0, local_culled = 0;
    for (size_t s = 0; s < views.size(); ++s) {
      const CameraModel& cam = views[s].camera;
      const Eigen::Vector3f o = views[s].world_from_color.translation.cast<float>();
      const uint8_t bit = static_cast<uint8_t>(1u << s);
      // Two stages of packets: the solids alone first (a head or a wall in the
      // way settles it cheaply), then the whole scene for the rest.
      Eigen::Vector3f orgs[16], dirs[16], orgs2[16], dirs2[16];
      float tfar[16], tfar2[16];
      bool occ[16], occ2[16];
      int64_t idx[16], idx2[16];
      int m = 0, m2 = 0;
      int64_t local_visible = 0;
      auto flush_full = [&] {
        if (m2 == 0) return;
        scene.Occluded16(m2, orgs2, dirs2, 0.0f, tfar2, occ2);
        local_rays += m2;
        for (int i = 0; i < m2; ++i)
          if (!occ2[i]) {
            vis.mask[idx2[i]] |= bit;
            ++local_visible;
          }
        m2 = 0;
      };
      auto flush_solids = [&] {
        if (m == 0) return;
        scene.SolidsOccluded16(m, orgs, dirs, 0.0f, tfar, occ);
        local_rays += m;
        for (int i = 0; i < m; ++i) {
          if (occ[i]) {
            ++local_culled;
            continue;
          }
          orgs2[m2] = orgs[i];
          dirs2[m2] = dirs[i];
          tfar2[m2] = tfar[i];
          idx2[m2] = idx[i];
          if (++m2 == 16) flush_full();
        }
        m = 0;
      };
      for (int64_t i = b; i < e; ++i) {
        const Eigen::Vector3f& p = strands.points[i];
        const Eigen::Vector3d pc = color_from_world[s] * Eigen::Vector3d(p.cast<double>());
        if (pc.z() <= 1e-3) continue;
        if (!cam.Contains(cam.Project(pc))) continue;
        const Eigen::Vector3f d = p - o;
        const float dist = d.norm();
        if (dist <= tol) {
          vis.mask[i] |= bit;
          ++local_visible;
          continue;
        }
        orgs[m] = o;
        dirs[m] = d / dist;
        tfar[m] = dist - tol;
        idx[m] = i;
        if (++m == 16) flush_solids();
      }
      flush_solids();
      flush_full();
      visible[s] += local_visible;
    }
    rays += local_rays;
    solid_culled += local_culled;
  });
  if (summary) {
    summary->points = n;
    summary->rays = rays;
    summary->culled_by_solids = solid_culled;
    summary->visible_per_sensor.clear();
    for (auto& v : visible) summary->visible_per_sensor.push_back(v);
    summary->seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  return vis;
}

}  // namespace hairlab
