#include "recon/head.h"

#include <cmath>
#include <functional>
#include <limits>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/iai_import.h"
#include "core/options.h"
#include "core/sensor_testing.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

// How far the found sphere is from the true one where it matters for the
// images: the angle between the centres' directions (rad) and the distance
// of the front surfaces along the view ray (m). A cap seen from one side
// leaves a smaller sphere nearer or a larger one farther almost as good.
double DirectionError(const HeadLocation& h, const Eigen::Vector3d& centre) {
  return std::acos(std::clamp(h.centre_depth.normalized().dot(centre.normalized()), -1.0, 1.0));
}
double FrontError(const HeadLocation& h, const Eigen::Vector3d& centre, double radius) {
  return std::abs((h.centre_depth.norm() - h.radius_m) - (centre.norm() - radius));
}

// An analytic scene ray-cast into a Kinect v2 depth image (planar z, mm): each
// primitive gives the distance along a unit ray to its first hit (inf: none).
using Primitive = std::function<double(const Eigen::Vector3d& ray)>;

Primitive Sphere(const Eigen::Vector3d& c, double r) {
  return [=](const Eigen::Vector3d& d) {
    const double b = d.dot(c), disc = b * b - c.squaredNorm() + r * r;
    if (disc < 0) return std::numeric_limits<double>::infinity();
    const double t = b - std::sqrt(disc);
    return t > 0 ? t : std::numeric_limits<double>::infinity();
  };
}

// The plane z = `z` (a wall facing the camera).
Primitive Wall(double z) {
  return [=](const Eigen::Vector3d& d) {
    return d.z() > 0 ? z / d.z() : std::numeric_limits<double>::infinity();
  };
}

// An axis-aligned box.
Primitive Box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  return [=](const Eigen::Vector3d& d) {
    double t0 = 0, t1 = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3; ++k) {
      if (std::abs(d[k]) < 1e-12) {
        if (0 < lo[k] || 0 > hi[k]) return std::numeric_limits<double>::infinity();
        continue;
      }
      double a = lo[k] / d[k], b = hi[k] / d[k];
      if (a > b) std::swap(a, b);
      t0 = std::max(t0, a);
      t1 = std::min(t1, b);
    }
    return t0 <= t1 && t0 > 0 ? t0 : std::numeric_limits<double>::infinity();
  };
}

// A vertical (image y) cylinder of radius r around the axis through (x, ., z).
Primitive Cylinder(double x, double z, double r, double y_lo, double y_hi) {
  return [=](const Eigen::Vector3d& d) {
    const double a = d.x() * d.x() + d.z() * d.z(), b = d.x() * x + d.z() * z,
                 c = x * x + z * z - r * r, disc = b * b - a * c;
    if (disc < 0 || a == 0) return std::numeric_limits<double>::infinity();
    const double t = (b - std::sqrt(disc)) / a, y = t * d.y();
    return t > 0 && y >= y_lo && y <= y_hi ? t : std::numeric_limits<double>::infinity();
  };
}

SensorFrames Render(const Sensor& sensor, const std::vector<Primitive>& scene) {
  const CameraModel& dc = sensor.depth_camera;
  SensorFrames f;
  f.depth_mm = cv::Mat::zeros(dc.height, dc.width, CV_16U);
  f.ir = cv::Mat(dc.height, dc.width, CV_16U, cv::Scalar(500));
  f.color = cv::Mat(sensor.color_camera.height, sensor.color_camera.width, CV_8UC3,
                    cv::Scalar(128, 128, 128));
  for (int y = 0; y < dc.height; ++y)
    for (int x = 0; x < dc.width; ++x) {
      const Eigen::Vector3d ray = dc.PixelToRay({double(x), double(y)});
      const Eigen::Vector3d d = ray.normalized();
      double t = std::numeric_limits<double>::infinity();
      for (const Primitive& p : scene) t = std::min(t, p(d));
      if (!std::isfinite(t)) continue;
      const double z = t * d.z();
      if (z < 0.5 || z > 4.5) continue;
      f.depth_mm.at<uint16_t>(y, x) = static_cast<uint16_t>(std::lround(z * 1000));
    }
  return f;
}

