#include "calib/rig_initialisation.h"

#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/math.h"

namespace hairlab::calib_internal {

namespace {

// Agreement thresholds for single-view poses (PnP of one view is good to a
// fraction of a degree and some millimetres; a wrong label set is off by 180°).
constexpr double kAgreeRad = Radians(3.0);
constexpr double kAgreeM = 0.03;

}  // namespace

int ModeCandidate(const std::vector<Rigid3>& c, double max_rad, double max_m, int* support,
                  const std::vector<bool>* preferred) {
  int best = -1, best_support = 0, best_preferred = 0;
  double best_cost = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < c.size(); ++i) {
    int n = 0, n_preferred = 0;
    double cost = 0;
    for (size_t j = 0; j < c.size(); ++j) {
      const double a = RotationDistance(c[i], c[j]), d = TranslationDistance(c[i], c[j]);
      if (a <= max_rad && d <= max_m) {
        ++n;
        n_preferred += preferred != nullptr && (*preferred)[j] ? 1 : 0;
        cost += a / max_rad + d / max_m;
      }
    }
    const bool better =
        n > best_support ||
        (n == best_support &&
         (n_preferred > best_preferred || (n_preferred == best_preferred && cost < best_cost)));
    if (better) {
      best = static_cast<int>(i);
      best_support = n;
      best_preferred = n_preferred;
      best_cost = cost;
    }
  }
  if (support != nullptr) *support = best_support;
  return best;
}

InitialPoses InitialiseRig(const CaptureInfo& rig, const BoardSpec& board, int num_views,
                           const std::vector<Observation>& obs) {
  const int ref = rig.SensorIndex(rig.reference_sensor);
  InitialPoses out;
  out.depth_from_world.assign(rig.sensors.size(), PoseParams{});
  out.world_from_board.assign(num_views, PoseParams{});
  out.board_known.assign(num_views, false);
  const int n = static_cast<int>(rig.sensors.size());
  // Per view and sensor, the sensor's best board pose (the smaller angular RMS).
  std::vector<std::vector<int>> best(num_views, std::vector<int>(n, -1));
  for (int i = 0; i < static_cast<int>(obs.size()); ++i) {
    const Observation& o = obs[i];
    if (!o.used) continue;
    int& b = best[o.view][o.sensor];
    auto angular = [&](const Observation& x) {
      return x.pnp.rms_px / CameraOf(rig.sensors[x.sensor], x.cam).fx;
    };
    if (b < 0 || angular(o) < angular(obs[b])) b = i;
  }
  std::vector<Rigid3> symmetry;
  for (const Labeling& l : kLabelings) symmetry.push_back(BoardSymmetry(board, l));
  // rel[s][t] = s_depth_from_t_depth and its support.
  std::vector<std::vector<Rigid3>> rel(n, std::vector<Rigid3>(n));
  std::vector<std::vector<int>> support(n, std::vector<int>(n, 0));
  for (int s = 0; s < n; ++s) {
    for (int t = 0; t < n; ++t) {
      if (s == t) continue;
      std::vector<Rigid3> cand;
      for (int v = 0; v < num_views; ++v) {
        if (best[v][s] < 0 || best[v][t] < 0) continue;
        const Rigid3& ds = obs[best[v][s]].depth_from_board;
        const Rigid3& dt = obs[best[v][t]].depth_from_board;
        // The two may disagree on the labels (a turn, one seeing the board from behind).
        for (const Rigid3& sym : symmetry) cand.push_back(ds * sym * dt.Inverse());
      }
      if (cand.empty()) continue;
      const int m = ModeCandidate(cand, kAgreeRad, kAgreeM, &support[s][t]);
      rel[s][t] = cand[m];
    }
  }
  // Prim's maximum spanning tree from the reference.
  std::vector<bool> in_tree(n, false);
  in_tree[ref] = true;
  ToParams(rig.sensors[ref].world_from_depth.Inverse(), out.depth_from_world[ref].data());
  for (int added = 1; added < n; ++added) {
    int bs = -1, bt = -1;
    for (int s = 0; s < n; ++s) {
      if (!in_tree[s]) continue;
      for (int t = 0; t < n; ++t) {
        if (in_tree[t] || support[s][t] == 0) continue;
        if (bs < 0 || support[s][t] > support[bs][bt]) bs = s, bt = t;
      }
    }
    if (bs < 0) {
      std::string missing;
      for (int t = 0; t < n; ++t)
        if (!in_tree[t]) missing += (missing.empty() ? "" : ", ") + rig.sensors[t].name;
      Fail("calibrate: sensor(s) ", missing,
           " never saw the board in a capture together with a sensor connected to the "
           "reference '",
           rig.reference_sensor, "'; add captures where they share the board");
    }
    in_tree[bt] = true;
    // t_from_world = (s_from_t)^-1 * s_from_world.
    const Rigid3 t_from_world = rel[bs][bt].Inverse() * FromParams(out.depth_from_world[bs].data());
    ToParams(t_from_world, out.depth_from_world[bt].data());
    out.spanning_tree.push_back(StrCat(rig.sensors[bs].name, " -> ", rig.sensors[bt].name, " (",
                                  support[bs][bt], " agreeing views)"));
  }
  // Board pose per view: the candidate most cameras of the view agree with.
  // Every consistent set of labels comes with its images under the
  // symmetries (as many cameras agree on each), so the one that relabels the
  // fewest cameras is taken.
  for (int v = 0; v < num_views; ++v) {
    std::vector<Rigid3> cand;
    std::vector<bool> as_detected;
    for (const Observation& o : obs) {
      if (o.view != v || !o.used) continue;
      const Rigid3 w = FromParams(out.depth_from_world[o.sensor].data()).Inverse() * o.depth_from_board;
      for (size_t k = 0; k < symmetry.size(); ++k) {
        cand.push_back(w * symmetry[k]);
        as_detected.push_back(k == 0);
      }
    }
    if (cand.empty()) continue;
    ToParams(cand[ModeCandidate(cand, kAgreeRad, kAgreeM, nullptr, &as_detected)],
             out.world_from_board[v].data());
    out.board_known[v] = true;
  }
  return out;
}

}  // namespace hairlab::calib_internal
