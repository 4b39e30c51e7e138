#include "calib/board_labeling.h"

#include <limits>

#include "calib/observation.h"

namespace hairlab::calib_internal {

Rigid3 BoardSymmetry(const BoardSpec& board, Labeling l) {
  const double w = (board.cols - 1) * board.square_m, h = (board.rows - 1) * board.square_m;
  // Mirror: x -> w - x about the board's vertical axis (rotation diag(-1, 1, -1));
  // turn: x -> w - x, y -> h - y (diag(-1, -1, 1)); both: y -> h - y (diag(1, -1, -1)).
  const double sx = l.turned != l.mirrored ? -1 : 1;
  const double sy = l.turned ? -1 : 1;
  const double sz = l.mirrored ? -1 : 1;
  Rigid3 t;
  t.rotation = Eigen::Vector3d(sx, sy, sz).asDiagonal();
  t.translation = Eigen::Vector3d(sx < 0 ? w : 0, sy < 0 ? h : 0, 0);
  return t;
}

std::vector<Eigen::Vector2d> Relabeled(const BoardSpec& board,
                                       const std::vector<Eigen::Vector2d>& corners, Labeling l) {
  std::vector<Eigen::Vector2d> out(corners.size());
  const bool flip_c = l.turned != l.mirrored, flip_r = l.turned;
  for (int r = 0; r < board.rows; ++r)
    for (int c = 0; c < board.cols; ++c)
      out[r * board.cols + c] = corners[(flip_r ? board.rows - 1 - r : r) * board.cols +
                                        (flip_c ? board.cols - 1 - c : c)];
  return out;
}

Labeling BestLabeling(const BoardSpec& board, const std::vector<Eigen::Vector2d>& predicted,
                      const std::vector<Eigen::Vector2d>& corners) {
  double best_rms = std::numeric_limits<double>::infinity();
  Labeling best;
  for (const Labeling& l : kLabelings) {
    double rms, max;
    ReprojectionError(predicted, Relabeled(board, corners, l), &rms, &max);
    if (rms < best_rms) best_rms = rms, best = l;
  }
  return best;
}

}  // namespace hairlab::calib_internal
