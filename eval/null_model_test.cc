#include "eval/null_model.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/parallel.h"
#include "eval/test_capture.h"

namespace hairlab {
namespace {

using testing::kHairBottom;
using testing::kHairLeft;
using testing::kHairRight;
using testing::kHairTop;
using testing::kWallZ;

// The test capture's "back" sensor in memory: a wall at 1 m, hair on a
// rectangle of it (eval/test_capture.h).
NullModelView WallView(double depth_offset_mm = 0.0, uint16_t raw_mm = 1000) {
  NullModelView v;
  v.sensor = testing::TestSensor("back", 0.0);
  v.sensor.depth_offset_mm = depth_offset_mm;
  v.depth_mm = cv::Mat(64, 80, CV_16UC1, cv::Scalar(raw_mm));
  v.hair_mask = cv::Mat(128, 160, CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < 128; ++y)
    for (int x = 0; x < 160; ++x) {
      const Eigen::Vector3d w =
          v.sensor.world_from_color() * Eigen::Vector3d(v.sensor.color_camera.PixelToRay({x, y}));
      if (w.x() >= kHairLeft && w.x() <= kHairRight && w.y() >= kHairBottom && w.y() <= kHairTop)
        v.hair_mask.at<uint8_t>(y, x) = 255;
    }
  return v;
}

TEST(NullModel, VerticalStrandsOfTheAskedLengthsOnTheDepthSurfaceInsideTheMask) {
  const std::vector<NullModelView> views = {WallView()};
  const std::vector<double> lengths(40, 0.03);
  NullModelSummary summary;
  const HairModel hair = BuildNullModel(views, lengths, {}, &summary);
  EXPECT_EQ(summary.strands_asked, 40);
  EXPECT_NEAR(summary.hair_pixels, 12 * 14, 30);  // 120 x 140 mm at 10 mm a depth pixel
  // 30 mm strands in a 140 mm tall mask: nearly all reach their length.
  EXPECT_GE(hair.NumStrands(), 36);
  int full = 0;
  const std::vector<double> built = hair.StrandLengths();
  for (int64_t s = 0; s < hair.NumStrands(); ++s) {
    EXPECT_LE(built[s], 0.03 + 1e-6);
    full += built[s] > 0.03 - 1e-6;
    const auto st = hair.Strand(s);
    for (const auto& p : st) {
      EXPECT_NEAR(p.z(), kWallZ, 1e-4);  // on the depth surface
      EXPECT_NEAR(p.x(), st[0].x(), 1e-4);  // straight down
      EXPECT_GE(p.x(), kHairLeft - 0.011);  // within the mask (a depth pixel is 10 mm)
      EXPECT_LE(p.x(), kHairRight + 0.011);
      EXPECT_GE(p.y(), kHairBottom - 0.011);
      EXPECT_LE(p.y(), kHairTop + 0.011);
    }
    EXPECT_LT(st.back().y(), st.front().y());  // root first, walking down
  }
  EXPECT_GE(full, 36);
}

// A board at 0.5 m in front of the wall (depth columns 30..49) and a color
// camera 0.1 m to the depth camera's right: the color camera sees the board
// where the depth camera sees wall columns 20..29 (the similar triangles:
// the board's edges x = +-0.0475 m seen from x = 0.1 m hit the wall at
// x = -0.195 and -0.005 m). With the whole color image called hair, those
// wall points must not count as hair; columns 0..9 map outside the color image.
TEST(NullModel, DepthPointsHiddenFromTheColorCameraAreNotHair) {
  NullModelView v = WallView();
  v.sensor.color_from_depth.translation = Eigen::Vector3d(-0.1, 0, 0);
  v.hair_mask.setTo(255);
  v.depth_mm.colRange(30, 50).setTo(500);
  NullModelSummary with, without;
  const std::vector<double> lengths(4, 0.01);
  BuildNullModel({v}, lengths, {}, &with);
  NullModelOptions no_test;
  no_test.occlusion_tolerance_mm = 1000;
  BuildNullModel({v}, lengths, no_test, &without);
  EXPECT_NEAR(without.hair_pixels, 70 * 64, 2 * 64);
  EXPECT_NEAR(with.hair_pixels, 60 * 64, 2 * 64);
}

TEST(NullModel, UsesTheCapturesDepthOffset) {
  // depth.png reads 1020 mm, the calibration says -20 mm: the wall at 1 m.
  const HairModel hair = BuildNullModel({WallView(-20.0, 1020)}, std::vector<double>(5, 0.02), {});
  ASSERT_GT(hair.NumStrands(), 0);
  for (const auto& p : hair.points) EXPECT_NEAR(p.z(), kWallZ, 1e-4);
}

TEST(NullModel, SeededAndTheSameAtAnyThreadCount) {
  const std::vector<NullModelView> views = {WallView()};
  const std::vector<double> lengths(64, 0.05);
  SetThreadCount(1);
  const HairModel a = BuildNullModel(views, lengths, {});
  SetThreadCount(2);
  const HairModel b = BuildNullModel(views, lengths, {});
  SetThreadCount(0);
  ASSERT_EQ(a.NumPoints(), b.NumPoints());
  for (int64_t i = 0; i < a.NumPoints(); ++i) EXPECT_EQ(a.points[i], b.points[i]);
  NullModelOptions other;
  other.seed = 2;
  const HairModel c = BuildNullModel(views, lengths, other);
  EXPECT_NE(c.points[0], a.points[0]);
}

TEST(NullModel, NoHairPixelIsAnErrorAndBadOptionsAreRejected) {
  NullModelView v = WallView();
  v.hair_mask.setTo(0);
  EXPECT_THROW(BuildNullModel({v}, std::vector<double>(3, 0.02), {}), Error);
  EXPECT_EQ(BuildNullModel({v}, {}, {}).NumStrands(), 0);  // nothing asked: fine
  NullModelOptions o;
  o.depth_median_px = 4;
  EXPECT_THROW(o.Check(), Error);
  o = {};
  o.gravity = {0, 0, 0};
  EXPECT_THROW(o.Check(), Error);
}

}  // namespace
}  // namespace hairlab
