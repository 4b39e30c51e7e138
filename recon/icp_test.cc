#include "recon/icp.h"

#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/rng.h"
#include "core/sensor.h"
#include "core/sensor_testing.h"
#include "recon/point_cloud.h"

namespace hairlab {
namespace {

// Points on a sphere (radius 0.1 m at 1 m), a back plane and a tilted plane
// (so no rotation leaves the scene invariant), with exact normals.
void SampleScene(uint64_t seed, int n, std::vector<Eigen::Vector3f>* pts,
                 std::vector<Eigen::Vector3f>* nrm) {
  Rng rng(seed);
  const Eigen::Vector3d c(0, 0, 1.0);
  for (int i = 0; i < n; ++i) {
    const double u = rng.Uniform();
    if (u < 0.5) {
      // Front half of the sphere (the side the camera sees).
      Eigen::Vector3d d(rng.Normal(), rng.Normal(), -std::abs(rng.Normal()));
      d.normalize();
      pts->push_back((c + 0.1 * d).cast<float>());
      nrm->push_back(d.cast<float>());
    } else if (u < 0.8) {
      const Eigen::Vector3d p(rng.Uniform(-0.25, 0.25), rng.Uniform(-0.25, 0.25), 1.2);
      pts->push_back(p.cast<float>());
      nrm->push_back(Eigen::Vector3f(0, 0, -1));
    } else {
      const Eigen::Vector3d n = Eigen::Vector3d(-1, 0.3, -1).normalized();
      const Eigen::Vector3d a = n.unitOrthogonal(), b = n.cross(a);
      const Eigen::Vector3d p = Eigen::Vector3d(0.2, 0, 1.0) + rng.Uniform(-0.1, 0.1) * a +
                                rng.Uniform(-0.1, 0.1) * b;
      pts->push_back(p.cast<float>());
      nrm->push_back(n.cast<float>());
    }
  }
}

TEST(Icp, RecoversKnownRigidMotion) {
  for (const std::string solver : {"gauss_newton", "ceres"}) {
    std::vector<Eigen::Vector3f> target, tn, source, sn;
    SampleScene(1, 60000, &target, &tn);
    SampleScene(2, 30000, &source, &sn);  // different samples: no exact pairs
    // The source seen through a calibration 1 degree and 10 mm off.
    const Rigid3 error = Rigid3::FromAxisAngle(
        Eigen::Vector3d(0.3, -0.8, 0.5).normalized() * (1.0 * M_PI / 180.0),
        Eigen::Vector3d(0.006, -0.005, 0.0062));
    for (size_t i = 0; i < source.size(); ++i) {
      source[i] = error * source[i];
      sn[i] = (error.rotation * sn[i].cast<double>()).cast<float>();
    }
    IcpOptions options;
    options.solver = solver;
    const IcpResult r = AlignPointToPlane(source, sn, target, tn, options);
    ASSERT_FALSE(r.failed);
    const Rigid3 residual = r.target_from_source * error;
    EXPECT_LT(RotationDistance(residual, Rigid3()) * 180 / M_PI, 0.05) << solver;
    EXPECT_LT(residual.translation.norm() * 1e3, 0.5) << solver;
    EXPECT_LT(r.rmse_m, 1e-3) << solver;
  }
}

TEST(Icp, TrimmingIgnoresNonOverlappingParts) {
  std::vector<Eigen::Vector3f> target, tn, source, sn;
  SampleScene(3, 60000, &target, &tn);
  SampleScene(4, 30000, &source, &sn);
  // Extra geometry only the source sees (another sensor's view of the back).
  Rng rng(5);
  for (int i = 0; i < 8000; ++i) {
    source.emplace_back(rng.Uniform(0.3, 0.5), rng.Uniform(-0.2, 0.2), 1.05);
    sn.emplace_back(0, 0, -1);
  }
  const Rigid3 error = Rigid3::FromAxisAngle(Eigen::Vector3d(0, 1, 0) * (0.8 * M_PI / 180.0),
                                             Eigen::Vector3d(-0.008, 0.004, 0.003));
  for (size_t i = 0; i < source.size(); ++i) {
    source[i] = error * source[i];
    sn[i] = (error.rotation * sn[i].cast<double>()).cast<float>();
  }
  const IcpResult r = AlignPointToPlane(source, sn, target, tn, IcpOptions());
  const Rigid3 residual = r.target_from_source * error;
  EXPECT_LT(RotationDistance(residual, Rigid3()) * 180 / M_PI, 0.05);
  EXPECT_LT(residual.translation.norm() * 1e3, 0.5);
}

// Points on the plane n . x = d, uniform over a rectangle around `centre`.
void SamplePlane(uint64_t seed, int n, const Eigen::Vector3d& normal, const Eigen::Vector3d& centre,
                 double half_a, double half_b, std::vector<Eigen::Vector3f>* pts,
                 std::vector<Eigen::Vector3f>* nrm) {
  Rng rng(seed);
  const Eigen::Vector3d a = normal.unitOrthogonal(), b = normal.cross(a);
  for (int i = 0; i < n; ++i) {
    pts->push_back((centre + rng.Uniform(-half_a, half_a) * a + rng.Uniform(-half_b, half_b) * b)
                       .cast<float>());
    nrm->push_back(normal.cast<float>());
  }
}

TEST(Icp, DetectPlanesFindsRoomPlanesNotTheHead) {
  std::vector<Eigen::Vector3f> pts, nrm;
  SamplePlane(1, 20000, Eigen::Vector3d(0, 0, -1), Eigen::Vector3d(0, 0, 1.0), 0.8, 0.6, &pts, &nrm);
  SamplePlane(2, 6000, Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0, -1.25, 0.5), 0.8, 0.4, &pts, &nrm);
  Rng rng(3);  // a head: a sphere of radius 0.1 m, no plane
  for (int i = 0; i < 8000; ++i) {
    Eigen::Vector3d d(rng.Normal(), rng.Normal(), -std::abs(rng.Normal()));
    d.normalize();
    pts.push_back((Eigen::Vector3d(0, 0, 0) + 0.1 * d).cast<float>());
    nrm.push_back(d.cast<float>());
  }
  std::vector<int> all(pts.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  const std::vector<Plane> planes = DetectPlanes(pts, nrm, all, IcpOptions());
  ASSERT_EQ(planes.size(), 2u);
  EXPECT_GT(std::abs(planes[0].normal.z()), 0.9999);
  EXPECT_NEAR(planes[0].offset * planes[0].normal.z(), 1.0, 1e-4);
  EXPECT_EQ(planes[0].inliers.size(), 20000u);
  EXPECT_GT(std::abs(planes[1].normal.y()), 0.9999);
  EXPECT_NEAR(planes[1].offset * planes[1].normal.y(), -1.25, 1e-4);
}

// A sphere and a wall leave the roll about the wall's normal through the
// sphere's centre free; each cloud sees a different patch of the floor (no
// nearest-neighbour overlap there). Infinite-plane constraints in both
// directions (source points on the target's floor, target points on the
// source's floor) recover the roll.
TEST(Icp, PlaneConstraintsFixWhatTheOverlapLeavesFree) {
  std::vector<Eigen::Vector3f> target, tn, source, sn;
  auto head_and_wall = [](uint64_t seed, std::vector<Eigen::Vector3f>* p,
                          std::vector<Eigen::Vector3f>* n) {
    Rng rng(seed);
    for (int i = 0; i < 10000; ++i) {
      Eigen::Vector3d d(rng.Normal(), rng.Normal(), -std::abs(rng.Normal()));
      d.normalize();
      p->push_back((Eigen::Vector3d(0, 0, 1.0) + 0.1 * d).cast<float>());
      n->push_back(d.cast<float>());
    }
    SamplePlane(seed + 10, 10000, Eigen::Vector3d(0, 0, -1), Eigen::Vector3d(0, 0, 2.0), 0.6, 0.6,
                p, n);
  };
  head_and_wall(1, &target, &tn);
  head_and_wall(2, &source, &sn);
  SamplePlane(3, 3000, Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(-0.5, -0.6, 1.5), 0.2, 0.3, &target,
              &tn);
  SamplePlane(4, 3000, Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0.5, -0.6, 1.5), 0.2, 0.3, &source,
              &sn);
  // Roll 0.5 deg about the z axis through the sphere's centre.
  const Rigid3 about = Rigid3::FromAxisAngle(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 1.0));
  const Rigid3 error = about * Rigid3::FromAxisAngle(Eigen::Vector3d(0, 0, 0.5 * M_PI / 180.0),
                                                     Eigen::Vector3d::Zero()) *
                       about.Inverse();
  for (size_t i = 0; i < source.size(); ++i) {
    source[i] = error * source[i];
    sn[i] = (error.rotation * sn[i].cast<double>()).cast<float>();
  }
  IcpOptions options;
  options.min_plane_points = 1000;
  options.min_plane_extent_m = 0.3;
  auto all = [](size_t n) {
    std::vector<int> v(n);
    for (size_t i = 0; i < n; ++i) v[i] = static_cast<int>(i);
    return v;
  };
  const std::vector<Plane> tp = DetectPlanes(target, tn, all(target.size()), options);
  const std::vector<Plane> sp = DetectPlanes(source, sn, all(source.size()), options);
  ASSERT_EQ(tp.size(), 2u);
  ASSERT_EQ(sp.size(), 2u);
  const Plane& target_floor = std::abs(tp[0].normal.y()) > 0.9 ? tp[0] : tp[1];
  const Plane& source_floor = std::abs(sp[0].normal.y()) > 0.9 ? sp[0] : sp[1];
  std::vector<PlaneConstraint> planes(2);
  planes[0].normal = target_floor.normal;
  planes[0].offset = target_floor.offset;
  for (int k : source_floor.inliers) planes[0].points.push_back(source[k]);
  planes[1].normal = source_floor.normal;
  planes[1].offset = source_floor.offset;
  planes[1].on_source_plane = true;
  for (int k : target_floor.inliers) planes[1].points.push_back(target[k]);

