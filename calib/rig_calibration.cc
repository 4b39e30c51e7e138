#include "calib/rig_calibration.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <map>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "core/error.h"
#include "core/log.h"
#include "core/options.h"
#include "core/parallel.h"

namespace hairlab {

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;
constexpr int kIr = 0;
constexpr int kColor = 1;
const char* CameraName(int cam) { return cam == kIr ? "ir" : "color"; }

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double Median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  double m = v[mid];
  if (v.size() % 2 == 0) m = 0.5 * (m + *std::max_element(v.begin(), v.begin() + mid));
  return m;
}

// The board's labelings that a detection can return for the same physical
// corners, beyond the canonical order's choice (calib/board_detect.h): the
// 180° turn about the board's normal, and the mirror (the board seen from
// behind: a two-sided or translucent board shows its pattern mirrored, and
// the handedness rule then reverses every row). Each is a rigid symmetry S of
// the corner grid, S * p_i = p_relabel(i), an involution; a PnP pose of labels
// taken through it is camera_from_board * S.
struct Labeling {
  bool turned = false;
  bool mirrored = false;
};
constexpr Labeling kLabelings[4] = {{false, false}, {true, false}, {false, true}, {true, true}};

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

// Corner labels taken through a labeling: new[i] = old[relabel(i)].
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