TEST(Head, AHeadOnShouldersIsFoundAtItsTruePosition) {
  const Sensor sensor = KinectV2TestSensor();
  const Eigen::Vector3d centre(0.04, -0.06, 0.85);
  // Head, neck and a torso below it, a wall behind.
  const SensorFrames f = Render(
      sensor, {Sphere(centre, 0.1), Cylinder(0.04, 0.85, 0.055, -0.06, 0.15),
               Box({-0.16, 0.12, 0.74}, {0.24, 0.6, 0.96}), Wall(2.0)});
  HeadLocatorOptions o;
  HeadSummary sum;
  const HeadLocation h = LocateHead(sensor, f, o, &sum);
  ASSERT_TRUE(h.found) << h.reason << " | " << sum.BriefReport();
  // Within a fifth of the head's angular radius, its front within 1.5 cm.
  EXPECT_LT(DirectionError(h, centre), 0.2 * 0.1 / centre.norm()) << h.reason;
  EXPECT_LT(FrontError(h, centre, 0.1), 0.015) << h.reason;
  EXPECT_NEAR(h.radius_m, 0.1, 0.03);
  EXPECT_EQ(sum.found, 1);
  // The disc lies where the head projects in the colour image, inside the region.
  const Eigen::Vector2d q = sensor.color_camera.Project(sensor.color_from_depth * centre);
  EXPECT_LT((h.centre_color_px - q).norm(), 15.0);
  EXPECT_EQ(h.disc.at<uchar>(static_cast<int>(q.y()), static_cast<int>(q.x())), 255);
  EXPECT_EQ(cv::countNonZero(h.disc & ~h.region), 0);
  EXPECT_GT(cv::countNonZero(h.region), cv::countNonZero(h.disc));
}

TEST(Head, ASmallFarHeadAndALargeNearOneAreBothFound) {
  const Sensor sensor = KinectV2TestSensor();
  for (const auto& [centre, r] :
       {std::pair{Eigen::Vector3d(-0.1, 0.0, 1.3), 0.085}, std::pair{Eigen::Vector3d(0, 0.05, 0.7), 0.13}}) {
    const SensorFrames f = Render(sensor, {Sphere(centre, r), Wall(3.0)});
    const HeadLocation h = LocateHead(sensor, f, HeadLocatorOptions());
    ASSERT_TRUE(h.found) << h.reason;
    EXPECT_LT(DirectionError(h, centre), 0.2 * r / centre.norm()) << h.reason;
    EXPECT_LT(FrontError(h, centre, r), 0.015) << h.reason;
  }
}

TEST(Head, NoHeadInARoomOfPlanesBoxesAndATorso) {
  const Sensor sensor = KinectV2TestSensor();
  // A wall, a box (a chair seat, a backpack), a board, and a torso-sized
  // cylinder: curved, but far larger than a head.
  const SensorFrames f = Render(
      sensor, {Wall(2.5), Box({-0.5, 0.1, 1.2}, {-0.1, 0.5, 1.5}), Box({0.1, -0.3, 1.0}, {0.5, 0.1, 1.02}),
               Cylinder(0.0, 1.6, 0.3, -0.5, 0.5)});
  HeadSummary sum;
  const HeadLocation h = LocateHead(sensor, f, HeadLocatorOptions(), &sum);
  EXPECT_FALSE(h.found) << h.reason;
  EXPECT_EQ(sum.found, 0);
  EXPECT_NE(h.reason.find("no head"), std::string::npos) << h.reason;
  EXPECT_TRUE(h.region.empty());
}

TEST(Head, AnEmptyDepthImageHasNoHeadAndOffFindsNothing) {
  const Sensor sensor = KinectV2TestSensor();
  const SensorFrames f = Render(sensor, {});
  const HeadLocation h = LocateHead(sensor, f, HeadLocatorOptions());
  EXPECT_FALSE(h.found);
  EXPECT_NE(h.reason.find("no depth"), std::string::npos) << h.reason;
  HeadLocatorOptions off;
  off.enabled = false;
  HeadSummary sum;
  EXPECT_FALSE(LocateHead(sensor, f, off, &sum).found);
  EXPECT_FALSE(sum.enabled);
}

