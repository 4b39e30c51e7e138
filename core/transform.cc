#include "core/transform.h"

#include <cmath>

#include "core/error.h"

namespace hairlab {

Rigid3 Rigid3::FromAxisAngle(const Eigen::Vector3d& axis_angle, const Eigen::Vector3d& t) {
  Rigid3 r;
  const double angle = axis_angle.norm();
  if (angle > 0) r.rotation = Eigen::AngleAxisd(angle, axis_angle / angle).toRotationMatrix();
  r.translation = t;
  return r;
}

Rigid3 Rigid3::CameraLookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                            const Eigen::Vector3d& up) {
  const Eigen::Vector3d z = (target - eye).normalized();
  // Image y points down, so the camera's y axis is -up made orthogonal to z.
  Eigen::Vector3d y = -(up - up.dot(z) * z);
  HAIRLAB_CHECK(y.norm() > 1e-12 && std::isfinite(y.norm()),
                "CameraLookAt: 'up' is parallel to the viewing direction");
  y.normalize();
  const Eigen::Vector3d x = y.cross(z);
  // Rows of camera_from_world's rotation are the camera axes in world coordinates.
  Rigid3 r;
  r.rotation.row(0) = x.transpose();
  r.rotation.row(1) = y.transpose();
  r.rotation.row(2) = z.transpose();
  r.translation = -(r.rotation * eye);
  return r;
}

Eigen::Matrix4d Rigid3::Matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation;
  m.topRightCorner<3, 1>() = translation;
  return m;
}

Eigen::Vector3d Rigid3::AxisAngle() const {
  const Eigen::AngleAxisd aa(rotation);
  return aa.axis() * aa.angle();
}

void Rigid3::Orthonormalize() {
  // Nearest rotation in the Frobenius norm (polar decomposition via SVD).
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(rotation, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d u = svd.matrixU();
  const Eigen::Matrix3d v = svd.matrixV();
  if ((u * v.transpose()).determinant() < 0) u.col(2) = -u.col(2);
  rotation = u * v.transpose();
}

double RotationDistance(const Rigid3& a, const Rigid3& b) {
  const Eigen::Matrix3d rel = a.rotation.transpose() * b.rotation;
  // atan2 form stays accurate near 0 and pi where acos((trace - 1) / 2) is not.
  const Eigen::Vector3d axis(rel(2, 1) - rel(1, 2), rel(0, 2) - rel(2, 0), rel(1, 0) - rel(0, 1));
  return std::atan2(0.5 * axis.norm(), 0.5 * (rel.trace() - 1.0));
}

double TranslationDistance(const Rigid3& a, const Rigid3& b) {
  return (a.translation - b.translation).norm();
}

Json RigidToJson(const Rigid3& t) {
  Json j = Json::object();
  Json rows = Json::array();
  for (int r = 0; r < 3; ++r) rows.push_back({t.rotation(r, 0), t.rotation(r, 1), t.rotation(r, 2)});
  j["rotation"] = rows;
  j["translation_m"] = {t.translation.x(), t.translation.y(), t.translation.z()};
  return j;
}

Rigid3 RigidFromJson(const Json& j, const std::string& where) {
  HAIRLAB_CHECK(j.is_object(), where, " must be an object with rotation and translation_m, got ",
                j.dump());
  for (auto it = j.begin(); it != j.end(); ++it) {
    HAIRLAB_CHECK(it.key() == "rotation" || it.key() == "translation_m", where,
                  ": unknown key '", it.key(), "' (valid: rotation, translation_m)");
  }
  Rigid3 t;
  const Json& rot = JsonAt(j, "rotation", where);
  const std::string rwhere = where + ".rotation";
  HAIRLAB_CHECK(rot.is_array() && rot.size() == 3, rwhere, " must be a 3x3 list of rows");
  for (int r = 0; r < 3; ++r) {
    HAIRLAB_CHECK(rot[r].is_array() && rot[r].size() == 3, rwhere, " must be a 3x3 list of rows");
    for (int c = 0; c < 3; ++c) {
      const double v = JsonNumber(rot[r][c], StrCat(rwhere, "[", r, "][", c, "]"));
      HAIRLAB_CHECK(std::isfinite(v), rwhere, "[", r, "][", c, "] must be finite, got ", v);
      t.rotation(r, c) = v;
    }
  }
  const Json& tr = JsonAt(j, "translation_m", where);
  const std::string twhere = where + ".translation_m";
  HAIRLAB_CHECK(tr.is_array() && tr.size() == 3, twhere, " must be a list of 3 numbers");
  for (int i = 0; i < 3; ++i) {
    const double v = JsonNumber(tr[i], StrCat(twhere, "[", i, "]"));
    HAIRLAB_CHECK(std::isfinite(v), twhere, "[", i, "] must be finite, got ", v);
    t.translation[i] = v;
  }
  const double orth = (t.rotation * t.rotation.transpose() - Eigen::Matrix3d::Identity()).norm();
  HAIRLAB_CHECK(orth <= 1e-6, rwhere, " must be orthonormal (|R R^T - I| = ", orth, ")");
  const double det = t.rotation.determinant();
  HAIRLAB_CHECK(det > 0, rwhere, " must be a rotation (det +1), got det ", det);
  return t;
}

}  // namespace hairlab
