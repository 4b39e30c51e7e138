// The rig calibration's starting point (the checkerboard method's pairwise
// step, Section 3 of the paper): every sensor's depth_from_world from a
// maximum spanning tree of the pairs of sensors that saw the board in the
// same captures, rooted at the reference sensor, and every capture's board
// pose. The relative pose of an edge and the board pose of a capture are the
// candidates most others agree with, under every labeling (calib/
// board_labeling.h), so a wrong detection or a turned or mirrored label set
// does not set them. Internal to calib/.
#pragma once

#include <string>
#include <vector>

#include "calib/calibration_costs.h"
#include "calib/observation.h"
#include "core/capture.h"

namespace hairlab::calib_internal {

struct InitialPoses {
  std::vector<PoseParams> depth_from_world;  // per sensor
  std::vector<PoseParams> world_from_board;  // per view (zero where no camera saw it)
  std::vector<bool> board_known;             // per view
  std::vector<std::string> spanning_tree;    // "parent -> child (n agreeing views)"
};

// From the used observations' PnP poses. Error naming the sensors that never
// shared the board with one connected to the reference.
InitialPoses InitialiseRig(const CaptureInfo& rig, const BoardSpec& board, int num_views,
                           const std::vector<Observation>& obs);

// The candidate most others agree with (within the angle and distance); ties
// broken by the most `preferred` ones among those that agree (when given),
// then by the summed distance; `support` is how many agree (itself included).
int ModeCandidate(const std::vector<Rigid3>& c, double max_rad, double max_m, int* support,
                  const std::vector<bool>* preferred = nullptr);

}  // namespace hairlab::calib_internal
