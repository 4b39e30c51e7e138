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
                " rays, ", seconds, " s");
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
  constexpr int64_t kChunk = 4096;
  ParallelFor(0, (n + kChunk - 1) / kChunk, [&](int64_t chunk) {
    const int64_t b = chunk * kChunk, e = std::min(n, b + kChunk);
    int64_t local_rays = 0;
    for (size_t s = 0; s < views.size(); ++s) {
      const CameraModel& cam = views[s].camera;
      const Eigen::Vector3f o = views[s].world_from_color.translation.cast<float>();
      Eigen::Vector3f orgs[16], dirs[16];
      float tfar[16];
      bool occ[16];
      int64_t idx[16];
      int m = 0;
      int64_t local_visible = 0;
      auto flush = [&] {
        if (m == 0) return;
        scene.Occluded16(m, orgs, dirs, 0.0f, tfar, occ);
        local_rays += m;
        for (int i = 0; i < m; ++i)
          if (!occ[i]) {
            vis.mask[idx[i]] |= static_cast<uint8_t>(1u << s);
            ++local_visible;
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
          vis.mask[i] |= static_cast<uint8_t>(1u << s);
          ++local_visible;
          continue;
        }
        orgs[m] = o;
        dirs[m] = d / dist;
        tfar[m] = dist - tol;
        idx[m] = i;
        if (++m == 16) flush();
      }
      flush();
      visible[s] += local_visible;
    }
    rays += local_rays;
  });
  if (summary) {
    summary->points = n;
    summary->rays = rays;
    summary->visible_per_sensor.clear();
    for (auto& v : visible) summary->visible_per_sensor.push_back(v);
    summary->seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  return vis;
}

}  // namespace hairlab
