#include "sim/scene.h"

#include <cmath>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

TEST(Scene, EveryBundledSceneLoads) {
  int count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(testing::SourceDir() / "scenes")) {
    if (entry.path().extension() != ".json") continue;
    SCOPED_TRACE(entry.path().string());
    const Scene scene = LoadScene(entry.path());
    EXPECT_EQ(scene.options.name, entry.path().stem().string());
    EXPECT_EQ(scene.base_dir, std::filesystem::absolute(entry.path()).parent_path());
    ++count;
  }
  EXPECT_GE(count, 8);
}

TEST(Scene, DefaultSceneMatchesTheSimulatorSpecification) {
  const Scene scene = LoadScene(testing::SourceDir() / "scenes" / "default.json");
  const SceneOptions& o = scene.options;
  EXPECT_GE(o.wig.num_strands, 30000);
  EXPECT_NEAR(o.wig.length_m, 0.30, 0.02);
  EXPECT_NEAR(o.hair.fibre_radius_m, 40e-6, 1e-9);
  EXPECT_GE(o.depth.sub_rays, 16);
  EXPECT_GE(o.color.samples_per_pixel, 16);
  ASSERT_EQ(o.rig.sensors.size(), 3u);
  EXPECT_EQ(o.rig.reference, "back");
  ASSERT_FALSE(o.room.walls.empty());
  EXPECT_NEAR(o.room.walls[0].center_m[2], 1.0, 0.1);
}

TEST(Scene, UnknownKeyIsAnErrorListingValidKeys) {
  testing::ScratchDir dir;
  const auto path = dir / "typo.json";
  std::ofstream(path) << R"({"name": "typo", "wig": {"num_strandz": 5}})";
  try {
    LoadScene(path);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("num_strandz"), std::string::npos) << m;
    EXPECT_NE(m.find("num_strands"), std::string::npos) << m;
    EXPECT_NE(m.find("typo.json"), std::string::npos) << m;
  }
  std::ofstream(path) << R"({"name": "bad", "depth": {"sub_rays": 0}})";
  EXPECT_THROW(LoadScene(path), Error);
  // --set overrides apply before the check.
  std::ofstream(path) << R"({"name": "ok"})";
  EXPECT_EQ(LoadScene(path, {"depth.sub_rays=4"}).options.depth.sub_rays, 4);
}

TEST(Scene, WrittenCalibrationDiffersFromTruthByTheConfiguredError) {
  SceneOptions o;
  o.calibration.rotation_error_deg = 1.0;
  o.calibration.translation_error_mm = 10.0;
  const std::vector<SimSensor> rig = BuildRig(o);
  ASSERT_EQ(rig.size(), 3u);
  for (const SimSensor& s : rig) {
    SCOPED_TRACE(s.truth.name);
    const double rot_deg = RotationDistance(s.truth.world_from_depth, s.written.world_from_depth) * 180 / M_PI;
    const double trans_mm = TranslationDistance(s.truth.world_from_depth, s.written.world_from_depth) * 1e3;
    if (s.truth.name == o.rig.reference) {
      EXPECT_EQ(rot_deg, 0.0);
      EXPECT_EQ(trans_mm, 0.0);
    } else {
      EXPECT_NEAR(rot_deg, 1.0, 1e-6);
      EXPECT_NEAR(trans_mm, 10.0, 1e-6);
    }
    // The sensor reads ~20 mm too far; truth holds the correction, -true offset.
    EXPECT_NEAR(s.true_offset_mm, 20.0, o.calibration.depth_offset_spread_mm + 1e-9);
    EXPECT_DOUBLE_EQ(s.truth.depth_offset_mm, -s.true_offset_mm);
    EXPECT_NEAR(s.written.depth_offset_mm, s.truth.depth_offset_mm, 5 * o.calibration.depth_offset_error_mm);
    EXPECT_NE(s.written.depth_offset_mm, s.truth.depth_offset_mm);
    // Sensors look at the head from about 0.8 m.
    EXPECT_NEAR(s.truth.world_from_depth.translation.norm(), 0.8, 0.05);
  }
  // Same seed, same rig; another seed, another error.
  const std::vector<SimSensor> again = BuildRig(o);
  EXPECT_EQ(again[1].written.world_from_depth.translation, rig[1].written.world_from_depth.translation);
  o.seed = 99;
  const std::vector<SimSensor> other = BuildRig(o);
  EXPECT_NE(other[1].written.world_from_depth.translation, rig[1].written.world_from_depth.translation);
}