  CloudKdTree index(&target);
  const IcpResult without = AlignPointToPlane(source, sn, target, tn, index, options);
  const IcpResult with = AlignPointToPlane(source, sn, target, tn, index, options, planes);
  const double roll_without = RotationDistance(without.target_from_source * error, Rigid3());
  const double roll_with = RotationDistance(with.target_from_source * error, Rigid3());
  EXPECT_GT(roll_without * 180 / M_PI, 0.3);  // the overlap alone cannot see the roll
  EXPECT_LT(roll_with * 180 / M_PI, 0.02);
  EXPECT_LT((with.target_from_source * error).translation.norm() * 1e3, 0.3);
}

// Two sensors like the rig's back and left: a sphere of "hair" both see in
// part, a wall (z normal) and a floor (y normal) that cannot fix x. Each
// sensor's hair points are pushed `bias` along its own rays (the ToF bias).
struct HairScene {
  std::vector<Eigen::Vector3f> pts, nrm;
  IcpPointTags tags;
};
HairScene SampleHairScene(uint64_t seed, const Eigen::Vector3d& eye, double bias) {
  Rng rng(seed);
  HairScene s;
  const Eigen::Vector3d c(0, 0, 1.0);
  auto add = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& n, bool hair) {
    const Eigen::Vector3d ray = (p - eye).normalized();
    if (-ray.dot(n) < 0.3) return;  // the sensor does not see it (or only at grazing)
    s.pts.push_back((p + (hair ? bias : 0.0) * ray).cast<float>());
    s.nrm.push_back(n.cast<float>());
    s.tags.hair.push_back(hair);
    s.tags.ray.push_back(ray.cast<float>());
  };
  for (int i = 0; i < 60000; ++i) {
    const double u = rng.Uniform();
    if (u < 0.5) {
      Eigen::Vector3d d(rng.Normal(), rng.Normal(), rng.Normal());
      d.normalize();
      add(c + 0.1 * d, d, true);
    } else if (u < 0.8) {
      add(Eigen::Vector3d(rng.Uniform(-0.5, 0.5), rng.Uniform(-0.4, 0.3), 1.4), Eigen::Vector3d(0, 0, -1),
          false);
    } else {
      add(Eigen::Vector3d(rng.Uniform(-0.5, 0.5), 0.3, rng.Uniform(0.6, 1.4)), Eigen::Vector3d(0, -1, 0),
          false);
    }
  }
  return s;
}

