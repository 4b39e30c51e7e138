#include "recon/icp.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>

#include <Eigen/Eigenvalues>
#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <opencv2/core.hpp>

#include "core/error.h"
#include "core/log.h"
#include "core/math.h"
#include "core/options.h"
#include "core/parallel.h"
#include "core/rng.h"

namespace hairlab {

namespace {

Rigid3 ExpSmall(const Eigen::Vector3d& omega, const Eigen::Vector3d& t) {
  Rigid3 r;
  const double angle = omega.norm();
  if (angle > 0) r.rotation = Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix();
  r.translation = t;
  return r;
}

struct PointToPlaneCost {
  PointToPlaneCost(const Eigen::Vector3d& p, const Eigen::Vector3d& q, const Eigen::Vector3d& n)
      : p_(p), q_(q), n_(n) {}
  template <class T>
  bool operator()(const T* pose, T* residual) const {
    const T p[3] = {T(p_.x()), T(p_.y()), T(p_.z())};
    T rp[3];
    ceres::AngleAxisRotatePoint(pose, p, rp);
    residual[0] = T(n_.x()) * (rp[0] + pose[3] - T(q_.x())) +
                  T(n_.y()) * (rp[1] + pose[4] - T(q_.y())) +
                  T(n_.z()) * (rp[2] + pose[5] - T(q_.z()));
    return true;
  }
  Eigen::Vector3d p_, q_, n_;
};

}  // namespace

void IcpOptions::Check() const {
  HAIRLAB_CHECK(solver == "gauss_newton" || solver == "ceres",
                "solver must be gauss_newton or ceres, got '", solver, "'");
  HAIRLAB_CHECK(loss == "none" || loss == "huber" || loss == "cauchy",
                "loss must be none, huber or cauchy, got '", loss, "'");
  CheckPositive("loss_scale_m", loss_scale_m);
  CheckRange("max_iterations", max_iterations, 1, 1000);
  CheckPositive("max_correspondence_m", max_correspondence_m);
  CheckPositive("final_correspondence_m", final_correspondence_m);
  HAIRLAB_CHECK(final_correspondence_m <= max_correspondence_m,
                "final_correspondence_m must not exceed max_correspondence_m");
  CheckRange("trim_fraction", trim_fraction, 0.0, 0.9);
  CheckRange("max_normal_angle_deg", max_normal_angle_deg, 0.0, 180.0);
  CheckRange("source_stride", source_stride, 1, 1000);
  CheckRange("min_rotation_update_deg", min_rotation_update_deg, 0.0, 10.0);
  CheckRange("min_translation_update_m", min_translation_update_m, 0.0, 1.0);
  CheckRange("min_correspondences", min_correspondences, 6, 100000000);
  CheckRange("max_incidence_deg", max_incidence_deg, 1.0, 90.0);
  CheckRange("edge_margin_px", edge_margin_px, 0, 32);
  CheckPositive("edge_jump_m", edge_jump_m);
  CheckRange("max_fit_rms_m", max_fit_rms_m, 0.0, 1.0);
  CheckRange("fit_rms_scale", fit_rms_scale, 0.0, 100.0);
  CheckRange("fit_radius_px", fit_radius_px, 1, 16);
  CheckRange("max_planes", max_planes, 0, 16);
  CheckPositive("plane_inlier_m", plane_inlier_m);
  CheckRange("min_plane_points", min_plane_points, 3, 100000000);
  CheckRange("min_plane_extent_m", min_plane_extent_m, 0.0, 100.0);
  CheckRange("min_plane_width_m", min_plane_width_m, 0.0, 100.0);
  CheckRange("plane_match_angle_deg", plane_match_angle_deg, 0.0, 90.0);
  CheckPositive("plane_match_offset_m", plane_match_offset_m);
  CheckRange("plane_points", plane_points, 1, 100000000);
  CheckRange("plane_weight", plane_weight, 0.0, 1000.0);
  CheckRange("hair_weight", hair_weight, 0.0, 1000.0);
  HAIRLAB_CHECK(hair_bias == "none" || hair_bias == "fixed" || hair_bias == "shared" ||
                    hair_bias == "per_sensor",
                "hair_bias must be none, fixed, shared or per_sensor, got '", hair_bias, "'");
  HAIRLAB_CHECK(solver == "gauss_newton" || hair_bias == "none" || hair_bias == "fixed",
                "hair_bias '", hair_bias, "' is estimated by the gauss_newton solver only");
  CheckRange("hair_bias_m", hair_bias_m, -0.05, 0.05);
}

IcpResult AlignPointToPlane(const std::vector<Eigen::Vector3f>& source,
                            const std::vector<Eigen::Vector3f>& source_normals,
                            const std::vector<Eigen::Vector3f>& target,
                            const std::vector<Eigen::Vector3f>& target_normals,
                            const CloudKdTree& index, const IcpOptions& options,
                            const std::vector<PlaneConstraint>& planes,
                            const IcpPointTags& source_tags, const IcpPointTags& target_tags) {
  HAIRLAB_CHECK(source.size() == source_normals.size() && target.size() == target_normals.size(),
                "ICP: points and normals must have equal sizes");
  IcpResult result;
  std::vector<int> src_ids;
  for (size_t i = 0; i < source.size(); i += options.source_stride) src_ids.push_back(i);
  const int n = static_cast<int>(src_ids.size());
  std::vector<int> match(n);
  std::vector<double> resid(n);
  const double cos_normal = std::cos(Radians(options.max_normal_angle_deg));
  HAIRLAB_CHECK(source_tags.hair.empty() || (source_tags.hair.size() == source.size() &&
                                              source_tags.ray.size() == source.size()),
                "ICP: source tags must have one hair flag and one ray per point");
  HAIRLAB_CHECK(target_tags.hair.empty() || (target_tags.hair.size() == target.size() &&
                                              target_tags.ray.size() == target.size()),
                "ICP: target tags must have one hair flag and one ray per point");
  const bool src_hair = !source_tags.hair.empty();
  const bool tgt_hair = !target_tags.hair.empty();
  // Estimated hair bias (on top of whatever the caller removed already): a
  // hair point sits `bias` too far along its own sensor's ray, so the
  // corrected point is p - bias * ray (one bias per cloud, metres).
  const bool estimate_bias = options.hair_bias == "shared" || options.hair_bias == "per_sensor";
  double bias_s = 0, bias_t = 0;
  auto src_point = [&](int i) -> Eigen::Vector3f {
    Eigen::Vector3f p = source[i];
    if (src_hair && source_tags.hair[i]) p -= static_cast<float>(bias_s) * source_tags.ray[i];
    return p;
  };
  auto tgt_point = [&](int j) -> Eigen::Vector3f {
    if (tgt_hair && target_tags.hair[j]) return target[j] - static_cast<float>(bias_t) * target_tags.ray[j];
    return target[j];
  };
  Rigid3 total;
  const int anneal = std::max(1, options.max_iterations / 2);
  for (int it = 0; it < options.max_iterations; ++it) {
    const double frac = std::min(1.0, static_cast<double>(it) / anneal);
    const double gate = options.max_correspondence_m +
                        frac * (options.final_correspondence_m - options.max_correspondence_m);
    const Eigen::Matrix3f rot = total.rotation.cast<float>();
    const Eigen::Vector3f tr = total.translation.cast<float>();
    // The search stops at the gate: the smallest float above gate^2, so that
    // a point is found exactly when its squared distance passes d2 <= gate^2
    // (the same matches as an unbounded search followed by that test).
    const double gate_sq = gate * gate;
    float bound = static_cast<float>(gate_sq);
    if (static_cast<double>(bound) <= gate_sq)
      bound = std::nextafter(bound, std::numeric_limits<float>::infinity());
    ParallelForRange(0, n, 512, [&](int64_t b, int64_t e) {
      for (int64_t k = b; k < e; ++k) {
        const int i = src_ids[k];
        const Eigen::Vector3f p = rot * src_point(i) + tr;
        float d2 = 0;
        const int j = index.NearestWithin(p, bound, &d2);
        match[k] = -1;
        if (j < 0 || d2 > gate_sq) continue;
        const Eigen::Vector3f np = rot * source_normals[i];
        if (np.dot(target_normals[j]) < cos_normal) continue;
        match[k] = j;
        resid[k] = target_normals[j].dot(p - tgt_point(j));
      }
    });
    std::vector<double> abs_r;
    for (int k = 0; k < n; ++k)
      if (match[k] >= 0) abs_r.push_back(std::abs(resid[k]));
    if (static_cast<int>(abs_r.size()) < options.min_correspondences) {
      LogWarning("ICP: ", abs_r.size(), " correspondences (need ", options.min_correspondences,
                 "); keeping the calibration");
      result.failed = true;
      result.target_from_source = Rigid3();
      return result;
    }
    double trim_at = std::numeric_limits<double>::infinity();
    if (options.trim_fraction > 0) {
      const size_t keep = static_cast<size_t>((1.0 - options.trim_fraction) * abs_r.size());
      std::nth_element(abs_r.begin(), abs_r.begin() + std::min(keep, abs_r.size() - 1), abs_r.end());
      trim_at = abs_r[std::min(keep, abs_r.size() - 1)];
    }
    const double k_loss = options.loss_scale_m;
    Eigen::Vector3d omega = Eigen::Vector3d::Zero(), dt = Eigen::Vector3d::Zero();
    int used = 0;
    double sq = 0;
    if (options.solver == "gauss_newton") {
      // Unknowns: rotation (3), translation (3), source and target hair bias.
      using Vec8 = Eigen::Matrix<double, 8, 1>;
      Eigen::Matrix<double, 8, 8> A = Eigen::Matrix<double, 8, 8>::Zero();
      Vec8 g = Vec8::Zero();
      for (int k = 0; k < n; ++k) {
        if (match[k] < 0 || std::abs(resid[k]) > trim_at) continue;
        const double r = resid[k];
        double w = 1.0;
        if (src_hair && source_tags.hair[src_ids[k]]) w = options.hair_weight;
        if (options.loss == "huber") w *= std::abs(r) <= k_loss ? 1.0 : k_loss / std::abs(r);
        else if (options.loss == "cauchy") w /= 1.0 + (r / k_loss) * (r / k_loss);
        const int i = src_ids[k], j = match[k];
        const Eigen::Vector3d p = total * Eigen::Vector3d(src_point(i).cast<double>());
        const Eigen::Vector3d nq = target_normals[j].cast<double>();
        Vec8 J = Vec8::Zero();
        J.head<3>() = p.cross(nq);
        J.segment<3>(3) = nq;
        if (estimate_bias) {
          if (src_hair && source_tags.hair[i])
            J[6] = -nq.dot(total.rotation * source_tags.ray[i].cast<double>());
          if (tgt_hair && target_tags.hair[j]) J[7] = nq.dot(target_tags.ray[j].cast<double>());
          if (options.hair_bias == "shared") J[6] += J[7], J[7] = 0;
        }
        A.noalias() += w * J * J.transpose();
        g.noalias() += w * r * J;
        sq += r * r;
        ++used;
      }
      for (const PlaneConstraint& pc : planes) {
        // A source plane moved by `total`: normal m, offset d + m . t.
        const Eigen::Vector3d m = pc.on_source_plane ? Eigen::Vector3d(total.rotation * pc.normal)
                                                     : pc.normal;
        const double d = pc.on_source_plane ? pc.offset + m.dot(total.translation) : pc.offset;
        for (const Eigen::Vector3f& q : pc.points) {
          const Eigen::Vector3d p =
              pc.on_source_plane ? Eigen::Vector3d(q.cast<double>()) : total * Eigen::Vector3d(q.cast<double>());
          const double r = m.dot(p) - d;
          if (std::abs(r) > gate) continue;
          double w = options.plane_weight;
          if (options.loss == "huber") w *= std::abs(r) <= k_loss ? 1.0 : k_loss / std::abs(r);
          else if (options.loss == "cauchy") w /= 1.0 + (r / k_loss) * (r / k_loss);
          Vec8 J = Vec8::Zero();
          // Moving the plane by the update is moving the point by its inverse.
          if (pc.on_source_plane) J.head<6>() << -p.cross(m), -m;
          else J.head<6>() << p.cross(m), m;
          A.noalias() += w * J * J.transpose();
          g.noalias() += w * r * J;
        }
      }
      // Bias unknowns that are not estimated (or unseen) stay put.
      const double scale = std::max(1e-12, A.trace() / 8.0);
      for (int c = 6; c < 8; ++c) A(c, c) += 1e-6 * scale + (A(c, c) == 0 ? 1.0 : 0.0);
      const Vec8 x = A.ldlt().solve(-g);
      omega = x.head<3>();
      dt = x.segment<3>(3);
      if (options.hair_bias == "shared") bias_s += x[6], bias_t += x[6];
      else if (options.hair_bias == "per_sensor") bias_s += x[6], bias_t += x[7];
    } else {
      double pose[6] = {0, 0, 0, 0, 0, 0};
      ceres::Problem problem;
      for (int k = 0; k < n; ++k) {
        if (match[k] < 0 || std::abs(resid[k]) > trim_at) continue;
        const Eigen::Vector3d p = total * Eigen::Vector3d(src_point(src_ids[k]).cast<double>());
        ceres::LossFunction* loss = nullptr;
        if (options.loss == "huber") loss = new ceres::HuberLoss(k_loss);
        else if (options.loss == "cauchy") loss = new ceres::CauchyLoss(k_loss);
        if (src_hair && source_tags.hair[src_ids[k]] && options.hair_weight != 1.0)
          loss = new ceres::ScaledLoss(loss, options.hair_weight, ceres::TAKE_OWNERSHIP);
        problem.AddResidualBlock(
            new ceres::AutoDiffCostFunction<PointToPlaneCost, 1, 6>(new PointToPlaneCost(
                p, Eigen::Vector3d(tgt_point(match[k]).cast<double>()),
                Eigen::Vector3d(target_normals[match[k]].cast<double>()))),
            loss, pose);
        sq += resid[k] * resid[k];
        ++used;
      }
      for (const PlaneConstraint& pc : planes) {
        if (pc.on_source_plane) continue;  // Gauss-Newton only
        for (const Eigen::Vector3f& q : pc.points) {
          const Eigen::Vector3d p = total * Eigen::Vector3d(q.cast<double>());
          if (std::abs(pc.normal.dot(p) - pc.offset) > gate) continue;
          ceres::LossFunction* loss = nullptr;
          if (options.loss == "huber") loss = new ceres::HuberLoss(k_loss);
          else if (options.loss == "cauchy") loss = new ceres::CauchyLoss(k_loss);
          if (options.plane_weight != 1.0)
            loss = new ceres::ScaledLoss(loss, options.plane_weight, ceres::TAKE_OWNERSHIP);
          problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PointToPlaneCost, 1, 6>(
                                       new PointToPlaneCost(p, pc.normal * pc.offset, pc.normal)),
                                   loss, pose);
        }
      }
      ceres::Solver::Options so;
      so.max_num_iterations = 5;
      so.linear_solver_type = ceres::DENSE_QR;
      so.num_threads = 1;
      ceres::Solver::Summary summary;
      ceres::Solve(so, &problem, &summary);
      omega = Eigen::Vector3d(pose[0], pose[1], pose[2]);
      dt = Eigen::Vector3d(pose[3], pose[4], pose[5]);
    }
    // The linearisation is about the current points: the update is applied
    // on the left (rotation about the world origin, then translation).
    const Rigid3 delta = ExpSmall(omega, dt);
    total = delta * total;
    total.Orthonormalize();
    result.iterations = it + 1;
    result.correspondences = used;
    result.rmse_m = used > 0 ? std::sqrt(sq / used) : 0.0;
    if (frac >= 1.0 && Degrees(omega.norm()) < options.min_rotation_update_deg &&
        dt.norm() < options.min_translation_update_m) {
      result.converged = true;
      break;
    }
  }
  result.target_from_source = total;
  result.source_hair_bias_m = bias_s;
  result.target_hair_bias_m = bias_t;
  return result;
}

