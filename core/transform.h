// Rigid transforms, named by what they map: `world_from_depth * p_depth` is the
// point in the world frame. Composition reads right to left:
// world_from_color = world_from_depth * depth_from_color.
//
// Camera frames follow OpenCV: x right, y down, z forward (planar depth = z).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/json_io.h"

namespace hairlab {

struct Rigid3 {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  static Rigid3 Identity() { return {}; }
  // Rotation by the axis-angle vector (radians), then translation.
  static Rigid3 FromAxisAngle(const Eigen::Vector3d& axis_angle, const Eigen::Vector3d& t);
  // The camera_from_world of a camera at `eye` looking at `target`, image
  // y axis pointing along -`up` (so `up` is up in the image).
  static Rigid3 CameraLookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                             const Eigen::Vector3d& up);

  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return rotation * p + translation; }
  Eigen::Vector3f operator*(const Eigen::Vector3f& p) const {
    return (rotation * p.cast<double>() + translation).cast<float>();
  }
  // Any other 3-vector expression (e.g. `t * v.cast<double>()`, `t * (ray * z)`),
  // which would otherwise be ambiguous between the two overloads above.
  template <class Derived>
  Eigen::Matrix<typename Derived::Scalar, 3, 1> operator*(const Eigen::MatrixBase<Derived>& p) const {
    using S = typename Derived::Scalar;
    const Eigen::Vector3d pd = p.template cast<double>();
    return (rotation * pd + translation).template cast<S>();
  }
  Rigid3 operator*(const Rigid3& b) const {
    return {rotation * b.rotation, rotation * b.translation + translation};
  }
  Rigid3 Inverse() const {
    const Eigen::Matrix3d rt = rotation.transpose();
    return {rt, -(rt * translation)};
  }
  Eigen::Matrix4d Matrix() const;
  // Axis-angle vector of the rotation (radians).
  Eigen::Vector3d AxisAngle() const;
  // Re-orthonormalises the rotation (after accumulating many products).
  void Orthonormalize();
};

// Angle of the relative rotation a^-1 b in radians; translation difference in metres.
double RotationDistance(const Rigid3& a, const Rigid3& b);
double TranslationDistance(const Rigid3& a, const Rigid3& b);

// JSON: {"rotation": [[r00,r01,r02],[r10,r11,r12],[r20,r21,r22]], "translation_m": [x,y,z]}.
// Reading checks that the rotation is orthonormal (within 1e-6) with det +1.
Json RigidToJson(const Rigid3& t);
Rigid3 RigidFromJson(const Json& j, const std::string& where);

}  // namespace hairlab