TEST(Icp, FixedHairBiasIsRemoved) {
  const double bias = 0.004;
  const HairScene target = SampleHairScene(11, Eigen::Vector3d(0, -0.1, 0.2), bias);  // "back"
  HairScene source = SampleHairScene(12, Eigen::Vector3d(0.8, -0.1, 1.0), bias);       // "left"
  const Rigid3 error = Rigid3::FromAxisAngle(Eigen::Vector3d(0.2, 1, -0.3).normalized() * (0.5 * M_PI / 180.0),
                                             Eigen::Vector3d(0.006, -0.004, 0.005));
  for (size_t i = 0; i < source.pts.size(); ++i) {
    source.pts[i] = error * source.pts[i];
    source.nrm[i] = (error.rotation * source.nrm[i].cast<double>()).cast<float>();
    source.tags.ray[i] = (error.rotation * source.tags.ray[i].cast<double>()).cast<float>();
  }
  IcpOptions options;
  options.hair_bias = "none";
  options.max_iterations = 100;
  const CloudKdTree raw_index(&target.pts);
  const IcpResult plain = AlignPointToPlane(source.pts, source.nrm, target.pts, target.nrm, raw_index,
                                            options, {}, source.tags, target.tags);
  const std::vector<Eigen::Vector3f> tc = RemoveHairBias(target.pts, target.tags, bias);
  const std::vector<Eigen::Vector3f> sc = RemoveHairBias(source.pts, source.tags, bias);
  const CloudKdTree index(&tc);
  const IcpResult fixed = AlignPointToPlane(sc, source.nrm, tc, target.nrm, index, options, {},
                                            source.tags, target.tags);
  ASSERT_FALSE(plain.failed);
  ASSERT_FALSE(fixed.failed);
  const double plain_mm = (plain.target_from_source * error).translation.norm() * 1e3;
  const double fixed_mm = (fixed.target_from_source * error).translation.norm() * 1e3;
  EXPECT_GT(plain_mm, 1.0);  // the biased hair alone decides x
  EXPECT_LT(fixed_mm, 0.3);
  EXPECT_LT(RotationDistance(fixed.target_from_source * error, Rigid3()) * 180 / M_PI, 0.03);
}