IcpResult AlignPointToPlane(const std::vector<Eigen::Vector3f>& source,
                            const std::vector<Eigen::Vector3f>& source_normals,
                            const std::vector<Eigen::Vector3f>& target,
                            const std::vector<Eigen::Vector3f>& target_normals,
                            const IcpOptions& options) {
  CloudKdTree index(&target);
  return AlignPointToPlane(source, source_normals, target, target_normals, index, options);
}

std::vector<Plane> DetectPlanes(const std::vector<Eigen::Vector3f>& points,
                                const std::vector<Eigen::Vector3f>& normals,
                                const std::vector<int>& candidates, const IcpOptions& options) {
  std::vector<Plane> out;
  std::vector<int> left = candidates;
  Rng rng(0x91a2e5);
  const double cos_normal = std::cos(Radians(20.0));
  const double tol = options.plane_inlier_m;
  for (int round = 0; round < options.max_planes; ++round) {
    if (static_cast<int>(left.size()) < options.min_plane_points) break;
    // Score hypotheses on a subsample; a hypothesis is one point's tangent plane.
    const int sub_step = std::max<int>(1, static_cast<int>(left.size() / 20000));
    int best_count = 0;
    Eigen::Vector3d best_n = Eigen::Vector3d::UnitZ();
    double best_d = 0;
    for (int hyp = 0; hyp < 200; ++hyp) {
      const int i = left[rng.UniformInt(left.size())];
      const Eigen::Vector3d n = normals[i].cast<double>();
      const double d = n.dot(points[i].cast<double>());
      int count = 0;
      for (size_t k = 0; k < left.size(); k += sub_step) {
        const int j = left[k];
        if (std::abs(n.dot(points[j].cast<double>()) - d) < tol &&
            std::abs(n.dot(normals[j].cast<double>())) > cos_normal)
          ++count;
      }
      if (count > best_count) best_count = count, best_n = n, best_d = d;
    }
    // Refine: least squares over the inliers (twice, the second with the refit plane).
    Plane plane;
    Eigen::Vector3d n = best_n;
    double d = best_d;
    for (int refine = 0; refine < 3; ++refine) {
      plane.inliers.clear();
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (int j : left)
        if (std::abs(n.dot(points[j].cast<double>()) - d) < tol &&
            std::abs(n.dot(normals[j].cast<double>())) > cos_normal) {
          plane.inliers.push_back(j);
          mean += points[j].cast<double>();
        }
      if (static_cast<int>(plane.inliers.size()) < 3) break;
      mean /= plane.inliers.size();
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (int j : plane.inliers) {
        const Eigen::Vector3d e = points[j].cast<double>() - mean;
        cov.noalias() += e * e.transpose();
      }
      cov /= plane.inliers.size();
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
      Eigen::Vector3d nn = es.eigenvectors().col(0);
      if (nn.dot(n) < 0) nn = -nn;
      n = nn;
      d = n.dot(mean);
      plane.extent_m = 2.0 * std::sqrt(std::max(0.0, es.eigenvalues()(2)));
      plane.width_m = 2.0 * std::sqrt(std::max(0.0, es.eigenvalues()(1)));
    }
    if (static_cast<int>(plane.inliers.size()) < options.min_plane_points) break;
    plane.normal = n;
    plane.offset = d;
    std::vector<uint8_t> used(points.size(), 0);
    for (int j : plane.inliers) used[j] = 1;
    std::vector<int> rest;
    for (int j : left)
      if (!used[j]) rest.push_back(j);
    left.swap(rest);
    if (plane.extent_m >= options.min_plane_extent_m && plane.width_m >= options.min_plane_width_m)
      out.push_back(std::move(plane));
  }
  return out;
}

