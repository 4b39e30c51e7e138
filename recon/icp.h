// Point-to-plane ICP (the paper's Section 5.1: start from the Kinect
// calibration, then ICP), aligning every other sensor's cloud onto the
// reference sensor's.
//
// Takes a source cloud (points in the world frame of the current calibration)
// and a target cloud with normals; gives `target_from_source`, the correction
// that moves the source onto the target (world_from_depth' = correction *
// world_from_depth). Neighbours come from a nanoflann KD-tree on the target.
// Each iteration minimises sum_i rho(n_i . (T p_i - q_i)) over the rigid T,
// by Gauss-Newton with iteratively re-weighted least squares or by Ceres
// (same residual, the loss as a ceres::LossFunction).
//
// Overlap handling (three sensors around a head overlap only in part):
// correspondences farther than a correspondence distance (annealed from
// `max_correspondence_m` down to `final_correspondence_m`) or with normals
// more than `max_normal_angle_deg` apart are dropped, and the worst
// `trim_fraction` of the remaining residuals are trimmed (trimmed ICP).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/sensor.h"
#include "core/stage.h"
#include "core/transform.h"
#include "recon/point_cloud.h"

namespace hairlab {

struct IcpOptions {
  bool enabled = true;  // off: keep the capture's calibration
  std::string solver = "gauss_newton";  // "gauss_newton" or "ceres"
  std::string loss = "huber";           // "none", "huber" or "cauchy"
  // Robust loss scale: about 2 sigmas of Kinect v2 depth noise at 1 m (1.3 mm).
  double loss_scale_m = 0.003;
  int max_iterations = 25;
  // Correspondence gate, annealed linearly from max to final over the first
  // half of the iterations. 1 degree at 1 m is ~17 mm, plus 10 mm of
  // calibration translation error: the start gate covers both.
  double max_correspondence_m = 0.04;
  double final_correspondence_m = 0.006;
  double trim_fraction = 0.1;          // share of the worst residuals dropped
  double max_normal_angle_deg = 60.0;  // normals this far apart are not the same surface
  int source_stride = 4;               // use every n-th source point (~25k of a 100k cloud)
  // Stop when an update is smaller than both (after the gate has annealed).
  double min_rotation_update_deg = 1e-4;
  double min_translation_update_m = 1e-7;
  int min_correspondences = 50;

  template <class V>
  void Fields(V& v) {
    v("enabled", enabled, "align the non-reference sensors by ICP");
    v("solver", solver, "gauss_newton or ceres");
    v("loss", loss, "robust loss: none, huber, cauchy");
    v("loss_scale_m", loss_scale_m, "robust loss scale (metres)");
    v("max_iterations", max_iterations, "ICP iterations");
    v("max_correspondence_m", max_correspondence_m, "correspondence gate at the start");
    v("final_correspondence_m", final_correspondence_m, "correspondence gate at the end");
    v("trim_fraction", trim_fraction, "share of worst residuals trimmed each iteration");
    v("max_normal_angle_deg", max_normal_angle_deg, "normal compatibility of a correspondence");
    v("source_stride", source_stride, "use every n-th source point");
    v("min_rotation_update_deg", min_rotation_update_deg, "convergence: rotation update");
    v("min_translation_update_m", min_translation_update_m, "convergence: translation update");
    v("min_correspondences", min_correspondences, "fewer: keep the calibration, warn");
  }
  void Check() const;
};

struct IcpResult {
  Rigid3 target_from_source;
  int iterations = 0;
  int correspondences = 0;
  double rmse_m = 0.0;  // point-to-plane, over the kept correspondences
  bool converged = false;
  bool failed = false;  // too few correspondences: identity returned
};

// A KD-tree over a fixed set of points (nanoflann); built once per target.
class CloudKdTree {
 public:
  explicit CloudKdTree(const std::vector<Eigen::Vector3f>* points);
  ~CloudKdTree();
  CloudKdTree(const CloudKdTree&) = delete;
  CloudKdTree& operator=(const CloudKdTree&) = delete;
  // Nearest point index (-1 when empty) and its squared distance.
  int Nearest(const Eigen::Vector3f& query, float* dist_sq) const;
  // All points within `radius`, indices only.
  void Radius(const Eigen::Vector3f& query, float radius, std::vector<int>* out) const;

 private:
  struct Impl;
  Impl* impl_;
};

IcpResult AlignPointToPlane(const std::vector<Eigen::Vector3f>& source,
                            const std::vector<Eigen::Vector3f>& source_normals,
                            const std::vector<Eigen::Vector3f>& target,
                            const std::vector<Eigen::Vector3f>& target_normals,
                            const CloudKdTree& target_index, const IcpOptions& options);
// Convenience: builds the index.
IcpResult AlignPointToPlane(const std::vector<Eigen::Vector3f>& source,
                            const std::vector<Eigen::Vector3f>& source_normals,
                            const std::vector<Eigen::Vector3f>& target,
                            const std::vector<Eigen::Vector3f>& target_normals,
                            const IcpOptions& options);

struct AlignmentSummary {
  StageSummary stage{"icp"};
  std::vector<std::pair<std::string, IcpResult>> per_sensor;
  std::string BriefReport() const { return stage.BriefReport(); }
};

// Aligns every non-reference sensor onto `reference`: updates
// sensors[i].world_from_depth and re-transforms clouds[i] (same order).
AlignmentSummary AlignSensors(const std::string& reference, std::vector<Sensor>* sensors,
                              std::vector<SensorCloud>* clouds, const IcpOptions& options);

}  // namespace hairlab