TEST(Icp, HairMaskMarksHairPoints) {
  auto pinhole = [](int w, int h, double f, double cx, double cy) {
    CameraModel m;
    m.width = w, m.height = h, m.fx = m.fy = f, m.cx = cx, m.cy = cy;
    return m;
  };
  Sensor sensor;
  sensor.depth_camera = pinhole(8, 6, 10, 3.5, 2.5);
  sensor.color_camera = pinhole(16, 12, 20, 7.5, 5.5);  // color_from_depth = identity
  SensorCloud cloud;
  cloud.points_depth = cv::Mat(6, 8, CV_32FC3, cv::Scalar(0, 0, 1));
  // (-0.24, -0.04, 1) projects to color pixel (7.5 - 4.8, 5.5 - 0.8) = (2.7, 4.7) -> (3, 5).
  cloud.points_depth.at<cv::Vec3f>(2, 1) = cv::Vec3f(-0.24f, -0.04f, 1.0f);
  cloud.pixel = {2 * 8 + 1, 0};
  cv::Mat mask(12, 16, CV_8UC1, cv::Scalar(0));
  mask(cv::Rect(1, 3, 4, 4)).setTo(255);
  const std::vector<uint8_t> hair = HairFlags(sensor, cloud, {0, 1}, mask);
  ASSERT_EQ(hair.size(), 2u);
  EXPECT_EQ(hair[0], 1);
  EXPECT_EQ(hair[1], 0);  // pixel 0 at (0, 0, 1) maps to color (7.5, 5.5): not hair
  EXPECT_THROW(HairFlags(sensor, cloud, {0}, cv::Mat(3, 3, CV_8UC1)), Error);
}

