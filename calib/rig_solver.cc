#include "calib/rig_solver.h"

#include <cmath>
#include <utility>

#include <ceres/ceres.h>

#include <Eigen/Eigenvalues>

#include "calib/board_labeling.h"
#include "calib/rig_initialisation.h"
#include "core/error.h"

namespace hairlab::calib_internal {

RigSolver::RigSolver(const CaptureInfo& rig, const BoardSpec& board,
                     const CalibrationOptions& options, int num_views)
    : rig_(rig), board_(board), options_(options), num_views_(num_views) {
  const int n = static_cast<int>(rig.sensors.size());
  ref_ = rig.SensorIndex(rig.reference_sensor);
  HAIRLAB_CHECK(ref_ >= 0, "calibrate: the reference sensor '", rig.reference_sensor,
                "' is not one of the capture's sensors");
  depth_from_world_.assign(n, PoseParams{});
  color_from_depth_.assign(n, PoseParams{});
  world_from_board_.assign(num_views, PoseParams{});
  board_known_.assign(num_views, false);
  refine_color_.assign(n, false);
  for (int s = 0; s < n; ++s)
    ToParams(rig.sensors[s].color_from_depth, color_from_depth_[s].data());
  offset_mm_.assign(n, 0.0);
  for (int s = 0; s < n; ++s) offset_mm_[s] = rig.sensors[s].depth_offset_mm;
  object_ = board.ObjectPoints();
}

void RigSolver::Initialise(std::vector<Observation>* obs, std::vector<std::string>* tree_report) {
  InitialPoses init = InitialiseRig(rig_, board_, num_views_, *obs);
  depth_from_world_ = std::move(init.depth_from_world);
  world_from_board_ = std::move(init.world_from_board);
  board_known_ = std::move(init.board_known);
  tree_report->insert(tree_report->end(), init.spanning_tree.begin(), init.spanning_tree.end());
  Relabel(obs);
}

void RigSolver::Relabel(std::vector<Observation>* obs) {
  for (Observation& o : *obs) {
    if (!o.used || !board_known_[o.view]) continue;
    const CameraModel& cam = CameraOf(rig_.sensors[o.sensor], o.cam);
    const auto predicted =
        ProjectBoard(cam, board_, CameraFromWorld(o.sensor, o.cam) * WorldFromBoard(o.view));
    const Labeling best = BestLabeling(board_, predicted, o.corners);
    if (best.turned || best.mirrored) {
      o.corners = Relabeled(board_, o.corners, best);
      o.labeling.turned = o.labeling.turned != best.turned;
      o.labeling.mirrored = o.labeling.mirrored != best.mirrored;
      o.pnp = EstimateBoardPose(cam, board_, o.corners);
    }
  }
}

int RigSolver::Solve(const std::vector<Observation>& obs) {
  const int n = static_cast<int>(rig_.sensors.size());
  ceres::Problem problem;
  // One loss shared by all blocks; the problem owns and deletes it once.
  ceres::LossFunction* loss = new ceres::HuberLoss(options_.huber_px);
  std::vector<int> ir_views(n, 0), color_views(n, 0);
  for (const Observation& o : obs) {
    if (o.used) (o.cam == kIr ? ir_views : color_views)[o.sensor]++;
  }
  for (int s = 0; s < n; ++s) {
    refine_color_[s] = options_.refine_color_from_depth && ir_views[s] > 0 && color_views[s] > 0;
  }
  for (const Observation& o : obs) {
    if (!o.used || !board_known_[o.view]) continue;
    const Sensor& sensor = rig_.sensors[o.sensor];
    for (size_t i = 0; i < o.corners.size(); ++i) {
      if (o.cam == kIr) {
        auto* cost = new ceres::AutoDiffCostFunction<CornerCost, 2, 6, 6>(new CornerCost(
            sensor.depth_camera, object_[i], o.corners[i], options_.ir_weight * o.weight));
        problem.AddResidualBlock(cost, loss, world_from_board_[o.view].data(),
                                 depth_from_world_[o.sensor].data());
      } else {
        auto* cost = new ceres::AutoDiffCostFunction<CornerCost, 2, 6, 6, 6>(
            new CornerCost(sensor.color_camera, object_[i], o.corners[i], o.weight));
        problem.AddResidualBlock(cost, loss, world_from_board_[o.view].data(),
                                 depth_from_world_[o.sensor].data(),
                                 color_from_depth_[o.sensor].data());
      }
    }
  }
  // Depth pixels: normalised residuals (noise sigma 1), scaled to the
  // corners' pixel noise so that both terms are chi-square in one unit,
  // with a Huber loss at 3 sigma.
  for (const PlaneSamples& ps : planes_) {
    if (!board_known_[ps.view] || ps.samples == 0) continue;
    auto* plane = new PlaneMomentCost;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 7, 7>> eig(ps.moments);
    const double scale = std::sqrt(ps.weight) * corner_sigma_px_;
    plane->factor = scale * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal() *
                    eig.eigenvectors().transpose();
    plane->a_mean = ps.a_mean;
    plane->b_mean = ps.b_mean;
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PlaneMomentCost, 7, 6, 6, 1>(plane),
                             nullptr, world_from_board_[ps.view].data(),
                             depth_from_world_[ps.sensor].data(), &offset_mm_[ps.sensor]);
    if (!options_.estimate_depth_offset)
      problem.SetParameterBlockConstant(&offset_mm_[ps.sensor]);
  }
  for (int s = 0; s < n; ++s) {
    if (problem.HasParameterBlock(depth_from_world_[s].data()) && s == ref_)
      problem.SetParameterBlockConstant(depth_from_world_[s].data());
    if (problem.HasParameterBlock(color_from_depth_[s].data()) && !refine_color_[s])
      problem.SetParameterBlockConstant(color_from_depth_[s].data());
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.max_num_iterations = options_.max_iterations;
  so.function_tolerance = 1e-12;
  so.parameter_tolerance = 1e-12;
  so.gradient_tolerance = 1e-12;
  so.num_threads = 1;  // small problem; the same result at any --threads
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  HAIRLAB_CHECK(summary.IsSolutionUsable(),
                "calibrate: the joint solve failed: ", summary.BriefReport());
  return static_cast<int>(summary.iterations.size());
}

void RigSolver::Evaluate(std::vector<Observation>* obs) const {
  for (Observation& o : *obs) {
    if (o.corners.empty() || !board_known_[o.view]) continue;
    const CameraModel& cam = CameraOf(rig_.sensors[o.sensor], o.cam);
    ReprojectionError(ProjectBoard(cam, board_, CameraFromWorld(o.sensor, o.cam) * WorldFromBoard(o.view)),
             o.corners, &o.rms_px, &o.max_px);
  }
}

}  // namespace hairlab::calib_internal
