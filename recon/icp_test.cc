#include "recon/icp.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/error.h"

#include "core/rng.h"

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
}

}  // namespace
}  // namespace hairlab
