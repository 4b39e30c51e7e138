// The rig calibration's joint solve (Section 3's refinement, with Ceres):
// the board pose of every capture, every non-reference sensor's
// depth_from_world, every sensor's color_from_depth and depth offset, as
// pose parameter blocks (calib/calibration_costs.h) under the reprojection
// error of every used board corner (Huber loss) and, when given, the board
// plane in the depth images. The reference sensor's pose stays fixed: it
// defines the world frame. Internal to calib/.
#pragma once

#include <string>
#include <vector>

#include "calib/board_plane_depth.h"
#include "calib/calibration_costs.h"
#include "calib/observation.h"
#include "calib/rig_calibration.h"
#include "core/capture.h"

namespace hairlab::calib_internal {

class RigSolver {
 public:
  // Starts from the captures' color_from_depth and depth offsets; the poses
  // come from Initialise.
  RigSolver(const CaptureInfo& rig, const BoardSpec& board, const CalibrationOptions& options,
            int num_views);

  // The spanning tree's poses (calib/rig_initialisation.h), then the
  // observations relabeled against them. Error when a sensor is not
  // connected to the reference.
  void Initialise(std::vector<Observation>* obs, std::vector<std::string>* tree_report);

  // Relabels observations that fit the current solution better turned or
  // mirrored (calib/board_labeling.h), and redoes their PnP.
  void Relabel(std::vector<Observation>* obs);

  // Depth pixels to add to later solves (CalibrationOptions::depth_plane), and
  // the corner noise (pixels) their normalised residuals are scaled to.
  void SetPlanes(std::vector<PlaneSamples> planes, double corner_sigma_px) {
    planes_ = std::move(planes);
    corner_sigma_px_ = corner_sigma_px;
  }

  // One joint solve over the used observations. Returns Ceres' iterations.
  int Solve(const std::vector<Observation>& obs);

  // Reprojection RMS of every detected observation (used or not) in the current solution.
  void Evaluate(std::vector<Observation>* obs) const;

  // The parameters, to return to an earlier solution (Restore also drops the planes).
  struct State {
    std::vector<PoseParams> depth_from_world, color_from_depth, world_from_board;
    std::vector<double> offset_mm;
  };
  State Save() const { return {depth_from_world_, color_from_depth_, world_from_board_, offset_mm_}; }
  void Restore(const State& state) {
    depth_from_world_ = state.depth_from_world;
    color_from_depth_ = state.color_from_depth;
    world_from_board_ = state.world_from_board;
    offset_mm_ = state.offset_mm;
    planes_.clear();
  }

  Rigid3 CameraFromWorld(int sensor, int cam) const {
    const Rigid3 d = FromParams(depth_from_world_[sensor].data());
    return cam == kIr ? d : FromParams(color_from_depth_[sensor].data()) * d;
  }
  Rigid3 WorldFromBoard(int view) const { return FromParams(world_from_board_[view].data()); }
  Rigid3 DepthFromWorld(int sensor) const { return FromParams(depth_from_world_[sensor].data()); }
  Rigid3 ColorFromDepth(int sensor) const { return FromParams(color_from_depth_[sensor].data()); }
  double OffsetMm(int sensor) const { return offset_mm_[sensor]; }
  bool BoardKnown(int view) const { return board_known_[view]; }
  bool ColorRefined(int sensor) const { return refine_color_[sensor]; }

 private:
  const CaptureInfo& rig_;
  const BoardSpec& board_;
  const CalibrationOptions& options_;
  int num_views_;
  int ref_ = 0;
  std::vector<Eigen::Vector3d> object_;
  std::vector<PoseParams> depth_from_world_;
  std::vector<PoseParams> color_from_depth_;
  std::vector<PoseParams> world_from_board_;
  std::vector<bool> board_known_;
  std::vector<bool> refine_color_;
  std::vector<double> offset_mm_;
  std::vector<PlaneSamples> planes_;
  double corner_sigma_px_ = 1.0;
};

}  // namespace hairlab::calib_internal
