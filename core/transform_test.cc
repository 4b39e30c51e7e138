#include "core/transform.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/error.h"

namespace hairlab {
namespace {

TEST(Transform, ComposeAndInverse) {
  const Rigid3 a = Rigid3::FromAxisAngle({0.1, -0.4, 0.25}, {0.3, -1.2, 2.0});
  const Rigid3 b = Rigid3::FromAxisAngle({-0.7, 0.2, 0.05}, {-0.5, 0.1, 0.9});
  const Eigen::Vector3d p(0.2, 0.7, -1.3);
  EXPECT_LT(((a * b) * p - a * (b * p)).norm(), 1e-12);
  EXPECT_LT((a.Inverse() * (a * p) - p).norm(), 1e-12);
  const Rigid3 id = a * a.Inverse();
  EXPECT_LT((id.rotation - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_LT(id.translation.norm(), 1e-12);
  const Eigen::Vector3f pf = p.cast<float>();
  EXPECT_LT(((a * pf).cast<double>() - a * p).norm(), 1e-5);
  // Expressions (casts, products) are accepted and keep their scalar type.
  const Eigen::Vector3d from_cast = a * pf.cast<double>();
  EXPECT_LT((from_cast - a * pf.cast<double>().eval()).norm(), 1e-12);
  const Eigen::Vector3f from_product = a * (pf * 2.0f);
  EXPECT_LT((from_product.cast<double>() - a * Eigen::Vector3d(p * 2.0)).norm(), 1e-5);
  const Eigen::Matrix4d m = a.Matrix();
  EXPECT_LT(((m * p.homogeneous()).head<3>() - a * p).norm(), 1e-12);
}

TEST(Transform, AxisAngleRoundTripAndDistances) {
  const Eigen::Vector3d aa(0.3, -0.2, 0.6);
  const Rigid3 r = Rigid3::FromAxisAngle(aa, Eigen::Vector3d::Zero());
  EXPECT_LT((r.AxisAngle() - aa).norm(), 1e-12);
  // 90 degrees about z maps x to y.
  const Rigid3 z90 = Rigid3::FromAxisAngle({0, 0, M_PI / 2}, {1, 2, 3});
  EXPECT_LT((z90 * Eigen::Vector3d(1, 0, 0) - Eigen::Vector3d(1, 3, 3)).norm(), 1e-12);
  EXPECT_NEAR(RotationDistance(Rigid3::Identity(), z90), M_PI / 2, 1e-12);
  EXPECT_NEAR(TranslationDistance(Rigid3::Identity(), z90), std::sqrt(14.0), 1e-12);
  // Tiny and near-pi angles stay accurate.
  EXPECT_NEAR(RotationDistance(Rigid3::Identity(), Rigid3::FromAxisAngle({1e-9, 0, 0}, {})), 1e-9,
              1e-15);
  EXPECT_NEAR(RotationDistance(Rigid3::Identity(), Rigid3::FromAxisAngle({0, M_PI - 1e-7, 0}, {})),
              M_PI - 1e-7, 1e-9);
}

TEST(Transform, CameraLookAt) {
  // A camera at -z looking at the origin with +y up (the reference sensor's setup).
  const Rigid3 camera_from_world =
      Rigid3::CameraLookAt({0, 0, -1.2}, {0, 0, 0}, {0, 1, 0});
  const Eigen::Vector3d target = camera_from_world * Eigen::Vector3d(0, 0, 0);
  EXPECT_LT((target - Eigen::Vector3d(0, 0, 1.2)).norm(), 1e-12);
  // World up is image up: camera -y.
  const Eigen::Vector3d up = camera_from_world.rotation * Eigen::Vector3d(0, 1, 0);
  EXPECT_LT((up - Eigen::Vector3d(0, -1, 0)).norm(), 1e-12);
  // Right-handed: det +1, and world -x (the camera's right when looking along +z) is camera +x.
  EXPECT_NEAR(camera_from_world.rotation.determinant(), 1.0, 1e-12);
  const Eigen::Vector3d right = camera_from_world.rotation * Eigen::Vector3d(-1, 0, 0);
  EXPECT_LT((right - Eigen::Vector3d(1, 0, 0)).norm(), 1e-12);
  EXPECT_THROW(Rigid3::CameraLookAt({0, 0, 0}, {0, 1, 0}, {0, 1, 0}), Error);
}

TEST(Transform, Orthonormalize) {
  Rigid3 r = Rigid3::FromAxisAngle({0.2, 0.3, -0.1}, {});
  const Eigen::Matrix3d exact = r.rotation;
  r.rotation(0, 1) += 1e-4;
  r.Orthonormalize();
  EXPECT_LT((r.rotation * r.rotation.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_LT((r.rotation - exact).norm(), 1e-4);
}

TEST(Transform, JsonRoundTripAndValidation) {
  const Rigid3 t = Rigid3::FromAxisAngle({0.01, 0.02, -0.03}, {-0.052, 0.0005, 0.0009});
  const Rigid3 back = RigidFromJson(RigidToJson(t), "t");
  EXPECT_EQ(back.rotation, t.rotation);
  EXPECT_EQ(back.translation, t.translation);

  Json j = RigidToJson(t);
  j["rotation"][0][0] = 2.0;
  EXPECT_THROW(RigidFromJson(j, "t"), Error);
  j = RigidToJson(Rigid3::Identity());
  j["rotation"][0][0] = -1.0;  // a reflection: orthonormal, det -1
  try {
    RigidFromJson(j, "rig.json: world_from_depth");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("rig.json: world_from_depth.rotation"), std::string::npos)
        << e.what();
  }
  j = RigidToJson(t);
  j["translation_m"][1] = nullptr;
  EXPECT_THROW(RigidFromJson(j, "t"), Error);
  j = RigidToJson(t);
  j["translation_m"] = {1, 2};
  EXPECT_THROW(RigidFromJson(j, "t"), Error);
  j = RigidToJson(t);
  j.erase("rotation");
  EXPECT_THROW(RigidFromJson(j, "t"), Error);
  j = RigidToJson(t);
  j["scale"] = 1;
  EXPECT_THROW(RigidFromJson(j, "t"), Error);
  EXPECT_THROW(RigidFromJson(Json::array(), "t"), Error);
}

}  // namespace
}  // namespace hairlab