TEST(Scene, WrittenIntrinsicsAndRegistrationCarryTheConfiguredErrors) {
  SceneOptions o;
  // The realistic magnitudes (sim/scene.h); off by default.
  o.calibration.color_from_depth_rotation_error_deg = 0.2;
  o.calibration.color_from_depth_translation_error_mm = 2.0;
  o.calibration.focal_error = 0.003;
  o.calibration.principal_point_error_px = 1.5;
  o.calibration.distortion_error_px = 0.5;
  const auto& cal = o.calibration;
  const std::vector<SimSensor> rig = BuildRig(o);
  for (const SimSensor& s : rig) {
    SCOPED_TRACE(s.truth.name);
    const Rigid3& t = s.truth.color_from_depth;
    const Rigid3& w = s.written.color_from_depth;
    EXPECT_NEAR(RotationDistance(t, w) * 180 / M_PI, cal.color_from_depth_rotation_error_deg, 1e-6);
    EXPECT_NEAR((t.translation - w.translation).norm() * 1e3,
                cal.color_from_depth_translation_error_mm, 1e-6);
    for (const auto& [truth, written] :
         {std::pair{s.truth.depth_camera, s.written.depth_camera},
          std::pair{s.truth.color_camera, s.written.color_camera}}) {
      EXPECT_NEAR(std::abs(written.fx / truth.fx - 1), cal.focal_error, 1e-12);
      EXPECT_DOUBLE_EQ(written.fx / truth.fx, written.fy / truth.fy);
      EXPECT_NEAR(std::hypot(written.cx - truth.cx, written.cy - truth.cy),
                  cal.principal_point_error_px, 1e-9);
      // The corner of the image moves by distortion_error_px through k1 alone.
      const Eigen::Vector2d corner(-truth.cx - 0.5, -truth.cy - 0.5);
      Eigen::Vector2d n(corner.x() / truth.fx, corner.y() / truth.fy);
      CameraModel k1_only = truth;
      k1_only.distortion.k1 = written.distortion.k1;
      const double moved = ((k1_only.Distort(n) - truth.Distort(n)) * truth.fx).norm();
      EXPECT_NEAR(moved, cal.distortion_error_px, 0.05);
      EXPECT_EQ(written.distortion.k2, truth.distortion.k2);
    }
  }
  // The real device's color distortion is the truth's by default, written
  // with its k1 error; all zero gives the distortion-free camera.
  EXPECT_NEAR(rig[0].truth.color_camera.distortion.k3, -0.1312, 1e-12);
  o.rig.color_distortion = {0, 0, 0, 0, 0};
  o.calibration.distortion_error_px = 0;
  EXPECT_TRUE(BuildRig(o)[0].written.color_camera.distortion.IsZero());
  // The pose and offset errors do not depend on the new ones (their own stream).
  o.calibration.focal_error = 0;
  EXPECT_EQ(BuildRig(o)[1].written.world_from_depth.translation,
            rig[1].written.world_from_depth.translation);
}

TEST(Scene, SensorCountKeepsTheReferenceAndTheFirstOthers) {
  SceneOptions o;  // back (reference), left, right
  const std::vector<SimSensor> full = BuildRig(o);
  ASSERT_EQ(full.size(), 3u);
  ASSERT_NO_THROW(SetOption(&o, "rig.sensor_count=1"));
  std::vector<SimSensor> rig = BuildRig(o);
  ASSERT_EQ(rig.size(), 1u);
  EXPECT_EQ(rig[0].truth.name, "back");
  EXPECT_EQ(rig[0].index, 0);
  o.rig.sensor_count = 2;
  rig = BuildRig(o);
  ASSERT_EQ(rig.size(), 2u);
  EXPECT_EQ(rig[0].truth.name, "back");
  EXPECT_EQ(rig[1].truth.name, "left");
  // A kept sensor keeps its calibration error (its random stream) of the full rig.
  EXPECT_EQ(rig[1].written.world_from_depth.translation,
            full[1].written.world_from_depth.translation);
  EXPECT_EQ(rig[1].written.depth_offset_mm, full[1].written.depth_offset_mm);
  // The reference is kept wherever it stands in the list.
  o.rig.reference = "right";
  o.rig.sensor_count = 1;
  rig = BuildRig(o);
  ASSERT_EQ(rig.size(), 1u);
  EXPECT_EQ(rig[0].truth.name, "right");
  EXPECT_EQ(rig[0].index, 2);
  o.rig.sensor_count = 2;
  rig = BuildRig(o);
  ASSERT_EQ(rig.size(), 2u);
  EXPECT_EQ(rig[0].truth.name, "back");
  EXPECT_EQ(rig[1].truth.name, "right");
  o.rig.sensor_count = 0;
  EXPECT_EQ(BuildRig(o).size(), 3u);
  o.rig.sensor_count = 4;
  EXPECT_ERROR_HAS(CheckOptions(o), "sensor_count");
  o.rig.sensor_count = -1;
  EXPECT_ERROR_HAS(CheckOptions(o), "sensor_count");
}

