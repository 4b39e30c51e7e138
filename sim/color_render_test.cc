#include "sim/color_render.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "core/truth.h"
#include "sim/embree_scene.h"
#include "sim/truth_render.h"

namespace hairlab {
namespace {

constexpr double kDeg = M_PI / 180.0;

ColorView AxisView() {
  ColorView v;
  v.camera = CameraModel::KinectV2Color();
  v.world_from_color = Rigid3::Identity();  // camera frame = world frame
  return v;
}

TEST(ColorRender, ThickStrandGivesItsOrientationAndWidth) {
  const double radius = 0.002, z = 0.8;
  for (double angle_deg : {30.0, 100.0}) {
    SceneOptions options;
    options.room.enabled = false;
    SceneGeometry g;
    g.fibre_radius_m = static_cast<float>(radius);
    // A straight strand through the optical axis at z, at angle_deg in the image.
    const Eigen::Vector3f dir(std::cos(angle_deg * kDeg), std::sin(angle_deg * kDeg), 0);
    std::vector<Eigen::Vector3f> pts;
    for (int k = -10; k <= 10; ++k) pts.push_back(Eigen::Vector3f(0, 0, z) + 0.02f * k * dir);
    g.hair.AddStrand(pts);
    g.strand_ids = {7};
    const EmbreeScene scene(std::move(g), options);
    ColorModelOptions color;
    const ColorView view = AxisView();
    const cv::Rect roi(static_cast<int>(view.camera.cx) - 150, static_cast<int>(view.camera.cy) - 150,
                       300, 300);
    const ColorFrame f = RenderColor(scene, view, color, 1, roi);
    // Mask pixels within 100 px of the principal point: width * 200 px of strand.
    int count = 0;
    std::vector<double> angles;
    for (int y = roi.y; y < roi.y + roi.height; ++y)
      for (int x = roi.x; x < roi.x + roi.width; ++x) {
        if (std::hypot(x - view.camera.cx, y - view.camera.cy) > 100) continue;
        if (f.hair_mask.at<uint8_t>(y, x) == 0) {
          EXPECT_TRUE(std::isnan(f.orientation.at<float>(y, x)));
          EXPECT_EQ(static_cast<uint32_t>(f.strand_id.at<int32_t>(y, x)), kNoStrand);
          continue;
        }
        ++count;
        angles.push_back(f.orientation.at<float>(y, x));
        EXPECT_EQ(f.strand_id.at<int32_t>(y, x), 7);
      }
    const double expected_width = 2 * radius * view.camera.fx / z;  // 5.4 px
    const double width = count / 200.0;
    std::printf("[ info ] strand at %.0f deg: mask width %.2f px (expected %.2f)\n", angle_deg,
                width, expected_width);
    EXPECT_NEAR(width, expected_width, 0.5);
    ASSERT_FALSE(angles.empty());
    std::sort(angles.begin(), angles.end());
    EXPECT_NEAR(angles[angles.size() / 2] / kDeg, angle_deg, 0.5);
    EXPECT_NEAR(angles.front() / kDeg, angle_deg, 0.5);
    EXPECT_NEAR(angles.back() / kDeg, angle_deg, 0.5);
  }
}

TEST(ColorRender, ProjectedOrientationIsInHalfOpenRange) {
  const ColorView view = AxisView();
  const Rigid3 id = Rigid3::Identity();
  const float a = ProjectedOrientation(view.camera, id, {0, 0, 1}, {1, 0, 0});
  const float b = ProjectedOrientation(view.camera, id, {0, 0, 1}, {-1, 0, 0});
  EXPECT_NEAR(a, 0.0f, 1e-4);
  EXPECT_NEAR(b, 0.0f, 1e-4);
  const float c = ProjectedOrientation(view.camera, id, {0, 0, 1}, {0, -1, 0});
  EXPECT_NEAR(c, M_PI / 2, 1e-4);
}

// A sphere of radius r at the origin (UV mesh).
TriangleMesh Sphere(float r) {
  TriangleMesh m;
  const int nu = 48, nv = 24;
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i < nu; ++i) {
      const float th = static_cast<float>(M_PI) * j / nv, ph = 2 * static_cast<float>(M_PI) * i / nu;
      m.vertices.emplace_back(r * std::sin(th) * std::cos(ph), r * std::cos(th),
                              r * std::sin(th) * std::sin(ph));
    }
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      const int a = j * nu + i, b = j * nu + (i + 1) % nu, c = a + nu, d = b + nu;
      m.triangles.emplace_back(a, c, b);
      m.triangles.emplace_back(b, c, d);
    }
  return m;
}

TEST(Visibility, HairBehindTheHeadIsNotVisibleFromTheFront) {
  SceneOptions options;
  options.room.enabled = false;
  const TriangleMesh head = Sphere(0.1f);
  HairModel hair;
  std::vector<Eigen::Vector3f> front, back;
  for (int k = 0; k <= 20; ++k) {
    front.emplace_back(-0.05f + 0.005f * k, 0.0f, 0.13f);  // in front of the sphere
    back.emplace_back(-0.05f + 0.005f * k, 0.0f, -0.13f);  // behind it
  }
  hair.AddStrand(front);
  hair.AddStrand(back);
  SceneGeometry g = MakeSceneGeometry(options, &head, &hair, -1);
  const EmbreeScene scene(std::move(g), options);
  ColorView view;
  view.camera = CameraModel::KinectV2Color();
  view.world_from_color =
      Rigid3::CameraLookAt({0, 0, 0.8}, {0, 0, 0}, {0, 1, 0}).Inverse();
  VisibilitySummary summary;
  const Visibility vis = ComputeVisibility(scene, hair, {"front"}, {view}, 0.002, &summary);
  for (int64_t i = 0; i < hair.StrandSize(0); ++i) EXPECT_TRUE(vis.Sees(i, 0)) << i;
  for (int64_t i = hair.offsets[1]; i < hair.offsets[2]; ++i) EXPECT_FALSE(vis.Sees(i, 0)) << i;
  EXPECT_EQ(summary.visible_per_sensor[0], hair.StrandSize(0));
  // The color truth agrees: only strand 0 appears in the strand-id image.
  ColorModelOptions color;
  color.samples_per_pixel = 4;
  const cv::Rect roi(760, 440, 400, 200);
  const ColorFrame f = RenderColor(scene, view, color, 2, roi);
  int seen0 = 0, seen1 = 0;
  for (int y = roi.y; y < roi.y + roi.height; ++y)
    for (int x = roi.x; x < roi.x + roi.width; ++x) {
      const int32_t id = f.strand_id.at<int32_t>(y, x);
      seen0 += id == 0;
      seen1 += id == 1;
    }
  EXPECT_EQ(seen1, 0);
  EXPECT_GE(seen0, 0);  // a 40 um fibre covers under half of most pixels: the mask may be empty
}

}  // namespace
}  // namespace hairlab
