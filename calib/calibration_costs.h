// The residuals of the rig calibration's joint solve (Ceres auto-diff cost
// functions) and the pose parameter blocks they read: a rigid transform as a
// 6-vector (axis-angle, translation). CornerCost is a board corner's
// reprojection error in the camera that saw it; PlaneMomentCost is one
// sensor's depth pixels on the board in one view, summed into one 7-residual
// block. Internal to calib/.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>

#include <ceres/rotation.h>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/transform.h"

namespace hairlab::calib_internal {

using PoseParams = std::array<double, 6>;

// 6-vector (axis-angle, translation) <-> Rigid3.
inline void ToParams(const Rigid3& t, double* p) {
  const Eigen::Vector3d aa = t.AxisAngle();
  for (int i = 0; i < 3; ++i) {
    p[i] = std::isfinite(aa[i]) ? aa[i] : 0.0;
    p[3 + i] = t.translation[i];
  }
}
inline Rigid3 FromParams(const double* p) {
  return Rigid3::FromAxisAngle(Eigen::Vector3d(p[0], p[1], p[2]),
                               Eigen::Vector3d(p[3], p[4], p[5]));
}

template <class T>
void Transform(const T* pose, const T* in, T* out) {
  ceres::AngleAxisRotatePoint(pose, in, out);
  out[0] += pose[3];
  out[1] += pose[4];
  out[2] += pose[5];
}

// Brown-Conrady projection, as CameraModel::Project.
template <class T>
void ProjectTo(const CameraModel& c, const T* p, T* uv) {
  const T x = p[0] / p[2], y = p[1] / p[2];
  const Distortion& d = c.distortion;
  const T x2 = x * x, y2 = y * y, xy = x * y, r2 = x2 + y2;
  const T radial = T(1) + r2 * (T(d.k1) + r2 * (T(d.k2) + r2 * T(d.k3)));
  const T xd = x * radial + T(2 * d.p1) * xy + T(d.p2) * (r2 + T(2) * x2);
  const T yd = y * radial + T(d.p1) * (r2 + T(2) * y2) + T(2 * d.p2) * xy;
  uv[0] = T(c.fx) * xd + T(c.cx);
  uv[1] = T(c.fy) * yd + T(c.cy);
}

// A board corner seen by a camera at the end of a chain of rigid transforms,
// each a 6-vector (axis-angle, translation) parameter block applied in turn to
// the board point: world_from_board, depth_from_world for an IR (depth camera)
// corner, and color_from_depth after them for a color corner. Ceres calls the
// operator() of the block count it is declared with (2 or 3 blocks).
struct CornerCost {
  CornerCost(const CameraModel& c, const Eigen::Vector3d& p, const Eigen::Vector2d& o, double w)
      : camera(c), point(p), observed(o), weight(w) {}
  template <class T>
  bool operator()(const T* world_from_board, const T* depth_from_world, T* r) const {
    const T* chain[] = {world_from_board, depth_from_world};
    return Reproject(chain, r);
  }
  template <class T>
  bool operator()(const T* world_from_board, const T* depth_from_world, const T* color_from_depth,
                  T* r) const {
    const T* chain[] = {world_from_board, depth_from_world, color_from_depth};
    return Reproject(chain, r);
  }
  template <class T, size_t N>
  bool Reproject(const T* const (&chain)[N], T* r) const {
    T p[3] = {T(point.x()), T(point.y()), T(point.z())}, q[3], uv[2];
    for (size_t k = 0; k < N; ++k) {
      Transform(chain[k], p, q);
      std::copy(q, q + 3, p);
    }
    if (!(p[2] > T(1e-6))) return false;
    ProjectTo(camera, p, uv);
    r[0] = T(weight) * (uv[0] - T(observed.x()));
    r[1] = T(weight) * (uv[1] - T(observed.y()));
    return true;
  }
  CameraModel camera;
  Eigen::Vector3d point;
  Eigen::Vector2d observed;
  double weight;
};

// One sensor's depth pixels on the board in one view, as one residual block
// of the joint solve. A pixel i (ray r_i with z = 1, raw depth m_i, noise
// sigma_i) on the board plane {x : n.x = d} of the chain world_from_board,
// depth_from_world has the residual along its ray
//   e_i = (1000 d / (n.r_i) - m_i - offset) / sigma_i    (mm / mm; corrected = raw + offset,
// iai_kinect2's depthShift). Linearised in the ray's slant, c_i = n0.r_i with
// n0 the normal of the solution the pixels were collected on (the normal
// moves by hundredths of a degree in a solve, so c_i / (n.r_i) - 1 is ~1e-6),
//   e_i = w_i q_i.u,   w_i = 1 / (sigma_i c_i),
//   u = (1000 d - n.a - offset n.b, n, offset n),   q_i = (1, -(a_i - a), -(b_i - b)),
// with a_i = m_i r_i, b_i = r_i and a, b their weighted means (for
// conditioning). The sum of e_i^2 is then u^T M u with M = sum w_i^2 q_i q_i^T,
// exactly the squared norm of F u for F = Lambda^1/2 V^T (M = V Lambda V^T):
// thousands of pixels cost one 7-residual block.
struct PlaneMomentCost {
  template <class T>
  bool operator()(const T* world_from_board, const T* depth_from_world, const T* offset_mm,
                  T* r) const {
    const T ez[3] = {T(0), T(0), T(1)}, origin[3] = {T(0), T(0), T(0)};
    T n_world[3], n[3], p_world[3], p[3];
    ceres::AngleAxisRotatePoint(world_from_board, ez, n_world);
    ceres::AngleAxisRotatePoint(depth_from_world, n_world, n);
    Transform(world_from_board, origin, p_world);
    Transform(depth_from_world, p_world, p);
    const T d = n[0] * p[0] + n[1] * p[1] + n[2] * p[2];
    T u[7];
    u[0] = T(1000.0) * d;
    for (int k = 0; k < 3; ++k) {
      u[0] -= n[k] * (T(a_mean[k]) + offset_mm[0] * T(b_mean[k]));
      u[1 + k] = n[k];
      u[4 + k] = offset_mm[0] * n[k];
    }
    for (int i = 0; i < 7; ++i) {
      r[i] = T(0);
      for (int k = 0; k < 7; ++k) r[i] += T(factor(i, k)) * u[k];
    }
    return true;
  }
  Eigen::Matrix<double, 7, 7> factor;  // includes the set's weight and the corner scale
  Eigen::Vector3d a_mean, b_mean;
};

}  // namespace hairlab::calib_internal