TEST(Scene, FibreTransmissionIsAShareAndItsPassesAreBounded) {
  SceneOptions o;
  EXPECT_EQ(o.depth.fibre_transmission, 0.0);  // off by default
  ASSERT_NO_THROW(SetOption(&o, "depth.fibre_transmission=1"));
  ASSERT_NO_THROW(CheckOptions(o));
  o.depth.fibre_transmission = 1.5;
  EXPECT_ERROR_HAS(CheckOptions(o), "fibre_transmission");
  o.depth.fibre_transmission = -0.1;
  EXPECT_ERROR_HAS(CheckOptions(o), "fibre_transmission");
  o.depth.fibre_transmission = std::nan("");
  EXPECT_ERROR_HAS(CheckOptions(o), "fibre_transmission");
  o.depth.fibre_transmission = 1;
  o.depth.max_fibre_passes = 0;
  EXPECT_ERROR_HAS(CheckOptions(o), "max_fibre_passes");
}

TEST(Scene, DistanceMovesEveryEyeAlongItsLineOfSight) {
  SceneOptions o;
  const std::vector<SimSensor> placed = BuildRig(o);
  ASSERT_NO_THROW(SetOption(&o, "rig.distance_m=1.5"));
  ASSERT_NO_THROW(CheckOptions(o));
  const std::vector<SimSensor> moved = BuildRig(o);
  ASSERT_EQ(moved.size(), placed.size());
  for (size_t i = 0; i < moved.size(); ++i) {
    SCOPED_TRACE(moved[i].truth.name);
    const SensorPlacement& p = o.rig.sensors[i];
    const Eigen::Vector3d target(p.target_m[0], p.target_m[1], p.target_m[2]);
    const Eigen::Vector3d eye(p.eye_m[0], p.eye_m[1], p.eye_m[2]);
    const Eigen::Vector3d c = moved[i].truth.world_from_depth.translation;
    EXPECT_NEAR((c - target).norm(), 1.5, 1e-9);
    // Same line of sight, same orientation: only the eye moved.
    EXPECT_NEAR((c - target).normalized().dot((eye - target).normalized()), 1.0, 1e-12);
    EXPECT_NEAR(RotationDistance(moved[i].truth.world_from_depth, placed[i].truth.world_from_depth), 0.0,
                1e-9);
    // The written calibration error is the same relative error.
    EXPECT_NEAR(RotationDistance(moved[i].truth.world_from_depth, moved[i].written.world_from_depth),
                RotationDistance(placed[i].truth.world_from_depth, placed[i].written.world_from_depth),
                1e-9);
  }
  o.rig.distance_m = 0.0;  // as placed
  EXPECT_EQ(BuildRig(o)[1].truth.world_from_depth.translation, placed[1].truth.world_from_depth.translation);
  o.rig.distance_m = -1.0;
  EXPECT_ERROR_HAS(CheckOptions(o), "distance_m");
  o.rig.distance_m = 0.01;
  EXPECT_ERROR_HAS(CheckOptions(o), "distance_m");
}

TEST(Scene, BoardCornersAreOnTheBoardPlane) {
  BoardOptions b;
  const auto corners = BoardCorners(b);
  ASSERT_EQ(corners.size(), 35u);
  EXPECT_NEAR((corners[1] - corners[0]).norm(), 0.03, 1e-12);
  BoardPose pose;
  pose.center_m = {0.1, 0, 0};
  pose.facing_m = {0.1, 0, -1};
  const Rigid3 t = BoardPoseTransform(pose);
  // The printed side (+z of the board) faces the facing point.
  EXPECT_NEAR((t.rotation.col(2) - Eigen::Vector3d(0, 0, -1)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(t.rotation.determinant(), 1.0, 1e-12);
}

}  // namespace
}  // namespace hairlab
