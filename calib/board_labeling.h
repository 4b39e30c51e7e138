// The labelings a detection can give the same physical board corners beyond
// the canonical order's choice (calib/board_detect.h): the 180° turn about the
// board's normal, and the mirror (the board seen from behind: a two-sided or
// translucent board shows its pattern mirrored, and the handedness rule then
// reverses every row). Each is a rigid symmetry S of the corner grid,
// S * p_i = p_relabel(i), an involution; a PnP pose of labels taken through
// it is camera_from_board * S. The rig calibration tries every labeling when
// it relates two cameras' board poses, and relabels a view whose corners fit
// the joint solution better turned or mirrored. Internal to calib/.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "calib/board_detect.h"
#include "core/transform.h"

namespace hairlab::calib_internal {

struct Labeling {
  bool turned = false;
  bool mirrored = false;
};
inline constexpr Labeling kLabelings[4] = {
    {false, false}, {true, false}, {false, true}, {true, true}};

// The board-frame symmetry of a labeling (identity for the first).
Rigid3 BoardSymmetry(const BoardSpec& board, Labeling l);

// Corner labels taken through a labeling: new[i] = old[relabel(i)].
std::vector<Eigen::Vector2d> Relabeled(const BoardSpec& board,
                                       const std::vector<Eigen::Vector2d>& corners, Labeling l);

// The labeling of `corners` with the smallest reprojection RMS against
// `predicted` (the first of kLabelings on ties).
Labeling BestLabeling(const BoardSpec& board, const std::vector<Eigen::Vector2d>& predicted,
                      const std::vector<Eigen::Vector2d>& corners);

}  // namespace hairlab::calib_internal
