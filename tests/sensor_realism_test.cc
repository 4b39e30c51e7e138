// The simulated Kinect v2 against the real one, statistic by statistic
// (eval/sensor_stats.h), each on a scene built for it: the closed room's
// invalid share, a silhouette's flying pixels, a one-metre step's edge
// pixels, plane noise at three distances.
// The real values are those of ../shared/data/kinect/iai_alberttjc frame 0000
// (invalid 5.2 %, flying share 0.43, 9x9 plane sigma 1.7 / 2.0 / 1.9 mm at
// 1-1.5 / 1.5-2 / 2-2.5 m).
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "eval/sensor_stats.h"
#include "sim/color_render.h"
#include "tests/testing.h"
#include "sim/embree_scene.h"
#include "sim/scene.h"
#include "sim/tof_depth.h"

namespace hairlab {
namespace {

DepthView ViewOf(const SimSensor& s) {
  DepthView v;
  v.camera = s.truth.depth_camera;
  v.world_from_depth = s.truth.world_from_depth;
  v.true_offset_mm = s.true_offset_mm;
  v.sensor_index = s.index;
  return v;
}

// libfreenect2's bilateral filter with the noise refitted behind it (sim/scene.h).
void BilateralNoise(SceneOptions* o) {
  o->depth.bilateral_filter = true;
  o->depth.phasor_noise = 0.61;
  o->depth.phase_jitter_rad = 0.025;
  o->depth.lateral_jitter_px = 0.4;
}

DepthRealismStats Render(const SceneOptions& options, SceneGeometry g, const DepthView& view) {
  const EmbreeScene scene(std::move(g), options);
  return MeasureDepthRealism(RenderDepth(scene, view, options.depth, 7).depth_mm);
}

TEST(SensorRealism, TheClosedRoomDropsOutLikeARealRoomAndTheOneWallRoomDoesNot) {
  SceneOptions options;
  options.head_enabled = false;
  const std::vector<SimSensor> rig = BuildRig(options);
  for (const SimSensor& s : rig) {
    const DepthRealismStats st =
        Render(options, MakeSceneGeometry(options, nullptr, nullptr, -1, nullptr), ViewOf(s));
    std::printf("[ info ] closed room, %s: %s\n", s.truth.name.c_str(),
                FormatDepthRealism(st).c_str());
    // Every view's dropout is the dark furniture's (and edges'): as in a real room.
    EXPECT_GT(st.invalid_share, 0.02) << s.truth.name;
    EXPECT_LT(st.invalid_share, 0.15) << s.truth.name;
  }
  // The one-wall room: the side views look past the wall's edge into nothing.
  options.room.closed = false;
  const DepthRealismStats open =
      Render(options, MakeSceneGeometry(options, nullptr, nullptr, -1, nullptr), ViewOf(rig[1]));
  std::printf("[ info ] one-wall room, %s: %s\n", rig[1].truth.name.c_str(),
              FormatDepthRealism(open).c_str());
  EXPECT_GT(open.invalid_share, 0.3);
}

// A rectangle 0.8 m from the camera before a wall 1.0 m away: a jump of 200 mm,
// where the real frame's discontinuity pixels mostly are (larger jumps lose
// their edge pixels to the bilateral filter's max-edge test, in the real
// frame as in the model).
SceneGeometry Silhouette(float wall_z = 1.0f) {
  SceneGeometry g;
  SolidPart wall, front;
  wall.surface = Surface::kWall;
  wall.material.ir_reflectance = 0.75;
  front = wall;
  front.material.ir_reflectance = 0.4;
  auto rect = [](SolidPart* p, float x0, float x1, float y0, float y1, float z) {
    p->mesh.vertices = {{x0, y0, z}, {x1, y0, z}, {x1, y1, z}, {x0, y1, z}};
    p->mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  };
  rect(&wall, -5 * wall_z, 5 * wall_z, -5 * wall_z, 5 * wall_z, wall_z);
  rect(&front, -0.15f, 0.15f, -0.2f, 0.2f, 0.8f);
  g.solids = {wall, front};
  return g;
}

DepthView CentreView() {
  DepthView v;
  v.camera = CameraModel::KinectV2Depth();
  v.world_from_depth = Rigid3::Identity();
  return v;
}

TEST(SensorRealism, ASilhouetteAgainstAWallHasFlyingPixelsFromTheSensorModel) {
  SceneOptions options;
  options.room.enabled = false;
  BilateralNoise(&options);
  const DepthRealismStats st = Render(options, Silhouette(), CentreView());
  std::printf("[ info ] silhouette: %s\n", FormatDepthRealism(st).c_str());
  ASSERT_GT(st.discontinuity, 200);
  EXPECT_GT(st.flying_share, 0.25);
  EXPECT_LT(st.flying_share, 0.6);
  // Without libfreenect2's bilateral filter the edge is nearly a step.
  options.depth.bilateral_filter = false;
  const DepthRealismStats raw = Render(options, Silhouette(), CentreView());
  std::printf("[ info ] silhouette, no bilateral filter: %s\n", FormatDepthRealism(raw).c_str());
  EXPECT_LT(raw.flying_share, st.flying_share);
}

// The real frames drop two thirds of the pixels between two neighbours more
// than 500 mm apart (their step pixels: 0.71 / 0.66 invalid), by
// libfreenect2's bilateral filter's max-edge test: a pixel whose neighbours'
// phases differ from its own by a summed (1 - cos) / 2 of 2.5 or more at any
// frequency is dropped. Across a 1 m step the 80 MHz phases differ by 3.35
// rad, so the three neighbours across a straight edge sum to 2.97 and the
// pixels on both sides go; without the filter most stay.
TEST(SensorRealism, AOneMetreStepLosesBothSidesEdgePixelsToTheBilateralFiltersMaxEdgeTest) {
  SceneOptions options;
  options.room.enabled = false;
  BilateralNoise(&options);
  const DepthRealismStats st = Render(options, Silhouette(1.8f), CentreView());
  std::printf("[ info ] 1 m step, bilateral filter: %s\n", FormatFlyingByJump(st).c_str());
  ASSERT_GT(st.step_pixels, 150);
  EXPECT_GT(st.step_invalid, 0.9);
  options.depth.bilateral_filter = false;
  const DepthRealismStats raw = Render(options, Silhouette(1.8f), CentreView());
  std::printf("[ info ] 1 m step, no bilateral filter: %s\n", FormatFlyingByJump(raw).c_str());
  ASSERT_GT(raw.step_pixels, 150);
  EXPECT_LT(raw.step_invalid, 0.4);
}

// A plane of a painted wall's reflectance filling the view, through (0, 0, z),
// turned by theta about the camera's y axis.
SceneGeometry Plane(double z, double theta) {
  SceneGeometry g;
  SolidPart p;
  p.surface = Surface::kWall;
  p.material.ir_reflectance = 0.75;
  const Eigen::Vector3f c(0, 0, static_cast<float>(z));
  const Eigen::Vector3f u(static_cast<float>(std::cos(theta)), 0, static_cast<float>(std::sin(theta)));
  const Eigen::Vector3f v(0, 1, 0);
  const float s = static_cast<float>(3 * z);
  p.mesh.vertices = {c - s * u - s * v, c + s * u - s * v, c + s * u + s * v, c - s * u + s * v};
  p.mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  g.solids = {p};
  return g;
}

// The real frame's planes are a room's floor, walls and furniture, mostly seen
// obliquely: the planes here are at 45 degrees of incidence. (Head-on, the
// simulated sigma is 1.20 / 1.38 / 1.71 mm: Fankhauser's head-on curve, which
// the per-pixel noise follows, lies below the real frame's block sigma.)
TEST(SensorRealism, PlaneNoiseIsWithinAQuarterOfTheRealFramesPerDistance) {
  SceneOptions options;
  options.room.enabled = false;
  BilateralNoise(&options);
  const struct {
    double z_m, real_sigma_mm;
  } cases[] = {{1.25, 1.7}, {1.75, 2.0}, {2.25, 1.9}};
  for (const auto& c : cases) {
    const DepthRealismStats st = Render(options, Plane(c.z_m, M_PI / 4), CentreView());
    const PlaneSigmaBin* bin = st.Bin(1000 * c.z_m);
    ASSERT_NE(bin, nullptr);
    std::printf("[ info ] plane at %.2f m: sigma %.2f mm over %d blocks, real %.1f mm\n", c.z_m,
                bin->median_sigma_mm, bin->blocks, c.real_sigma_mm);
    ASSERT_GE(bin->blocks, 10) << c.z_m;
    EXPECT_NEAR(bin->median_sigma_mm / c.real_sigma_mm, 1.0, 0.25) << c.z_m;
  }
}

// The color camera's blur through its distorted lens: the checkerboard's edge
// rise in a near-frontal view of the calibration scene (its first pose from
// the back sensor), after the device's JPEG, within a quarter of the real
// frame's 1.33 px.
TEST(SensorRealism, TheBoardsColorEdgeRiseIsTheRealCamerasThroughTheDistortedLens) {
  const Scene scene = LoadScene(testing::SourceDir() / "scenes" / "calibration_board.json");
  const SceneOptions& o = scene.options;
  ASSERT_FALSE(o.rig.color_distortion[4] == 0.0);  // the distorted lens is on
  const std::vector<SimSensor> rig = BuildRig(o);
  const EmbreeScene embree(MakeSceneGeometry(o, nullptr, nullptr, 0, nullptr), o);
  ColorView view;
  view.camera = rig[0].truth.color_camera;
  view.world_from_color = rig[0].truth.world_from_color();
  const ColorFrame frame = RenderColor(embree, view, o.color, o.seed);
  std::vector<uint8_t> jpeg;
  cv::imencode(".jpg", frame.color, jpeg, {cv::IMWRITE_JPEG_QUALITY, o.color.jpeg_quality});
  const EdgeRiseStats e =
      MeasureEdgeRise(cv::imdecode(jpeg, cv::IMREAD_COLOR), o.board.inner_cols, o.board.inner_rows);
  std::printf("[ info ] board edge rise %.2f px over %d edges (square %.1f px), real 1.33 px\n",
              e.median_rise_px, e.edges, e.square_px);
  ASSERT_TRUE(e.found);
  EXPECT_NEAR(e.median_rise_px / 1.33, 1.0, 0.25);
}

}  // namespace
}  // namespace hairlab