TEST(Head, ViewsThatDisagreeTakeTheHeadTwoOthersAgreeOn) {
  // Three sensors around a head at the world origin, 0.8 m away.
  std::vector<Sensor> sensors(3, KinectV2TestSensor());
  const Eigen::Vector3d eyes[3] = {{0, 0, -0.8}, {0.8, 0, 0}, {-0.8, 0, 0}};
  for (int i = 0; i < 3; ++i)
    sensors[i].world_from_depth =
        Rigid3::CameraLookAt(eyes[i], Eigen::Vector3d::Zero(), {0, 1, 0}).Inverse();
  auto head_at = [&](int i, const Eigen::Vector3d& world) {
    HeadLocation h;
    h.found = true;
    h.radius_m = 0.09;
    h.centre_depth = sensors[i].world_from_depth.Inverse() * world;
    h.reason = "own";
    return h;
  };
  HeadLocatorOptions o;
  // Two agree (2 cm apart), the third took a shoulder 0.25 m below.
  std::vector<HeadLocation> heads = {head_at(0, {0, -0.25, 0}), head_at(1, {0.01, 0, 0}),
                                     head_at(2, {-0.01, 0, 0})};
  HeadSummary s0;
  AgreeOnHead(sensors, o, &heads, {&s0, nullptr, nullptr});
  EXPECT_LT((sensors[0].world_from_depth * heads[0].centre_depth).norm(), 1e-9);
  EXPECT_EQ(s0.from_views, 1);
  EXPECT_FALSE(heads[0].region.empty());
  EXPECT_EQ(heads[1].reason, "own");  // the agreeing views keep their own
  // A view without a head gets it too; with one view alone nothing changes.
  heads = {HeadLocation(), head_at(1, {0.01, 0, 0}), head_at(2, {-0.01, 0, 0})};
  AgreeOnHead(sensors, o, &heads);
  EXPECT_TRUE(heads[0].found);
  heads = {HeadLocation(), head_at(1, {0.01, 0, 0}), HeadLocation()};
  AgreeOnHead(sensors, o, &heads);
  EXPECT_FALSE(heads[0].found);
  EXPECT_FALSE(heads[2].found);
  // Off: the views keep what they found.
  o.multi_view = false;
  heads = {head_at(0, {0, -0.25, 0}), head_at(1, {0.01, 0, 0}), head_at(2, {-0.01, 0, 0})};
  AgreeOnHead(sensors, o, &heads);
  EXPECT_EQ(heads[0].reason, "own");
}

TEST(Head, BadOptionsAndInputsAreRefusedByName) {
  HeadLocatorOptions o;
  o.max_radius_m = 0.01;
  EXPECT_ERROR_HAS(o.Check(), "head.max_radius_m");
  o = HeadLocatorOptions();
  o.radius_step_m = 1e-5;
  EXPECT_ERROR_HAS(o.Check(), "head.radius_step_m");
  o = HeadLocatorOptions();
  o.ring_outer = 1.0;
  EXPECT_ERROR_HAS(o.Check(), "head.ring_outer");
  o = HeadLocatorOptions();
  EXPECT_THROW(SetOption(&o, "bogus=1"), Error);
  const Sensor sensor = KinectV2TestSensor();
  SensorFrames f;
  f.depth_mm = cv::Mat::zeros(10, 10, CV_16U);
  EXPECT_ERROR_HAS(LocateHead(sensor, f, HeadLocatorOptions()), "depth must be CV_16UC1");
}

// The real iai_kinect2 frames: a room, a chair with a board, dark clothes,
// nobody in view.
TEST(Head, RealRoomFramesHaveNoHead) {
  HAIRLAB_REQUIRE_SHARED_DATA();
  const auto rec = testing::SharedDataDir() / "kinect" / "iai_alberttjc";
  if (!std::filesystem::exists(rec / "calib_color.yaml")) GTEST_SKIP() << rec << " is absent";
  for (const char* frame : {"0000", "0001"}) {
    testing::ScratchDir dir;
    IaiImportOptions io;
    io.recordings.push_back({rec, "kinect0", frame});
    const CaptureInfo info = ImportIai(io, dir / "cap");
    const SensorFrames frames = ReadSensorFrames(dir / "cap", info.sensors[0]);
    HeadSummary sum;
    const HeadLocation h = LocateHead(info.sensors[0], frames, HeadLocatorOptions(), &sum);
    EXPECT_FALSE(h.found) << frame << ": " << h.reason;
    std::cout << "frame " << frame << ": " << h.reason << " | " << sum.BriefReport() << "\n";
  }
}

}  // namespace
}  // namespace hairlab
