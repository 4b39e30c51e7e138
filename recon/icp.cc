#include "recon/icp.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <nanoflann.hpp>

#include "core/error.h"
#include "core/log.h"
#include "core/options.h"
#include "core/parallel.h"

namespace hairlab {

namespace {

struct CloudAdaptor {
  const std::vector<Eigen::Vector3f>* pts;
  size_t kdtree_get_point_count() const { return pts->size(); }
  float kdtree_get_pt(size_t i, size_t d) const { return (*pts)[i][d]; }
  template <class B>
  bool kdtree_get_bbox(B&) const { return false; }
};

using KdTree = nanoflann::KDTreeSingleIndexAdaptor<
    nanoflann::L2_Simple_Adaptor<float, CloudAdaptor>, CloudAdaptor, 3, uint32_t>;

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

struct CloudKdTree::Impl {
  CloudAdaptor adaptor;
  std::unique_ptr<KdTree> tree;
};

CloudKdTree::CloudKdTree(const std::vector<Eigen::Vector3f>* points) : impl_(new Impl) {
  impl_->adaptor.pts = points;
  impl_->tree = std::make_unique<KdTree>(3, impl_->adaptor,
                                         nanoflann::KDTreeSingleIndexAdaptorParams(12));
  if (!points->empty()) impl_->tree->buildIndex();
}

CloudKdTree::~CloudKdTree() { delete impl_; }

int CloudKdTree::Nearest(const Eigen::Vector3f& query, float* dist_sq) const {
  if (impl_->adaptor.pts->empty()) return -1;
  uint32_t index = 0;
  float d2 = 0;
  nanoflann::KNNResultSet<float, uint32_t> result(1);
  result.init(&index, &d2);
  impl_->tree->findNeighbors(result, query.data(), nanoflann::SearchParams());
  if (dist_sq) *dist_sq = d2;
  return static_cast<int>(index);
}

void CloudKdTree::Radius(const Eigen::Vector3f& query, float radius, std::vector<int>* out) const {
  out->clear();
  if (impl_->adaptor.pts->empty()) return;
  std::vector<std::pair<uint32_t, float>> found;
  impl_->tree->radiusSearch(query.data(), radius * radius, found, nanoflann::SearchParams(32, 0, false));
  for (const auto& f : found) out->push_back(static_cast<int>(f.first));
}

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
}

IcpResult AlignPointToPlane(const std::vector<Eigen::Vector3f>& source,
                            const std::vector<Eigen::Vector3f>& source_normals,
                            const std::vector<Eigen::Vector3f>& target,
                            const std::vector<Eigen::Vector3f>& target_normals,
                            const CloudKdTree& index, const IcpOptions& options) {
  HAIRLAB_CHECK(source.size() == source_normals.size() && target.size() == target_normals.size(),
                "ICP: points and normals must have equal sizes");
  IcpResult result;
  std::vector<int> src_ids;
  for (size_t i = 0; i < source.size(); i += options.source_stride) src_ids.push_back(i);
  const int n = static_cast<int>(src_ids.size());
  std::vector<int> match(n);
  std::vector<double> resid(n);
  const double cos_normal = std::cos(options.max_normal_angle_deg * M_PI / 180.0);
  Rigid3 total;
  const int anneal = std::max(1, options.max_iterations / 2);
  for (int it = 0; it < options.max_iterations; ++it) {
    const double frac = std::min(1.0, static_cast<double>(it) / anneal);
    const double gate = options.max_correspondence_m +
                        frac * (options.final_correspondence_m - options.max_correspondence_m);
    const Eigen::Matrix3f rot = total.rotation.cast<float>();
    const Eigen::Vector3f tr = total.translation.cast<float>();
    ParallelForRange(0, n, 512, [&](int64_t b, int64_t e) {
      for (int64_t k = b; k < e; ++k) {
        const int i = src_ids[k];
        const Eigen::Vector3f p = rot * source[i] + tr;
        float d2 = 0;
        const int j = index.Nearest(p, &d2);
        match[k] = -1;
        if (j < 0 || d2 > gate * gate) continue;
        const Eigen::Vector3f np = rot * source_normals[i];
        if (np.dot(target_normals[j]) < cos_normal) continue;
        match[k] = j;
        resid[k] = target_normals[j].dot(p - target[j]);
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
      Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
      for (int k = 0; k < n; ++k) {
        if (match[k] < 0 || std::abs(resid[k]) > trim_at) continue;
        const double r = resid[k];
        double w = 1.0;
        if (options.loss == "huber") w = std::abs(r) <= k_loss ? 1.0 : k_loss / std::abs(r);
        else if (options.loss == "cauchy") w = 1.0 / (1.0 + (r / k_loss) * (r / k_loss));
        const Eigen::Vector3d p = total * Eigen::Vector3d(source[src_ids[k]].cast<double>());
        const Eigen::Vector3d nq = target_normals[match[k]].cast<double>();
        Eigen::Matrix<double, 6, 1> J;
        J << p.cross(nq), nq;
        A.noalias() += w * J * J.transpose();
        g.noalias() += w * r * J;
        sq += r * r;
        ++used;
      }
      const Eigen::Matrix<double, 6, 1> x = A.ldlt().solve(-g);
      omega = x.head<3>();
      dt = x.tail<3>();
    } else {
      double pose[6] = {0, 0, 0, 0, 0, 0};
      ceres::Problem problem;
      for (int k = 0; k < n; ++k) {
        if (match[k] < 0 || std::abs(resid[k]) > trim_at) continue;
        const Eigen::Vector3d p = total * Eigen::Vector3d(source[src_ids[k]].cast<double>());
        ceres::LossFunction* loss = nullptr;
        if (options.loss == "huber") loss = new ceres::HuberLoss(k_loss);
        else if (options.loss == "cauchy") loss = new ceres::CauchyLoss(k_loss);
        problem.AddResidualBlock(
            new ceres::AutoDiffCostFunction<PointToPlaneCost, 1, 6>(new PointToPlaneCost(
                p, Eigen::Vector3d(target[match[k]].cast<double>()),
                Eigen::Vector3d(target_normals[match[k]].cast<double>()))),
            loss, pose);
        sq += resid[k] * resid[k];
        ++used;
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
    if (frac >= 1.0 && omega.norm() * 180.0 / M_PI < options.min_rotation_update_deg &&
        dt.norm() < options.min_translation_update_m) {
      result.converged = true;
      break;
    }
  }
  result.target_from_source = total;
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

AlignmentSummary AlignSensors(const std::string& reference, std::vector<Sensor>* sensors,
                              std::vector<SensorCloud>* clouds, const IcpOptions& options) {
  AlignmentSummary summary;
  summary.stage.enabled = options.enabled;
  StageTimer timer(&summary.stage);
  HAIRLAB_CHECK(sensors->size() == clouds->size(), "AlignSensors: sensors and clouds differ in count");
  int ref = -1;
  for (size_t i = 0; i < sensors->size(); ++i)
    if ((*sensors)[i].name == reference) ref = static_cast<int>(i);
  HAIRLAB_CHECK(ref >= 0, "AlignSensors: reference sensor '", reference, "' is not in the capture");
  if (!options.enabled || sensors->size() < 2) return summary;
  const SensorCloud& target = (*clouds)[ref];
  CloudKdTree index(&target.points);
  for (size_t i = 0; i < sensors->size(); ++i) {
    if (static_cast<int>(i) == ref) continue;
    SensorCloud& src = (*clouds)[i];
    IcpResult r = AlignPointToPlane(src.points, src.normals, target.points, target.normals, index,
                                    options);
    Sensor& s = (*sensors)[i];
    s.world_from_depth = r.target_from_source * s.world_from_depth;
    s.world_from_depth.Orthonormalize();
    src.Transform(s.world_from_depth);
    summary.stage.Count(StrCat(s.name, ".rotation_update_deg"),
                        RotationDistance(Rigid3(), r.target_from_source) * 180.0 / M_PI);
    summary.stage.Count(StrCat(s.name, ".translation_update_mm"),
                        r.target_from_source.translation.norm() * 1e3);
    summary.stage.Count(StrCat(s.name, ".rmse_mm"), r.rmse_m * 1e3);
    summary.stage.Count(StrCat(s.name, ".correspondences"), r.correspondences);
    summary.stage.Count(StrCat(s.name, ".iterations"), r.iterations);
    summary.per_sensor.emplace_back(s.name, r);
  }
  return summary;
}

}  // namespace hairlab
