#include "recon/rig_calibration.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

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
// corners, beyond the canonical order's choice (recon/board_detect.h): the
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
    object_ = board.ObjectPoints();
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
          auto* cost = new ceres::AutoDiffCostFunction<CornerCost, 2, 6, 6>(
              new CornerCost(sensor.depth_camera, object_[i], o.corners[i], options_.ir_weight));
          problem.AddResidualBlock(cost, loss, world_from_board_[o.view].data(),
                                   depth_from_world_[o.sensor].data());
        } else {
          auto* cost = new ceres::AutoDiffCostFunction<CornerCost, 2, 6, 6, 6>(
              new CornerCost(sensor.color_camera, object_[i], o.corners[i], 1.0));
          problem.AddResidualBlock(cost, loss, world_from_board_[o.view].data(),
                                   depth_from_world_[o.sensor].data(),
                                   color_from_depth_[o.sensor].data());
        }
      }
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
  CheckRange("max_plane_distance_mm", max_plane_distance_mm, 0.1, 1000.0);
  CheckRange("min_depth_samples", min_depth_samples, 1, 1000000);
}

DepthOffsetEstimate EstimateDepthOffset(const CameraModel& depth_camera, const cv::Mat& depth_mm,
                                        const BoardSpec& board, const Rigid3& depth_from_board,
                                        const CalibrationOptions& options) {
  DepthOffsetEstimate out;
  HAIRLAB_CHECK(depth_mm.type() == CV_16UC1 && depth_mm.cols == depth_camera.width &&
                    depth_mm.rows == depth_camera.height,
                "EstimateDepthOffset: expected a ", depth_camera.width, "x", depth_camera.height,
                " CV_16UC1 depth image, got ", depth_mm.cols, "x", depth_mm.rows, " type ",
                depth_mm.type());
  // The quad of the outer inner corners, shrunk toward its centre, in the image.
  const auto p = board.ObjectPoints();
  const int n = board.NumCorners();
  const Eigen::Vector3d quad[4] = {p[0], p[board.cols - 1], p[n - 1], p[n - board.cols]};
  const Eigen::Vector3d centre = 0.25 * (quad[0] + quad[1] + quad[2] + quad[3]);
  std::vector<cv::Point> poly;
  constexpr int kShift = 4;
  for (int k = 0; k < 4; ++k) {
    // Subdivide the edges so a distorted edge is followed.
    for (int j = 0; j < 8; ++j) {
      const Eigen::Vector3d a = quad[k] + (quad[(k + 1) % 4] - quad[k]) * (j / 8.0);
      const Eigen::Vector3d q =
          depth_from_board * (centre + (1 - options.depth_roi_shrink) * (a - centre));
      if (!(q.z() > 0.05)) return out;
      const Eigen::Vector2d px = depth_camera.Project(q);
      poly.emplace_back(static_cast<int>(std::lround(px.x() * (1 << kShift))),
                        static_cast<int>(std::lround(px.y() * (1 << kShift))));
    }
  }
  cv::Mat mask(depth_mm.size(), CV_8UC1, cv::Scalar(0));
  cv::fillPoly(mask, std::vector<std::vector<cv::Point>>{poly}, cv::Scalar(255), cv::LINE_8,
               kShift);
  const Eigen::Vector3d normal = depth_from_board.rotation.col(2);
  const double dist = normal.dot(depth_from_board.translation);
  std::vector<double> diff;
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
      diff.push_back(z * 1000.0 - d[x]);
    }
  }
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
      if (!per_view.empty()) {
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