void AssignPlaneNormals(const std::vector<Plane>& planes, std::vector<Eigen::Vector3f>* normals) {
  for (const Plane& p : planes)
    for (const int k : p.inliers) {
      HAIRLAB_CHECK(k >= 0 && k < static_cast<int>(normals->size()),
                    "AssignPlaneNormals: inlier ", k, " outside the ", normals->size(), " normals");
      (*normals)[k] = p.normal.cast<float>();
    }
}

std::vector<int> SelectIcpPoints(const SensorCloud& cloud, const Rigid3& world_from_depth,
                                 const IcpOptions& options, double* fit_threshold_m) {
  const cv::Mat& pd = cloud.points_depth;
  const int w = pd.cols, h = pd.rows;
  // Distance (in pixels, chessboard) to the nearest hole or depth jump.
  cv::Mat bad(h, w, CV_8UC1, cv::Scalar(0));
  const float jump = static_cast<float>(options.edge_jump_m);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float z = pd.at<cv::Vec3f>(y, x)[2];
      if (std::isnan(z)) {
        bad.at<uint8_t>(y, x) = 1;
        continue;
      }
      for (int dy = -1; dy <= 1 && !bad.at<uint8_t>(y, x); ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int qx = x + dx, qy = y + dy;
          if (qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
          const float zq = pd.at<cv::Vec3f>(qy, qx)[2];
          if (!std::isnan(zq) && std::abs(zq - z) > jump) {
            bad.at<uint8_t>(y, x) = 1;
            break;
          }
        }
    }
  // Grow the bad set by the margin (separable max filter).
  const int m = options.edge_margin_px;
  cv::Mat grown = bad;
  if (m > 0) {
    cv::Mat tmp(h, w, CV_8UC1, cv::Scalar(0));
    grown = cv::Mat(h, w, CV_8UC1, cv::Scalar(0));
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        uint8_t v = 0;
        for (int d = -m; d <= m && !v; ++d) {
          const int qx = x + d;
          if (qx >= 0 && qx < w) v = bad.at<uint8_t>(y, qx);
        }
        tmp.at<uint8_t>(y, x) = v;
      }
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        uint8_t v = 0;
        for (int d = -m; d <= m && !v; ++d) {
          const int qy = y + d;
          if (qy >= 0 && qy < h) v = tmp.at<uint8_t>(qy, x);
        }
        grown.at<uint8_t>(y, x) = v;
      }
  }
  const double cos_max = std::cos(Radians(options.max_incidence_deg));
  const Eigen::Vector3f eye = world_from_depth.translation.cast<float>();
  std::vector<int> out;
  for (size_t i = 0; i < cloud.points.size(); ++i) {
    const int y = cloud.pixel[i] / w, x = cloud.pixel[i] % w;
    if (grown.at<uint8_t>(y, x)) continue;
    const Eigen::Vector3f ray = (cloud.points[i] - eye).normalized();
    if (-ray.dot(cloud.normals[i]) < cos_max) continue;
    out.push_back(static_cast<int>(i));
  }
  const bool relative = options.fit_rms_scale > 0;
  if (fit_threshold_m) *fit_threshold_m = 0;
  if (!relative && options.max_fit_rms_m <= 0) return out;
  // Mixed pixels: a window whose points are no plane within the noise (a
  // depth pixel mixing hair with the neck or wall behind it).
  const cv::Mat rms = WindowPlaneFitRms(pd, options.fit_radius_px);
  double threshold = options.max_fit_rms_m;
  if (relative) {
    cv::Mat where(h, w, CV_8UC1, cv::Scalar(0));
    for (const int i : out) where.at<uint8_t>(cloud.pixel[i] / w, cloud.pixel[i] % w) = 1;
    threshold = options.fit_rms_scale * MedianFitRms(rms, where);
  }
  if (fit_threshold_m) *fit_threshold_m = threshold;
  std::vector<int> kept;
  for (const int i : out) {
    const double r = rms.at<double>(cloud.pixel[i] / w, cloud.pixel[i] % w);
    if (std::isfinite(r) && r <= threshold) kept.push_back(i);  // NaN: under 4 window points
  }
  return kept;
}

