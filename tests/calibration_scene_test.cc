// Rig calibration's simulated acceptance test, end to end through
// the real executable: the bundled `calibration_board` scene (a 5x7x30 mm
// board in six poses seen by pairs of sensors) is simulated, `hairlab
// calibrate` estimates the rig from it, and every sensor's pose relative to
// the reference must be within 0.1 degrees and 1 mm of the simulator's truth,
// its depth offset within 2 mm. About 40 s of CPU; the unit tests in
// recon/rig_calibration_test.cc cover the solver on cheaper synthetic views.
#include <Eigen/Geometry>
#include <filesystem>
#include <numbers>
#include <string>

#include <gtest/gtest.h>

#include "core/sensor.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

namespace fs = std::filesystem;

// `sensor`'s pose in the reference depth camera's frame.
Rigid3 RelativePose(const RigPoses& rig, const std::string& sensor) {
  return rig.sensors.at(rig.reference_sensor).world_from_depth.Inverse() *
         rig.sensors.at(sensor).world_from_depth;
}

TEST(CalibrationScene, BoardCapturesGiveEverySensorWithinATenthOfADegreeAndAMillimetre) {
  testing::ScratchDir work;
  const fs::path scene = testing::SourceDir() / "scenes" / "calibration_board.json";
  std::string output;
  ASSERT_EQ(testing::RunHairlab("simulate --quiet --scene " + scene.string() + " --out " +
                                    (work / "board").string(),
                                &output),
            0)
      << output;
  std::string captures;
  for (const auto& entry : fs::directory_iterator(work / "board"))
    if (fs::exists(entry.path() / "capture.json")) captures += " " + entry.path().string();
  ASSERT_FALSE(captures.empty()) << "no capture folders under " << (work / "board");
  const fs::path rig_path = work / "rig.json";
  ASSERT_EQ(testing::RunHairlab("calibrate --quiet --board 5x7x0.030 --captures" + captures +
                                    " --out " + rig_path.string(),
                                &output),
            0)
      << output;

  const RigPoses estimated = ReadRigPoses(rig_path);
  const fs::path first = fs::path(captures.substr(1, captures.find(' ', 1) - 1));
  const RigPoses truth = ReadRigPoses(first / "truth" / "rig.json");
  ASSERT_EQ(estimated.reference_sensor, truth.reference_sensor);
  ASSERT_EQ(estimated.sensors.size(), truth.sensors.size());
  for (const auto& [name, true_pose] : truth.sensors) {
    ASSERT_TRUE(estimated.sensors.count(name)) << name << " is missing from " << rig_path;
    const Rigid3 error = RelativePose(truth, name).Inverse() * RelativePose(estimated, name);
    const double angle_deg =
        Eigen::AngleAxisd(error.rotation).angle() * 180.0 / std::numbers::pi;
    const double translation_mm = error.translation.norm() * 1e3;
    EXPECT_LT(angle_deg, 0.1) << name;
    EXPECT_LT(translation_mm, 1.0) << name;
    EXPECT_NEAR(estimated.sensors.at(name).depth_offset_mm, true_pose.depth_offset_mm, 2.0)
        << name;
  }
}

}  // namespace
}  // namespace hairlab