// The candidate most others agree with (within the angle and distance); ties
// broken by the most `preferred` ones among those that agree (when given),
// then by the summed distance; `support` is how many agree (itself included).
int ModeCandidate(const std::vector<Rigid3>& c, double max_rad, double max_m, int* support,
                  const std::vector<bool>* preferred = nullptr) {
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

// Agreement thresholds for single-view poses (PnP of one view is good to a
// fraction of a degree and some millimetres; a wrong label set is off by 180°).
constexpr double kAgreeRad = 3.0 / kRadToDeg;
constexpr double kAgreeM = 0.03;

struct Observation {
  int view = 0, sensor = 0, cam = kIr;
  BoardDetection detection;
  std::vector<Eigen::Vector2d> corners;  // labels as used (the detection's, relabeled)
  BoardPose pnp;                         // camera_from_board of `corners`
  Rigid3 depth_from_board;               // through the capture's color_from_depth
  bool used = false;
  Labeling labeling;  // of `corners` against the detection's
  std::string dropped;
  double rms_px = 0, max_px = 0;
  double weight = 1.0;  // of its corner residuals (CalibrationOptions::weight_views_by_rms)
};

// 6-vector (axis-angle, translation) <-> Rigid3.
void ToParams(const Rigid3& t, double* p) {
  const Eigen::Vector3d aa = t.AxisAngle();
  for (int i = 0; i < 3; ++i) {
    p[i] = std::isfinite(aa[i]) ? aa[i] : 0.0;
    p[3 + i] = t.translation[i];
  }
}
Rigid3 FromParams(const double* p) {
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

// One sensor's depth pixels on the board in one view, for the joint solve.
struct PlaneSamples {
  int view = 0, sensor = 0;
  int samples = 0;
  Eigen::Matrix<double, 7, 7> moments = Eigen::Matrix<double, 7, 7>::Zero();  // M above
  Eigen::Vector3d a_mean = Eigen::Vector3d::Zero(), b_mean = Eigen::Vector3d::Zero();
  double weight = 1.0;       // of the whole set: option weight x stride^2 / correlation
  double sigma_mm = 0.0;     // pooled noise about the plane
  double correlation = 1.0;  // variance of 4x4 block means x their pixel count
  double sigma_dark_mm = 0.0, sigma_bright_mm = 0.0;  // per IR-amplitude half
};

const CameraModel& CameraOf(const Sensor& s, int cam) {
  return cam == kIr ? s.depth_camera : s.color_camera;
}

void Residual(const std::vector<Eigen::Vector2d>& predicted,
              const std::vector<Eigen::Vector2d>& seen, double* rms, double* max) {
  double sum = 0, worst = 0;
  for (size_t i = 0; i < seen.size(); ++i) {
    const double e = (predicted[i] - seen[i]).norm();
    const double ee = std::isfinite(e) ? e : 1e6;
    sum += ee * ee;
    worst = std::max(worst, ee);
  }
  *rms = std::sqrt(sum / std::max<size_t>(1, seen.size()));
  *max = worst;
}

class Solver {
 public:
  Solver(const CaptureInfo& rig, const BoardSpec& board, const CalibrationOptions& options,
         int num_views)
      : rig_(rig), board_(board), options_(options), num_views_(num_views) {
    const int n = static_cast<int>(rig.sensors.size());
    ref_ = rig.SensorIndex(rig.reference_sensor);
    HAIRLAB_CHECK(ref_ >= 0, "calibrate: the reference sensor '", rig.reference_sensor,
                  "' is not one of the capture's sensors");
    depth_from_world_.assign(n, std::array<double, 6>{});
    color_from_depth_.assign(n, std::array<double, 6>{});
    world_from_board_.assign(num_views, std::array<double, 6>{});
    board_known_.assign(num_views, false);
    refine_color_.assign(n, false);
    for (int s = 0; s < n; ++s)
      ToParams(rig.sensors[s].color_from_depth, color_from_depth_[s].data());
    offset_mm_.assign(n, 0.0);
    for (int s = 0; s < n; ++s) offset_mm_[s] = rig.sensors[s].depth_offset_mm;
    object_ = board.ObjectPoints();
  }

  // Depth pixels to add to later solves (CalibrationOptions::depth_plane), and
  // the corner noise (pixels) their normalised residuals are scaled to.
  void SetPlanes(std::vector<PlaneSamples> planes, double corner_sigma_px) {
    planes_ = std::move(planes);
    corner_sigma_px_ = corner_sigma_px;
  }
  double OffsetMm(int sensor) const { return offset_mm_[sensor]; }

  // The parameters, to return to an earlier solution.
  struct State {
    std::vector<std::array<double, 6>> depth_from_world, color_from_depth, world_from_board;
    std::vector<double> offset_mm;
  };
  State Save() const {
    return {depth_from_world_, color_from_depth_, world_from_board_, offset_mm_};
  }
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
  bool BoardKnown(int view) const { return board_known_[view]; }
  bool ColorRefined(int sensor) const { return refine_color_[sensor]; }

  // Spanning tree over sensors and the initial poses; Error when a sensor is
  // not connected to the reference.
  void Initialise(std::vector<Observation>* obs, std::vector<std::string>* tree_report) {
    const int n = static_cast<int>(rig_.sensors.size());
    // Per view and sensor, the sensor's best board pose (the smaller angular RMS).
    std::vector<std::vector<int>> best(num_views_, std::vector<int>(n, -1));
    for (int i = 0; i < static_cast<int>(obs->size()); ++i) {
      const Observation& o = (*obs)[i];
      if (!o.used) continue;
      int& b = best[o.view][o.sensor];
      auto angular = [&](const Observation& x) {
        return x.pnp.rms_px / CameraOf(rig_.sensors[x.sensor], x.cam).fx;
      };
      if (b < 0 || angular(o) < angular((*obs)[b])) b = i;
    }
    std::vector<Rigid3> symmetry;
    for (const Labeling& l : kLabelings) symmetry.push_back(BoardSymmetry(board_, l));
    // rel[s][t] = s_depth_from_t_depth and its support.
    std::vector<std::vector<Rigid3>> rel(n, std::vector<Rigid3>(n));
    std::vector<std::vector<int>> support(n, std::vector<int>(n, 0));
    for (int s = 0; s < n; ++s) {
      for (int t = 0; t < n; ++t) {
        if (s == t) continue;
        std::vector<Rigid3> cand;
        for (int v = 0; v < num_views_; ++v) {
          if (best[v][s] < 0 || best[v][t] < 0) continue;
          const Rigid3& ds = (*obs)[best[v][s]].depth_from_board;
          const Rigid3& dt = (*obs)[best[v][t]].depth_from_board;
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
    in_tree[ref_] = true;
    ToParams(rig_.sensors[ref_].world_from_depth.Inverse(), depth_from_world_[ref_].data());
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
          if (!in_tree[t]) missing += (missing.empty() ? "" : ", ") + rig_.sensors[t].name;
        Fail("calibrate: sensor(s) ", missing,
             " never saw the board in a capture together with a sensor connected to the "
             "reference '",
             rig_.reference_sensor, "'; add captures where they share the board");
      }
      in_tree[bt] = true;
      // t_from_world = (s_from_t)^-1 * s_from_world.
      const Rigid3 t_from_world = rel[bs][bt].Inverse() * DepthFromWorld(bs);
      ToParams(t_from_world, depth_from_world_[bt].data());
      tree_report->push_back(StrCat(rig_.sensors[bs].name, " -> ", rig_.sensors[bt].name, " (",
                                    support[bs][bt], " agreeing views)"));
    }
    // Board pose per view: the candidate most cameras of the view agree with.
    // Every consistent set of labels comes with its images under the
    // symmetries (as many cameras agree on each), so the one that relabels the
    // fewest cameras is taken.
    for (int v = 0; v < num_views_; ++v) {
      std::vector<Rigid3> cand;
      std::vector<bool> as_detected;
      for (const Observation& o : *obs) {
        if (o.view != v || !o.used) continue;
        const Rigid3 w = DepthFromWorld(o.sensor).Inverse() * o.depth_from_board;
        for (size_t k = 0; k < symmetry.size(); ++k) {
          cand.push_back(w * symmetry[k]);
          as_detected.push_back(k == 0);
        }
      }
      if (cand.empty()) continue;
      ToParams(cand[ModeCandidate(cand, kAgreeRad, kAgreeM, nullptr, &as_detected)],
               world_from_board_[v].data());
      board_known_[v] = true;
    }
    Relabel(obs);
  }

  // Relabels observations that fit the current solution better turned or
  // mirrored (kLabelings).
  void Relabel(std::vector<Observation>* obs) {
    for (Observation& o : *obs) {
      if (!o.used || !board_known_[o.view]) continue;
      const CameraModel& cam = CameraOf(rig_.sensors[o.sensor], o.cam);
      const auto predicted =
          ProjectBoard(cam, board_, CameraFromWorld(o.sensor, o.cam) * WorldFromBoard(o.view));
      double best_rms = std::numeric_limits<double>::infinity();
      Labeling best;
      for (const Labeling& l : kLabelings) {
        double rms, max;
        Residual(predicted, Relabeled(board_, o.corners, l), &rms, &max);
        if (rms < best_rms) best_rms = rms, best = l;
      }
      if (best.turned || best.mirrored) {
        o.corners = Relabeled(board_, o.corners, best);
        o.labeling.turned = o.labeling.turned != best.turned;
        o.labeling.mirrored = o.labeling.mirrored != best.mirrored;
        o.pnp = EstimateBoardPose(cam, board_, o.corners);
      }
    }
  }

  // One joint solve over the used observations. Returns Ceres' iterations.
  int Solve(const std::vector<Observation>& obs) {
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

  // Reprojection RMS of every detected observation (used or not) in the current solution.
  void Evaluate(std::vector<Observation>* obs) const {
    for (Observation& o : *obs) {
      if (o.corners.empty() || !board_known_[o.view]) continue;
      const CameraModel& cam = CameraOf(rig_.sensors[o.sensor], o.cam);
      Residual(ProjectBoard(cam, board_, CameraFromWorld(o.sensor, o.cam) * WorldFromBoard(o.view)),
               o.corners, &o.rms_px, &o.max_px);
    }
  }

 private:
  const CaptureInfo& rig_;
  const BoardSpec& board_;
  const CalibrationOptions& options_;
  int num_views_;
  int ref_ = 0;
  std::vector<Eigen::Vector3d> object_;
  std::vector<std::array<double, 6>> depth_from_world_;
  std::vector<std::array<double, 6>> color_from_depth_;
  std::vector<std::array<double, 6>> world_from_board_;
  std::vector<bool> board_known_;
  std::vector<bool> refine_color_;
  std::vector<double> offset_mm_;
  std::vector<PlaneSamples> planes_;
  double corner_sigma_px_ = 1.0;
};

bool HasImage(const cv::Mat& m) { return !m.empty(); }

}  // namespace

void CalibrationOptions::Check() const {
  CheckOptions(detect);
  HAIRLAB_CHECK(use_ir || use_color, "use_ir and use_color are both false: no corners to use");
  CheckRange("huber_px", huber_px, 0.01, 100.0);
  CheckRange("ir_weight", ir_weight, 0.0, 100.0);
  CheckRange("max_view_rms_px", max_view_rms_px, 0.05, 1000.0);
  CheckRange("max_outlier_rounds", max_outlier_rounds, 0, 100);
  CheckRange("max_iterations", max_iterations, 1, 10000);
  CheckRange("depth_roi_shrink", depth_roi_shrink, 0.0, 0.9);
  CheckRange("depth_roi_extend_squares", depth_roi_extend_squares, 0.0, 1.0);
  CheckRange("max_plane_distance_mm", max_plane_distance_mm, 0.1, 1000.0);
  CheckRange("min_depth_samples", min_depth_samples, 1, 1000000);
  CheckRange("depth_plane_weight", depth_plane_weight, 0.0, 1000.0);
  CheckRange("depth_plane_stride", depth_plane_stride, 1, 16);
  CheckRange("depth_plane_max_sigma", depth_plane_max_sigma, 1.0, 100.0);
  CheckRange("depth_plane_max_ir_rms_growth", depth_plane_max_ir_rms_growth, 1.0, 1000.0);
}

namespace {

// A depth pixel inside the board: its position, raw depth and the depth of
// the board plane along its ray (mm).
struct BoardDepthPixel {
  int x = 0, y = 0;
  double raw_mm = 0, plane_mm = 0;
};

// The depth pixels inside the quad of the outer inner corners of the board at
// depth_from_board, grown by `extend_squares` squares on every side and then
// shrunk toward its centre by the fraction `shrink`. False when the board is
// behind the camera.
bool BoardDepthPixels(const CameraModel& depth_camera, const cv::Mat& depth_mm,
                      const BoardSpec& board, const Rigid3& depth_from_board, double extend_squares,
                      double shrink, std::vector<BoardDepthPixel>* out) {
  HAIRLAB_CHECK(depth_mm.type() == CV_16UC1 && depth_mm.cols == depth_camera.width &&
                    depth_mm.rows == depth_camera.height,
                "EstimateDepthOffset: expected a ", depth_camera.width, "x", depth_camera.height,
                " CV_16UC1 depth image, got ", depth_mm.cols, "x", depth_mm.rows, " type ",
                depth_mm.type());
  out->clear();
  // The quad of the outer inner corners grown by extend_squares squares on
  // every side, shrunk toward its centre, in the image.
  const double e = extend_squares * board.square_m;
  const double x1 = (board.cols - 1) * board.square_m + e,
               y1 = (board.rows - 1) * board.square_m + e;
  const Eigen::Vector3d quad[4] = {{-e, -e, 0}, {x1, -e, 0}, {x1, y1, 0}, {-e, y1, 0}};
  const Eigen::Vector3d centre = 0.25 * (quad[0] + quad[1] + quad[2] + quad[3]);
  std::vector<cv::Point> poly;
  constexpr int kShift = 4;
  for (int k = 0; k < 4; ++k) {
    // Subdivide the edges so a distorted edge is followed.
    for (int j = 0; j < 8; ++j) {
      const Eigen::Vector3d a = quad[k] + (quad[(k + 1) % 4] - quad[k]) * (j / 8.0);
      const Eigen::Vector3d q = depth_from_board * (centre + (1 - shrink) * (a - centre));
      if (!(q.z() > 0.05)) return false;
      const Eigen::Vector2d px = depth_camera.Project(q);
      if (!px.allFinite()) return false;
      poly.emplace_back(static_cast<int>(std::lround(px.x() * (1 << kShift))),
                        static_cast<int>(std::lround(px.y() * (1 << kShift))));
    }
  }
  cv::Mat mask(depth_mm.size(), CV_8UC1, cv::Scalar(0));
  cv::fillPoly(mask, std::vector<std::vector<cv::Point>>{poly}, cv::Scalar(255), cv::LINE_8,
               kShift);
  const Eigen::Vector3d normal = depth_from_board.rotation.col(2);
  const double dist = normal.dot(depth_from_board.translation);
  for (int y = 0; y < mask.rows; ++y) {
    const uint8_t* m = mask.ptr<uint8_t>(y);
    const uint16_t* d = depth_mm.ptr<uint16_t>(y);
    for (int x = 0; x < mask.cols; ++x) {
      if (m[x] == 0 || d[x] == 0) continue;
      const Eigen::Vector3d ray = depth_camera.PixelToRay(Eigen::Vector2d(x, y));
      const double nr = normal.dot(ray);
      if (std::abs(nr) < 1e-9) continue;
      const double z = dist / nr;
      if (!(z > 0)) continue;
      out->push_back({x, y, static_cast<double>(d[x]), z * 1000.0});
    }
  }
  return true;
}

double MadSigma(const std::vector<double>& v, double centre) {
  std::vector<double> dev;
  dev.reserve(v.size());
  for (double x : v) dev.push_back(std::abs(x - centre));
  return 1.4826 * Median(dev);
}

}  // namespace

DepthOffsetEstimate EstimateDepthOffset(const CameraModel& depth_camera, const cv::Mat& depth_mm,
                                        const BoardSpec& board, const Rigid3& depth_from_board,
                                        const CalibrationOptions& options) {
  DepthOffsetEstimate out;
  std::vector<BoardDepthPixel> pixels;
  if (!BoardDepthPixels(depth_camera, depth_mm, board, depth_from_board,
                        options.depth_roi_extend_squares, options.depth_roi_shrink, &pixels))
    return out;
  std::vector<double> diff;
  diff.reserve(pixels.size());
  for (const BoardDepthPixel& p : pixels) diff.push_back(p.plane_mm - p.raw_mm);
  if (diff.empty()) return out;
  const double first = Median(diff);
  std::vector<double> kept;
  for (double v : diff)
    if (std::abs(v - first) <= options.max_plane_distance_mm) kept.push_back(v);
  out.samples = static_cast<int>(kept.size());
  if (out.samples < options.min_depth_samples) return out;
  out.offset_mm = Median(kept);
  std::vector<double> dev;
  for (double v : kept) dev.push_back(std::abs(v - out.offset_mm));
  out.mad_mm = Median(dev);
  out.ok = true;
  return out;
}

namespace {

// One sensor's depth pixels on the board of one view, with their noise
// (CalibrationOptions::depth_plane): the board from the current solution,
// pixels beyond max_plane_distance_mm of the median, then beyond
// depth_plane_max_sigma of it, dropped; sigma per IR-amplitude half; the
// correlation factor from 4x4 block means of the residuals about a fitted
// plane (in pixel coordinates, so the current pose's own misfit does not count).
PlaneSamples CollectPlaneSamples(const CameraModel& depth_camera, const SensorFrames& frames,
                                 const BoardSpec& board, const Rigid3& depth_from_board,
                                 const CalibrationOptions& options, int view, int sensor) {
  PlaneSamples ps;
  ps.view = view;
  ps.sensor = sensor;
  std::vector<BoardDepthPixel> pixels;
  if (frames.depth_mm.empty() ||
      !BoardDepthPixels(depth_camera, frames.depth_mm, board, depth_from_board,
                        options.depth_roi_extend_squares, options.depth_roi_shrink, &pixels) ||
      pixels.empty())
    return ps;
  std::vector<double> diff;
  for (const BoardDepthPixel& p : pixels) diff.push_back(p.plane_mm - p.raw_mm);
  const double first = Median(diff);
  std::vector<BoardDepthPixel> kept;
  std::vector<double> kept_diff;
  for (size_t i = 0; i < pixels.size(); ++i) {
    if (std::abs(diff[i] - first) <= options.max_plane_distance_mm) {
      kept.push_back(pixels[i]);
      kept_diff.push_back(diff[i]);
    }
  }
  if (static_cast<int>(kept.size()) < options.min_depth_samples) return ps;
  const double centre = Median(kept_diff);
  // Noise per IR-amplitude half (one group without an IR image).
  const bool has_ir = !frames.ir.empty() && frames.ir.type() == CV_16UC1 &&
                      frames.ir.size() == frames.depth_mm.size();
  std::vector<uint8_t> bright(kept.size(), 0);
  if (has_ir) {
    std::vector<double> amp;
    for (const BoardDepthPixel& p : kept) amp.push_back(frames.ir.at<uint16_t>(p.y, p.x));
    const double median_amp = Median(amp);
    for (size_t i = 0; i < kept.size(); ++i) bright[i] = amp[i] > median_amp ? 1 : 0;
  }
  double sigma[2];
  for (int g = 0; g < 2; ++g) {
    std::vector<double> v;
    for (size_t i = 0; i < kept.size(); ++i)
      if (bright[i] == g || !has_ir) v.push_back(kept_diff[i]);
    sigma[g] = v.size() >= 10 ? std::max(0.1, MadSigma(v, centre)) : 0.0;
  }
  if (!has_ir) sigma[1] = sigma[0];
  if (!(sigma[0] > 0) || !(sigma[1] > 0)) return ps;
  ps.sigma_dark_mm = sigma[0];
  ps.sigma_bright_mm = sigma[1];
  // Drop beyond max sigma; fit a + b x + c y to the normalised residuals.
  std::vector<size_t> inl;
  for (size_t i = 0; i < kept.size(); ++i)
    if (std::abs(kept_diff[i] - centre) <= options.depth_plane_max_sigma * sigma[bright[i]])
      inl.push_back(i);
  if (static_cast<int>(inl.size()) < options.min_depth_samples) return ps;
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  double sq = 0;
  for (size_t i : inl) {
    const Eigen::Vector3d a(1.0, kept[i].x, kept[i].y);
    const double u = (kept_diff[i] - centre) / sigma[bright[i]];
    ata += a * a.transpose();
    atb += a * u;
    sq += (kept_diff[i] - centre) * (kept_diff[i] - centre);
  }
  const Eigen::Vector3d coef = ata.ldlt().solve(atb);
  std::map<std::pair<int, int>, std::pair<double, int>> blocks;
  for (size_t i : inl) {
    const double u = (kept_diff[i] - centre) / sigma[bright[i]] -
                     coef.dot(Eigen::Vector3d(1.0, kept[i].x, kept[i].y));
    auto& b = blocks[{kept[i].x / 4, kept[i].y / 4}];
    b.first += u;
    b.second += 1;
  }
  double chi = 0;
  int nb = 0;
  for (const auto& [key, b] : blocks) {
    if (b.second < 12) continue;
    chi += b.first * b.first / b.second;  // n * mean^2: 1 on average for white noise
    ++nb;
  }
  ps.correlation = nb >= 10 ? std::max(1.0, chi / nb) : 1.0;
  ps.sigma_mm = std::sqrt(sq / inl.size());
  const int stride = options.depth_plane_stride;
  const Eigen::Vector3d n0 = depth_from_board.rotation.col(2);
  std::vector<Eigen::Vector3d> a, b;
  std::vector<double> w2;
  for (size_t i : inl) {
    if (kept[i].x % stride != 0 || kept[i].y % stride != 0) continue;
    const Eigen::Vector3d ray = depth_camera.PixelToRay(Eigen::Vector2d(kept[i].x, kept[i].y));
    const double c = n0.dot(ray);
    if (std::abs(c) < 0.05) continue;  // grazing (the pixel's plane depth is ill-defined)
    const double w = 1.0 / (sigma[bright[i]] * c);
    a.push_back(kept[i].raw_mm * ray);
    b.push_back(ray);
    w2.push_back(w * w);
  }
  if (static_cast<int>(a.size()) * stride * stride < options.min_depth_samples) return ps;
  double sw = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    ps.a_mean += w2[i] * a[i];
    ps.b_mean += w2[i] * b[i];
    sw += w2[i];
  }
  ps.a_mean /= sw;
  ps.b_mean /= sw;
  for (size_t i = 0; i < a.size(); ++i) {
    Eigen::Matrix<double, 7, 1> q;
    q << 1.0, -(a[i] - ps.a_mean), -(b[i] - ps.b_mean);
    ps.moments.selfadjointView<Eigen::Lower>().rankUpdate(q, w2[i]);
  }
  const Eigen::Matrix<double, 7, 7> full = ps.moments.selfadjointView<Eigen::Lower>();
  ps.moments = full;
  ps.samples = static_cast<int>(a.size());
  ps.weight = options.depth_plane_weight * stride * stride / ps.correlation;
  return ps;
}

}  // namespace

BoardDepthNoise MeasureBoardDepthNoise(const CameraModel& depth_camera, const cv::Mat& depth_mm,
                                       const cv::Mat& ir, const BoardSpec& board,
                                       const Rigid3& depth_from_board,
                                       const CalibrationOptions& options) {
  SensorFrames frames;
  frames.depth_mm = depth_mm;
  frames.ir = ir;
  const PlaneSamples ps =
      CollectPlaneSamples(depth_camera, frames, board, depth_from_board, options, 0, 0);
  BoardDepthNoise out;
  out.ok = ps.samples > 0;
  out.samples = ps.samples;
  out.sigma_dark_mm = ps.sigma_dark_mm;
  out.sigma_bright_mm = ps.sigma_bright_mm;
  out.correlation = ps.correlation;
  return out;
}

CalibrationResult CalibrateRig(const CaptureInfo& rig, const std::vector<CalibrationView>& views,
                               const BoardSpec& board, const CalibrationOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  board.Check();
  CheckOptions(options);
  CalibrationResult result;
  CalibrationSummary& sum = result.summary;
  sum.stage.name = "calibrate";
  sum.stage.enabled = options.enabled;
  const int n = static_cast<int>(rig.sensors.size());
  HAIRLAB_CHECK(n > 0, "calibrate: the rig has no sensors");
  result.rig.reference_sensor = rig.reference_sensor;
  for (const Sensor& s : rig.sensors) {
    SensorPose pose;
    pose.world_from_depth = s.world_from_depth;
    pose.depth_offset_mm = s.depth_offset_mm;
    pose.has_color_from_depth = true;
    pose.color_from_depth = s.color_from_depth;
    result.rig.sensors[s.name] = pose;
  }
  if (!options.enabled) return result;
  HAIRLAB_CHECK(!views.empty(), "calibrate: no captures given");
  const int num_views = static_cast<int>(views.size());
  for (const CalibrationView& v : views) {
    HAIRLAB_CHECK(static_cast<int>(v.frames.size()) == n, "calibrate: capture ", v.name, " has ",
                  v.frames.size(), " sensors' frames, the rig ", n);
  }
  sum.views = num_views;

  // 1. Detection, in parallel over cameras x views.
  std::vector<Observation> obs;
  for (int v = 0; v < num_views; ++v)
    for (int s = 0; s < n; ++s)
      for (int cam : {kIr, kColor}) {
        Observation o;
        o.view = v;
        o.sensor = s;
        o.cam = cam;
        obs.push_back(o);
      }
  const auto t_detect = std::chrono::steady_clock::now();
  ParallelFor(0, static_cast<int64_t>(obs.size()), [&](int64_t i) {
    Observation& o = obs[i];
    const SensorFrames& f = views[o.view].frames[o.sensor];
    if (o.cam == kIr) {
      if (!options.use_ir || !HasImage(f.ir)) return;
      o.detection = DetectBoardIr(f.ir, board, options.detect);
    } else {
      if (!options.use_color || !HasImage(f.color)) return;
      o.detection = DetectBoard(f.color, board, options.detect);
    }
    if (!o.detection.found) return;
    o.corners = o.detection.corners;
    const Sensor& sensor = rig.sensors[o.sensor];
    o.pnp = EstimateBoardPose(CameraOf(sensor, o.cam), board, o.corners);
    o.depth_from_board = o.cam == kIr ? o.pnp.camera_from_board
                                      : sensor.color_from_depth.Inverse() * o.pnp.camera_from_board;
    o.used = true;
    if (o.pnp.rms_px > options.max_view_rms_px) {
      o.used = false;
      o.dropped = StrCat("PnP RMS ", o.pnp.rms_px, " px > max_view_rms_px");
    }
  });
  sum.detect_seconds = Seconds(t_detect);
  sum.observations = static_cast<int>(obs.size());
  for (const Observation& o : obs) sum.detected += o.detection.found ? 1 : 0;
  LogInfo("calibrate: board found in ", sum.detected, " of ", sum.observations, " camera views (",
          sum.detect_seconds, " s)");

  // 2-3. Initial poses, joint solve, outlier rounds.
  const auto t_solve = std::chrono::steady_clock::now();
  Solver solver(rig, board, options, num_views);
  solver.Initialise(&obs, &sum.spanning_tree);
  for (int round = 0;; ++round) {
    sum.solver_iterations += solver.Solve(obs);
    solver.Evaluate(&obs);
    // Worst used views beyond the limit are dropped (half the worst too: a
    // wrong view drags its neighbours' errors up, so only the clear ones go).
    double worst = 0;
    for (const Observation& o : obs)
      if (o.used) worst = std::max(worst, o.rms_px);
    if (worst <= options.max_view_rms_px || round >= options.max_outlier_rounds) break;
    for (Observation& o : obs) {
      if (o.used && o.rms_px > options.max_view_rms_px && o.rms_px >= 0.5 * worst) {
        o.used = false;
        o.dropped = StrCat("reprojection RMS ", o.rms_px, " px > max_view_rms_px in round ", round);
      }
    }
    solver.Relabel(&obs);
  }
  // The corner noise of the corner-only solution: the unit the depth pixels'
  // normalised residuals and the views' weights are scaled to.
  auto corner_rms = [&]() {
    double sq = 0;
    int count = 0;
    for (const Observation& o : obs) {
      if (!o.used) continue;
      sq += o.rms_px * o.rms_px * o.corners.size();
      count += static_cast<int>(o.corners.size());
    }
    return count > 0 ? std::sqrt(sq / count) : 1.0;
  };
  const double corner_sigma_px = std::max(0.01, corner_rms());
  if (options.weight_views_by_rms) {
    for (Observation& o : obs)
      if (o.used) o.weight = corner_sigma_px / std::max(o.rms_px, 0.5 * corner_sigma_px);
  }
  // Board-plane depth in the solve: collected on the corner solution, solved,
  // collected again on that solution (its board outline and noise), solved.
  std::vector<PlaneSamples> planes;
  // IR corner RMS per sensor in the current solution.
  auto ir_rms = [&]() {
    std::vector<double> sq(n, 0.0);
    std::vector<int> count(n, 0);
    for (const Observation& o : obs) {
      if (!o.used || o.cam != kIr) continue;
      sq[o.sensor] += o.rms_px * o.rms_px * o.corners.size();
      count[o.sensor] += static_cast<int>(o.corners.size());
    }
    for (int s = 0; s < n; ++s) sq[s] = count[s] > 0 ? std::sqrt(sq[s] / count[s]) : 0.0;
    return sq;
  };
  if (options.depth_plane) {
    const Solver::State corners_only = solver.Save();
    const std::vector<double> ir_rms_corners = ir_rms();
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<std::vector<bool>> seen(num_views, std::vector<bool>(n, false));
      for (const Observation& o : obs)
        if (o.used) seen[o.view][o.sensor] = true;
      planes.assign(static_cast<size_t>(num_views) * n, PlaneSamples());
      ParallelFor(0, static_cast<int64_t>(planes.size()), [&](int64_t i) {
        const int v = static_cast<int>(i / n), s = static_cast<int>(i % n);
        if (!seen[v][s] || !solver.BoardKnown(v)) return;
        planes[i] =
            CollectPlaneSamples(rig.sensors[s].depth_camera, views[v].frames[s], board,
                                solver.DepthFromWorld(s) * solver.WorldFromBoard(v), options, v, s);
      });
      solver.SetPlanes(planes, corner_sigma_px);
      sum.solver_iterations += solver.Solve(obs);
      solver.Evaluate(&obs);
    }
    // Depth that disagrees with the IR corners (a bias the offset does not
    // model: multipath, an amplitude-dependent error, a moving board) pulls
    // the depth camera off its corners; then the corners' solution is kept.
    const std::vector<double> ir_rms_plane = ir_rms();
    sum.depth_plane_used = true;
    for (int s = 0; s < n; ++s) {
      if (ir_rms_corners[s] > 0 &&
          ir_rms_plane[s] > options.depth_plane_max_ir_rms_growth * ir_rms_corners[s]) {
        sum.depth_plane_used = false;
        std::ostringstream note;
        note << std::setprecision(3)
             << "board-plane depth not used: it raised the IR corner RMS of "
             << "sensor '" << rig.sensors[s].name << "' from " << ir_rms_corners[s] << " to "
             << ir_rms_plane[s] << " px (more than depth_plane_max_ir_rms_growth "
             << options.depth_plane_max_ir_rms_growth << "x): its depth disagrees with its corners";
        sum.depth_plane_note = note.str();
        break;
      }
    }
    if (!sum.depth_plane_used) {
      LogWarning("calibrate: ", sum.depth_plane_note);
      solver.Restore(corners_only);
      solver.Evaluate(&obs);
      planes.clear();
    }
  } else if (options.weight_views_by_rms) {
    sum.solver_iterations += solver.Solve(obs);
    solver.Evaluate(&obs);
  }
  sum.solve_seconds = Seconds(t_solve);

  // Per sensor reports and poses.
  const auto t_depth = std::chrono::steady_clock::now();
  double total_sq = 0;
  int total_n = 0;
  sum.sensors.resize(n);
  std::vector<double> sq_ir(n, 0), sq_color(n, 0);
  std::vector<int> n_ir(n, 0), n_color(n, 0);
  for (const Observation& o : obs) {
    if (!o.used) continue;
    const double sq = o.rms_px * o.rms_px * o.corners.size();
    total_sq += sq;
    total_n += static_cast<int>(o.corners.size());
    if (o.cam == kIr) {
      sq_ir[o.sensor] += sq;
      n_ir[o.sensor] += static_cast<int>(o.corners.size());
      sum.sensors[o.sensor].ir_views++;
    } else {
      sq_color[o.sensor] += sq;
      n_color[o.sensor] += static_cast<int>(o.corners.size());
      sum.sensors[o.sensor].color_views++;
    }
    sum.used++;
  }
  sum.rms_px = total_n > 0 ? std::sqrt(total_sq / total_n) : 0.0;
  for (int s = 0; s < n; ++s) {
    const Sensor& sensor = rig.sensors[s];
    SensorCalibrationReport& r = sum.sensors[s];
    r.name = sensor.name;
    HAIRLAB_CHECK(r.ir_views + r.color_views > 0, "calibrate: sensor '", sensor.name,
                  "' has no usable board view left (all dropped as wrong detections)");
    r.ir_rms_px = n_ir[s] > 0 ? std::sqrt(sq_ir[s] / n_ir[s]) : 0.0;
    r.color_rms_px = n_color[s] > 0 ? std::sqrt(sq_color[s] / n_color[s]) : 0.0;
    r.color_from_depth_refined = solver.ColorRefined(s);
    SensorPose& pose = result.rig.sensors[sensor.name];
    pose.world_from_depth = solver.DepthFromWorld(s).Inverse();
    pose.world_from_depth.Orthonormalize();
    pose.color_from_depth = solver.ColorFromDepth(s);
    pose.color_from_depth.Orthonormalize();
    r.color_from_depth_change_deg =
        RotationDistance(pose.color_from_depth, sensor.color_from_depth) * kRadToDeg;
    r.color_from_depth_change_mm =
        TranslationDistance(pose.color_from_depth, sensor.color_from_depth) * 1e3;
    r.pose_change_deg =
        RotationDistance(pose.world_from_depth, sensor.world_from_depth) * kRadToDeg;
    r.pose_change_mm = TranslationDistance(pose.world_from_depth, sensor.world_from_depth) * 1e3;
    r.capture_depth_offset_mm = sensor.depth_offset_mm;
    r.depth_offset_mm = sensor.depth_offset_mm;
    r.depth_offset_per_view_mm.assign(num_views, std::numeric_limits<double>::quiet_NaN());
  }

  // 4. Depth offsets on the board plane of the solution.
  if (options.estimate_depth_offset) {
    std::vector<std::vector<bool>> seen(num_views, std::vector<bool>(n, false));
    for (const Observation& o : obs)
      if (o.used) seen[o.view][o.sensor] = true;
    std::vector<DepthOffsetEstimate> est(static_cast<size_t>(num_views) * n);
    ParallelFor(0, static_cast<int64_t>(est.size()), [&](int64_t i) {
      const int v = static_cast<int>(i / n), s = static_cast<int>(i % n);
      const cv::Mat& depth = views[v].frames[s].depth_mm;
      if (!seen[v][s] || depth.empty() || !solver.BoardKnown(v)) return;
      est[i] = EstimateDepthOffset(rig.sensors[s].depth_camera, depth, board,
                                   solver.DepthFromWorld(s) * solver.WorldFromBoard(v), options);
    });
    for (int s = 0; s < n; ++s) {
      SensorCalibrationReport& r = sum.sensors[s];
      std::vector<double> per_view;
      for (int v = 0; v < num_views; ++v) {
        const DepthOffsetEstimate& e = est[static_cast<size_t>(v) * n + s];
        if (!e.ok) continue;
        r.depth_offset_per_view_mm[v] = e.offset_mm;
        r.depth_samples += e.samples;
        per_view.push_back(e.offset_mm);
      }
      std::vector<double> sigmas, correlations;
      for (const PlaneSamples& ps : planes) {
        if (ps.sensor != s || ps.samples == 0) continue;
        r.plane_samples += ps.samples;
        sigmas.push_back(ps.sigma_mm);
        correlations.push_back(ps.correlation);
      }
      if (r.plane_samples > 0) {
        // The offset is a parameter of the joint solve.
        r.plane_sigma_mm = Median(sigmas);
        r.plane_correlation = Median(correlations);
        r.depth_offset_measured = true;
        r.depth_offset_mm = solver.OffsetMm(s);
        result.rig.sensors[r.name].depth_offset_mm = r.depth_offset_mm;
      } else if (!per_view.empty()) {
        r.depth_offset_measured = true;
        r.depth_offset_mm = Median(per_view);
        result.rig.sensors[r.name].depth_offset_mm = r.depth_offset_mm;
      } else {
        LogWarning("calibrate: no depth on the board for sensor '", r.name,
                   "'; keeping the capture's depth_offset_mm ", r.depth_offset_mm);
      }
    }
  }
  sum.depth_seconds = Seconds(t_depth);

  for (const Observation& o : obs) {
    ObservationReport r;
    r.view = views[o.view].name;
    r.sensor = rig.sensors[o.sensor].name;
    r.camera = CameraName(o.cam);
    r.detected = o.detection.found;
    r.detector = o.detection.detector;
    r.grid_rms_px = o.detection.grid_rms_px;
    r.used = o.used;
    r.turned = o.labeling.turned;
    r.mirrored = o.labeling.mirrored;
    r.dropped_because = o.dropped;
    r.rms_px = o.rms_px;
    r.max_px = o.max_px;
    sum.observations_report.push_back(r);
  }
  sum.stage.seconds = Seconds(t0);
  sum.stage.Count("sensors", n);
  sum.stage.Count("views", num_views);
  sum.stage.Count("detected", sum.detected);
  sum.stage.Count("used", sum.used);
  sum.stage.Count("rms_px", sum.rms_px);
  return result;
}

CalibrationResult CalibrateRigFromCaptures(const std::vector<std::filesystem::path>& dirs,
                                           const BoardSpec& board,
                                           const CalibrationOptions& options) {
  HAIRLAB_CHECK(!dirs.empty(), "calibrate: no captures given");
  const CaptureInfo rig = ReadCaptureInfo(dirs[0]);
  std::vector<CalibrationView> views(dirs.size());
  for (size_t i = 0; i < dirs.size(); ++i) {
    const CaptureInfo info = i == 0 ? rig : ReadCaptureInfo(dirs[i]);
    const std::string where = dirs[i].string();
    HAIRLAB_CHECK(info.sensors.size() == rig.sensors.size(), where, ": ", info.sensors.size(),
                  " sensors, but ", dirs[0].string(), " has ", rig.sensors.size(),
                  " (every capture must come from the same rig)");
    HAIRLAB_CHECK(info.reference_sensor == rig.reference_sensor, where, ": reference sensor '",
                  info.reference_sensor, "', but ", dirs[0].string(), " has '",
                  rig.reference_sensor, "'");
    views[i].name = where;
    views[i].frames.resize(rig.sensors.size());
    for (size_t s = 0; s < rig.sensors.size(); ++s) {
      const Sensor& a = rig.sensors[s];
      const int j = info.SensorIndex(a.name);
      HAIRLAB_CHECK(j >= 0, where, ": no sensor '", a.name, "' (", dirs[0].string(), " has it)");
      const Sensor& b = info.sensors[j];
      auto same = [](const CameraModel& x, const CameraModel& y) {
        return x.width == y.width && x.height == y.height && std::abs(x.fx - y.fx) < 1e-6 &&
               std::abs(x.fy - y.fy) < 1e-6 && std::abs(x.cx - y.cx) < 1e-6 &&
               std::abs(x.cy - y.cy) < 1e-6;
      };
      HAIRLAB_CHECK(same(a.depth_camera, b.depth_camera) && same(a.color_camera, b.color_camera),
                    where, ": sensor '", a.name, "' has other camera intrinsics than in ",
                    dirs[0].string(), " (every capture must come from the same rig)");
      views[i].frames[s] = ReadSensorFrames(dirs[i], b);
    }
  }
  return CalibrateRig(rig, views, board, options);
}

std::string CalibrationSummary::BriefReport() const {
  if (!stage.enabled) return "calibrate: off";
  std::ostringstream os;
  os << "calibrate: " << sensors.size() << " sensors, " << views << " views, " << detected << "/"
     << observations << " detected, " << used << " used, rms " << std::setprecision(3) << rms_px
     << " px, " << std::fixed << std::setprecision(2) << stage.seconds << " s";
  return os.str();
}

std::string CalibrationSummary::FullReport() const {
  std::ostringstream os;
  os << BriefReport() << "\n";
  os << "  detection " << std::fixed << std::setprecision(2) << detect_seconds << " s, solve "
     << solve_seconds << " s (" << solver_iterations << " iterations), depth " << depth_seconds
     << " s\n";
  for (const auto& t : spanning_tree) os << "  tree: " << t << "\n";
  os << "  board-plane depth in the solve: " << (depth_plane_used ? "yes" : "no")
     << (depth_plane_note.empty() ? "" : " (" + depth_plane_note + ")") << "\n";
  os << "  sensor      ir views  ir rms px  color views  color rms px  depth offset mm (capture)"
        "  color_from_depth change deg / mm\n";
  for (const auto& s : sensors) {
    os << "  " << std::left << std::setw(12) << s.name << std::right << std::setw(8) << s.ir_views
       << std::setw(11) << std::setprecision(3) << s.ir_rms_px << std::setw(13) << s.color_views
       << std::setw(14) << s.color_rms_px << std::setw(11) << std::setprecision(2)
       << s.depth_offset_mm << " (" << s.capture_depth_offset_mm << ")"
       << (s.depth_offset_measured ? "" : " not measured") << std::setw(14) << std::setprecision(3)
       << s.color_from_depth_change_deg << " / " << std::setprecision(2)
       << s.color_from_depth_change_mm << (s.color_from_depth_refined ? "" : " (kept)") << "\n";
  }
  os << "  per view rms px (sensor/camera):";
  std::string last_view;
  for (const auto& o : observations_report) {
    if (o.view != last_view) {
      os << "\n    " << o.view << ":";
      last_view = o.view;
    }
    os << " " << o.sensor << "/" << o.camera << "=";
    if (!o.detected) {
      os << "missed";
    } else {
      os << std::setprecision(3) << o.rms_px << (o.used ? "" : " (dropped)");
    }
  }
  os << "\n";
  return os.str();
}

Json CalibrationSummary::ToJson() const {
  Json j = Json::object();
  j["stage"] = stage.ToJson();
  j["views"] = views;
  j["observations"] = observations;
  j["detected"] = detected;
  j["used"] = used;
  j["rms_px"] = rms_px;
  j["detect_seconds"] = detect_seconds;
  j["solve_seconds"] = solve_seconds;
  j["depth_seconds"] = depth_seconds;
  j["solver_iterations"] = solver_iterations;
  j["depth_plane_used"] = depth_plane_used;
  if (!depth_plane_note.empty()) j["depth_plane_note"] = depth_plane_note;
  j["spanning_tree"] = spanning_tree;
  Json js = Json::object();
  auto num = [](double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); };
  for (const auto& s : sensors) {
    Json e = Json::object();
    e["ir_views"] = s.ir_views;
    e["ir_rms_px"] = s.ir_rms_px;
    e["color_views"] = s.color_views;
    e["color_rms_px"] = s.color_rms_px;
    e["color_from_depth_refined"] = s.color_from_depth_refined;
    e["color_from_depth_change_deg"] = s.color_from_depth_change_deg;
    e["color_from_depth_change_mm"] = s.color_from_depth_change_mm;
    e["pose_change_deg"] = s.pose_change_deg;
    e["pose_change_mm"] = s.pose_change_mm;
    e["depth_offset_measured"] = s.depth_offset_measured;
    e["depth_offset_mm"] = s.depth_offset_mm;
    e["capture_depth_offset_mm"] = s.capture_depth_offset_mm;
    Json pv = Json::array();
    for (double v : s.depth_offset_per_view_mm) pv.push_back(num(v));
    e["depth_offset_per_view_mm"] = pv;
    e["depth_samples"] = s.depth_samples;
    e["plane_samples"] = s.plane_samples;
    e["plane_sigma_mm"] = s.plane_sigma_mm;
    e["plane_correlation"] = s.plane_correlation;
    js[s.name] = e;
  }
  j["sensors"] = js;
  Json jo = Json::array();
  for (const auto& o : observations_report) {
    Json e = Json::object();
    e["view"] = o.view;
    e["sensor"] = o.sensor;
    e["camera"] = o.camera;
    e["detected"] = o.detected;
    if (o.detected) {
      e["detector"] = o.detector;
      e["grid_rms_px"] = o.grid_rms_px;
      e["used"] = o.used;
      e["turned"] = o.turned;
      e["mirrored"] = o.mirrored;
      e["rms_px"] = o.rms_px;
      e["max_px"] = o.max_px;
      if (!o.dropped_because.empty()) e["dropped_because"] = o.dropped_because;
    }
    jo.push_back(e);
  }
  j["per_view"] = jo;
  return j;
}

}  // namespace hairlab