// The back sensor's floor: a 6 cm sliver at the wall corner. Its normal is
// poorly fixed about the long axis, so it is not a plane constraint.
TEST(Icp, DetectPlanesSkipsNarrowStrips) {
  std::vector<Eigen::Vector3f> pts, nrm;
  SamplePlane(1, 20000, Eigen::Vector3d(0, 0, -1), Eigen::Vector3d(0, 0, 1.0), 0.8, 0.6, &pts, &nrm);
  // The floor's in-plane axes are x (half 1 m) and z (half 3 cm): width 2 sigmas = 3.5 cm.
  SamplePlane(2, 2000, Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0, -1.25, 0.97), 1.0, 0.03, &pts, &nrm);
  std::vector<int> all(pts.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  IcpOptions options;
  const std::vector<Plane> planes = DetectPlanes(pts, nrm, all, options);
  ASSERT_EQ(planes.size(), 1u);
  EXPECT_GT(std::abs(planes[0].normal.z()), 0.9999);
  EXPECT_NEAR(planes[0].width_m, 2 * 0.6 / std::sqrt(3.0), 0.02);
  options.min_plane_width_m = 0;
  const std::vector<Plane> both = DetectPlanes(pts, nrm, all, options);
  ASSERT_EQ(both.size(), 2u);
  EXPECT_NEAR(both[1].width_m, 2 * 0.03 / std::sqrt(3.0), 0.003);
}

TEST(Icp, PlaneInliersTakeThePlaneNormal) {
  Plane plane;
  plane.normal = Eigen::Vector3d(0, 0.6, -0.8);
  plane.inliers = {0, 2};
  std::vector<Eigen::Vector3f> normals(3, Eigen::Vector3f(1, 0, 0));
  AssignPlaneNormals({plane}, &normals);
  EXPECT_FLOAT_EQ(normals[0].y(), 0.6f);
  EXPECT_FLOAT_EQ(normals[2].z(), -0.8f);
  EXPECT_FLOAT_EQ(normals[1].x(), 1.0f);  // not an inlier: its own normal
  plane.inliers = {3};
  EXPECT_THROW(AssignPlaneNormals({plane}, &normals), Error);
}

// A Kinect v2 depth sensor at `world_from_depth` (no color image needed).
Sensor DepthSensor(const std::string& name, const Rigid3& world_from_depth) {
  return KinectV2TestSensor(name, world_from_depth);
}

// Depth (mm) of a room corner and a head: a wall z = 1.5 m, a floor y = 0.3 m
// (y down), a sphere of radius 0.15 m at (0, 0, 1) (the "head"). Pixels on
// the sphere in rows [band_y0, band_y1) are mixed depth, as where hair mixes
// with what is behind it: all lie band_mm / 4 too far, every other one
// (checkerboard) band_mm more.
SensorFrames RenderRoom(const Sensor& s, int band_y0, int band_y1, double band_mm) {
  const CameraModel& dc = s.depth_camera;
  const std::vector<Eigen::Vector3f> rays = dc.PixelRays();
  SensorFrames f;
  f.depth_mm = cv::Mat(dc.height, dc.width, CV_16UC1, cv::Scalar(0));
  const Eigen::Vector3d eye = s.world_from_depth.translation, c(0, 0, 1.0);
  for (int y = 0; y < dc.height; ++y)
    for (int x = 0; x < dc.width; ++x) {
      const Eigen::Vector3d r = rays[y * dc.width + x].cast<double>();  // z = 1 in the depth frame
      const Eigen::Vector3d d = s.world_from_depth.rotation * r;       // world, length |r|
      double t = std::numeric_limits<double>::infinity();
      if (d.z() > 1e-9) t = std::min(t, (1.5 - eye.z()) / d.z());
      if (d.y() > 1e-9) t = std::min(t, (0.3 - eye.y()) / d.y());
      // Sphere: |eye + t d - c|^2 = r^2, nearest root.
      const Eigen::Vector3d oc = eye - c;
      const double a = d.squaredNorm(), b = oc.dot(d), cc = oc.squaredNorm() - 0.15 * 0.15;
      const double disc = b * b - a * cc;
      bool sphere = false;
      if (disc > 0) {
        const double ts = (-b - std::sqrt(disc)) / a;
        if (ts > 0 && ts < t) t = ts, sphere = true;
      }
      if (!std::isfinite(t)) continue;
      double z_mm = t * 1e3;  // planar depth: the ray's depth-frame z is 1
      if (sphere && y >= band_y0 && y < band_y1) z_mm += band_mm * ((x + y) % 2 == 1 ? 1.25 : 0.25);
      if (z_mm < 4500) f.depth_mm.at<uint16_t>(y, x) = static_cast<uint16_t>(std::lround(z_mm));
    }
  return f;
}