std::vector<uint8_t> HairFlags(const Sensor& sensor, const SensorCloud& cloud,
                               const std::vector<int>& indices, const cv::Mat& hair_mask) {
  std::vector<uint8_t> out(indices.size(), 0);
  if (hair_mask.empty()) return out;
  HAIRLAB_CHECK(hair_mask.type() == CV_8UC1 && hair_mask.cols == sensor.color_camera.width &&
                    hair_mask.rows == sensor.color_camera.height,
                "ICP: sensor '", sensor.name, "': the hair mask must be CV_8UC1 at color size ",
                sensor.color_camera.width, "x", sensor.color_camera.height);
  const int w = cloud.points_depth.cols;
  for (size_t s = 0; s < indices.size(); ++s) {
    const int pix = cloud.pixel[indices[s]];
    const cv::Vec3f& pd = cloud.points_depth.at<cv::Vec3f>(pix / w, pix % w);
    const Eigen::Vector3d pc = sensor.color_from_depth * Eigen::Vector3d(pd[0], pd[1], pd[2]);
    if (pc.z() <= 1e-3) continue;
    const Eigen::Vector2d px = sensor.color_camera.Project(pc);
    const int x = static_cast<int>(std::lround(px.x())), y = static_cast<int>(std::lround(px.y()));
    if (x < 0 || y < 0 || x >= hair_mask.cols || y >= hair_mask.rows) continue;
    out[s] = hair_mask.at<uint8_t>(y, x) != 0;
  }
  return out;
}