// A depth pixel that mixes two surfaces: its window fits no plane, so it is
// not an ICP point, though no neighbour is a depth jump.
TEST(Icp, SelectIcpPointsDropsMixedDepth) {
  const Sensor s = DepthSensor("a", Rigid3());
  SensorFrames f;
  f.depth_mm = cv::Mat(s.depth_camera.height, s.depth_camera.width, CV_16UC1, cv::Scalar(1000));
  for (int y = 0; y < f.depth_mm.rows; ++y)
    for (int x = 240; x < 272; ++x)
      if ((x + y) % 2) f.depth_mm.at<uint16_t>(y, x) = 1012;  // 12 mm: below the 30 mm jump
  const SensorCloud cloud = BuildSensorCloud(s, f, PointCloudOptions());
  auto count = [&](const IcpOptions& o, int x0, int x1) {
    int n = 0;
    for (const int k : SelectIcpPoints(cloud, s.world_from_depth, o)) {
      const int w = cloud.points_depth.cols;
      const int x = cloud.pixel[k] % w, y = cloud.pixel[k] / w;
      n += x >= x0 && x < x1 && y >= 100 && y < 300;
    }
    return n;
  };
  IcpOptions without;
  without.max_fit_rms_m = 0;
  EXPECT_GT(count(without, 240, 272), 32 * 200 * 8 / 10);  // the band is kept without the rule
  const IcpOptions with;
  EXPECT_EQ(count(with, 238, 274), 0);              // the band and the 2 px around it
  EXPECT_EQ(count(with, 150, 230), 80 * 200);       // the plane beside it
}

TEST(Icp, RelativeMixedDepthThresholdFollowsTheNoise) {
  // A plane at 1 m with Gaussian depth noise of 1 and of 2 mm (plus the 1 mm
  // quantisation of depth.png, 0.29 mm rms): the noise-relative threshold is
  // fit_rms_scale times the median window-fit rms, about sqrt(22 / 25) sigma
  // for 25 points and a fitted plane; so it doubles with the noise (an
  // absolute threshold would not).
  const Sensor s = DepthSensor("a", Rigid3());
  auto threshold = [&](double sigma_mm) {
    SensorFrames f;
    f.depth_mm = cv::Mat(s.depth_camera.height, s.depth_camera.width, CV_16UC1, cv::Scalar(1000));
    Rng rng(7, {static_cast<uint64_t>(sigma_mm * 10)});
    for (int y = 0; y < f.depth_mm.rows; ++y)
      for (int x = 0; x < f.depth_mm.cols; ++x)
        f.depth_mm.at<uint16_t>(y, x) =
            static_cast<uint16_t>(std::lround(1000 + rng.Normal(0, sigma_mm)));
    const SensorCloud cloud = BuildSensorCloud(s, f, PointCloudOptions());
    IcpOptions o;
    o.fit_rms_scale = 2.0;
    o.max_incidence_deg = 90;  // noisy normals: keep every point a candidate
    double t = 0;
    const std::vector<int> kept = SelectIcpPoints(cloud, s.world_from_depth, o, &t);
    EXPECT_GT(kept.size(), cloud.points.size() * 8 / 10);  // noise alone is not mixed depth
    return t;
  };
  const double t1 = threshold(1.0), t2 = threshold(2.0);
  EXPECT_NEAR(t2 / (2.0 * 2e-3), 0.93, 0.08);
  EXPECT_NEAR(t2 / t1, 2.0 / std::sqrt(1 + 1 / 12.0), 0.15);
  IcpOptions absolute;
  double t = 0;
  SensorFrames f;
  f.depth_mm = cv::Mat(s.depth_camera.height, s.depth_camera.width, CV_16UC1, cv::Scalar(1000));
  SelectIcpPoints(BuildSensorCloud(s, f, PointCloudOptions()), s.world_from_depth, absolute, &t);
  EXPECT_DOUBLE_EQ(t, absolute.max_fit_rms_m);
}

// Two sensors 35 degrees apart see a room corner and a head; the upper half
// of the second's head is mixed depth (2 or 8 mm too far) and its
// calibration is 0.5 deg and 5 mm off. With the mixed-depth rule ICP
// recovers the true pose (measured 0.42 mm, 0.001 deg; the rest is the 1 mm
// depth quantisation); without, the band pulls it 1.67 mm off.
TEST(Icp, MixedDepthBandDoesNotPullTheAlignment) {
  const Rigid3 back_pose;
  const Rigid3 side_pose = Rigid3::FromAxisAngle(Eigen::Vector3d(0, -35 * M_PI / 180, 0),
                                                 Eigen::Vector3d(0.57, 0, 0.18));
  std::vector<Sensor> truth{DepthSensor("back", back_pose), DepthSensor("side", side_pose)};
  const SensorFrames back = RenderRoom(truth[0], 0, 0, 0);
  const SensorFrames side = RenderRoom(truth[1], 0, 212, 6.0);
  const Rigid3 error =
      Rigid3::FromAxisAngle(Eigen::Vector3d(0.3, 1, -0.2).normalized() * (0.5 * M_PI / 180),
                            Eigen::Vector3d(0.003, -0.002, 0.0035));
  auto align = [&](const IcpOptions& options) {
    std::vector<Sensor> sensors = truth;
    sensors[1].world_from_depth = error * side_pose;
    PointCloudOptions co;
    co.stride = 2;
    std::vector<SensorCloud> clouds{BuildSensorCloud(sensors[0], back, co),
                                    BuildSensorCloud(sensors[1], side, co)};
    AlignSensors({.reference = "back"}, options, &sensors, &clouds);
    return sensors[1].world_from_depth * side_pose.Inverse();  // remaining error
  };
  const IcpOptions with;
  IcpOptions without = with;
  without.max_fit_rms_m = 0;
  const Rigid3 e_with = align(with), e_without = align(without);
  const double mm_with = (side_pose.translation - e_with * side_pose.translation).norm() * 1e3;
  const double mm_without =
      (side_pose.translation - e_without * side_pose.translation).norm() * 1e3;
  EXPECT_LT(RotationDistance(e_with, Rigid3()) * 180 / M_PI, 0.05);
  EXPECT_LT(mm_with, 0.5);
  EXPECT_GT(mm_without, 0.5);
}

TEST(Icp, TooFewCorrespondencesKeepsCalibration) {
  std::vector<Eigen::Vector3f> target{{0, 0, 1}}, tn{{0, 0, -1}}, source{{5, 5, 5}}, sn{{0, 0, -1}};
  const IcpResult r = AlignPointToPlane(source, sn, target, tn, IcpOptions());
  EXPECT_TRUE(r.failed);
  EXPECT_EQ(RotationDistance(r.target_from_source, Rigid3()), 0.0);
}

TEST(Icp, BadOptionsAreRejected) {
  IcpOptions o;
  o.loss = "l1";
  EXPECT_THROW(o.Check(), Error);
  o = IcpOptions();
  o.final_correspondence_m = 1.0;
  EXPECT_THROW(o.Check(), Error);
  o = IcpOptions();
  o.hair_bias = "guess";
  EXPECT_THROW(o.Check(), Error);
  o = IcpOptions();
  o.hair_bias = "shared";
  o.solver = "ceres";
  EXPECT_THROW(o.Check(), Error);
}

}  // namespace
}  // namespace hairlab