std::vector<Eigen::Vector3f> RemoveHairBias(const std::vector<Eigen::Vector3f>& points,
                                            const IcpPointTags& tags, double bias_m) {
  std::vector<Eigen::Vector3f> out = points;
  if (tags.hair.empty()) return out;
  HAIRLAB_CHECK(tags.hair.size() == points.size() && tags.ray.size() == points.size(),
                "RemoveHairBias: tags must have one hair flag and one ray per point");
  for (size_t k = 0; k < out.size(); ++k)
    if (tags.hair[k]) out[k] -= static_cast<float>(bias_m) * tags.ray[k];
  return out;
}

void AlignSensors(const AlignInputs& inputs, const IcpOptions& options,
                  std::vector<Sensor>* sensors, std::vector<SensorCloud>* clouds,
                  std::vector<IcpSummary>* summaries) {
  const std::string& reference = inputs.reference;
  const std::vector<cv::Mat>& hair_masks = inputs.hair_masks;
  HAIRLAB_CHECK(sensors->size() == clouds->size(), "AlignSensors: sensors and clouds differ in count");
  const int ns = static_cast<int>(sensors->size());
  std::vector<IcpSummary> local;
  std::vector<IcpSummary>& sums = summaries ? *summaries : local;
  sums.assign(ns, IcpSummary());
  for (IcpSummary& s : sums) s.enabled = options.enabled;
  int ref = -1;
  for (size_t i = 0; i < sensors->size(); ++i)
    if ((*sensors)[i].name == reference) ref = static_cast<int>(i);
  HAIRLAB_CHECK(ref >= 0, "AlignSensors: reference sensor '", reference, "' is not in the capture");
  if (!options.enabled || sensors->size() < 2) return;
  // Reliable points and room planes per sensor, in the calibration's world frame.
  HAIRLAB_CHECK(hair_masks.empty() || static_cast<int>(hair_masks.size()) == ns,
                "AlignSensors: ", hair_masks.size(), " hair masks for ", ns, " sensors");
  std::vector<std::vector<Eigen::Vector3f>> pts(ns), nrm(ns);
  std::vector<std::vector<Plane>> planes(ns);
  std::vector<IcpPointTags> tags(ns);
  std::vector<double> fit_threshold(ns, 0.0);
  // The masks only matter when hair is treated apart; the paper's ICP (the
  // default) skips projecting every point into the color image.
  const bool use_hair =
      !hair_masks.empty() && (options.hair_bias != "none" || options.hair_weight != 1.0);
  ParallelFor(0, ns, [&](int64_t i) {
    StageTimer timer(&sums[i]);
    const SensorCloud& c = (*clouds)[i];
    std::vector<int> sel =
        SelectIcpPoints(c, (*sensors)[i].world_from_depth, options, &fit_threshold[i]);
    if (options.use_planes) planes[i] = DetectPlanes(c.points, c.normals, sel, options);
    const Eigen::Vector3f eye = (*sensors)[i].world_from_depth.translation.cast<float>();
    for (const int k : sel) {
      pts[i].push_back(c.points[k]), nrm[i].push_back(c.normals[k]);
      if (use_hair) tags[i].ray.push_back((c.points[k] - eye).normalized());
    }
    if (use_hair) tags[i].hair = HairFlags((*sensors)[i], c, sel, hair_masks[i]);
    // The prior bias is removed before the target's KD-tree is built (the
    // estimated modes refine it from there).
    if (options.hair_bias != "none") pts[i] = RemoveHairBias(pts[i], tags[i], options.hair_bias_m);
    for (Plane& p : planes[i])  // inliers as indices into pts[i]
      for (int& k : p.inliers) k = static_cast<int>(std::lower_bound(sel.begin(), sel.end(), k) - sel.begin());
    // A plane's normal is far better than a point's (noise over a few
    // pixels): noisy wall normals would couple wall noise into motions the
    // wall cannot constrain (a side sensor's viewing axis).
    if (options.plane_normals) AssignPlaneNormals(planes[i], &nrm[i]);
  });
  for (int i = 0; i < ns; ++i) {
    sums[i].planes = static_cast<int64_t>(planes[i].size());
    sums[i].fit_rms_threshold_mm = fit_threshold[i] * 1e3;
  }
  CloudKdTree index(&pts[ref]);
  const double cos_match = std::cos(Radians(options.plane_match_angle_deg));
  for (int i = 0; i < ns; ++i) {
    if (i == ref) continue;
    const auto t_solve = std::chrono::steady_clock::now();
    IcpSummary& sum = sums[i];
    // Every plane of either cloud pulls the other cloud's points that lie
    // near it (within the match offset and angle; the angle is loose as a
    // room plane's points near a corner have mixed normals).
    std::vector<PlaneConstraint> constraints;
    auto gather = [&](const Plane& plane, int other, bool on_source) {
      PlaneConstraint pc;
      pc.normal = plane.normal;
      pc.offset = plane.offset;
      pc.on_source_plane = on_source;
      std::vector<int> near;
      for (size_t k = 0; k < pts[other].size(); ++k)
        if (std::abs(plane.normal.dot(pts[other][k].cast<double>()) - plane.offset) <
                options.plane_match_offset_m &&
            std::abs(plane.normal.dot(nrm[other][k].cast<double>())) > cos_match)
          near.push_back(static_cast<int>(k));
      if (static_cast<int>(near.size()) < options.min_plane_points / 4) return;
      const size_t step = std::max<size_t>(1, near.size() / options.plane_points);
      for (size_t k = 0; k < near.size(); k += step) pc.points.push_back(pts[other][near[k]]);
      constraints.push_back(std::move(pc));
    };
    for (const Plane& tp : planes[ref]) gather(tp, i, false);
    if (options.solver == "gauss_newton")
      for (const Plane& sp : planes[i]) gather(sp, ref, true);
    sum.matched_planes = static_cast<int64_t>(constraints.size());
    IcpResult r = AlignPointToPlane(pts[i], nrm[i], pts[ref], nrm[ref], index, options, constraints,
                                    tags[i], tags[ref]);
    if (options.hair_bias != "none") {
      r.source_hair_bias_m += options.hair_bias_m;
      r.target_hair_bias_m += options.hair_bias_m;
    }
    SensorCloud& src = (*clouds)[i];
    Sensor& s = (*sensors)[i];
    s.world_from_depth = r.target_from_source * s.world_from_depth;
    s.world_from_depth.Orthonormalize();
    src.Transform(s.world_from_depth);
    sum.rotation_update_deg = Degrees(RotationDistance(Rigid3(), r.target_from_source));
    sum.translation_update_mm = r.target_from_source.translation.norm() * 1e3;
    sum.rmse_mm = r.rmse_m * 1e3;
    sum.correspondences = r.correspondences;
    sum.iterations = r.iterations;
    if (options.hair_bias != "none") {
      sum.hair_bias_mm = r.source_hair_bias_m * 1e3;
      sum.reference_hair_bias_mm = r.target_hair_bias_m * 1e3;
    }
    sum.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t_solve).count();
  }
}

}  // namespace hairlab
