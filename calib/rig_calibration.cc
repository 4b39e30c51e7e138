#include "calib/rig_calibration.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "calib/board_plane_depth.h"
#include "calib/calibration_report.h"
#include "calib/observation.h"
#include "calib/rig_solver.h"
#include "core/error.h"
#include "core/log.h"
#include "core/math.h"
#include "core/options.h"
#include "core/parallel.h"

namespace hairlab {

using calib_internal::CameraOf;
using calib_internal::kColor;
using calib_internal::kIr;
using calib_internal::Observation;
using calib_internal::PlaneSamples;
using calib_internal::RigSolver;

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

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Step 1: the board in every camera of every view (in parallel), with its
// PnP pose; views whose PnP RMS exceeds max_view_rms_px are not used.
std::vector<Observation> DetectBoards(const CaptureInfo& rig,
                                      const std::vector<CalibrationView>& views,
                                      const BoardSpec& board, const CalibrationOptions& options) {
  const int n = static_cast<int>(rig.sensors.size());
  std::vector<Observation> obs;
  for (int v = 0; v < static_cast<int>(views.size()); ++v)
    for (int s = 0; s < n; ++s)
      for (int cam : {kIr, kColor}) {
        Observation o;
        o.view = v;
        o.sensor = s;
        o.cam = cam;
        obs.push_back(o);
      }
  ParallelFor(0, static_cast<int64_t>(obs.size()), [&](int64_t i) {
    Observation& o = obs[i];
    const SensorFrames& f = views[o.view].frames[o.sensor];
    if (o.cam == kIr) {
      if (!options.use_ir || f.ir.empty()) return;
      o.detection = DetectBoardIr(f.ir, board, options.detect);
    } else {
      if (!options.use_color || f.color.empty()) return;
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
  return obs;
}

// Steps 2-3: initial poses, then joint solves of the corners, each followed
// by dropping the used views beyond max_view_rms_px (only those at least half
// the worst one's RMS: a wrong view drags its neighbours' errors up, so only
// the clear ones go) and relabeling, until none is beyond or the rounds end.
void SolveCorners(const CalibrationOptions& options, RigSolver* solver,
                  std::vector<Observation>* obs, CalibrationSummary* sum) {
  solver->Initialise(obs, &sum->spanning_tree);
  for (int round = 0;; ++round) {
    sum->solver_iterations += solver->Solve(*obs);
    solver->Evaluate(obs);
    double worst = 0;
    for (const Observation& o : *obs)
      if (o.used) worst = std::max(worst, o.rms_px);
    if (worst <= options.max_view_rms_px || round >= options.max_outlier_rounds) break;
    for (Observation& o : *obs) {
      if (o.used && o.rms_px > options.max_view_rms_px && o.rms_px >= 0.5 * worst) {
        o.used = false;
        o.dropped = StrCat("reprojection RMS ", o.rms_px, " px > max_view_rms_px in round ", round);
      }
    }
    solver->Relabel(obs);
  }
}

// Step 4 (CalibrationOptions::depth_plane): the board plane's depth pixels,
// collected on the corner solution, solved with the corners, collected again
// on that solution (its board outline and noise) and solved again. Depth
// that disagrees with the IR corners (a bias the offset does not model:
// multipath, an amplitude-dependent error, a moving board) pulls the depth
// camera off its corners; then the corners' solution is restored and no
// samples are returned. Returns the samples of the last solve.
std::vector<PlaneSamples> SolveWithBoardPlane(const CaptureInfo& rig,
                                              const std::vector<CalibrationView>& views,
                                              const BoardSpec& board,
                                              const CalibrationOptions& options,
                                              double corner_sigma_px, RigSolver* solver,
                                              std::vector<Observation>* obs,
                                              CalibrationSummary* sum) {
  const int n = static_cast<int>(rig.sensors.size());
  const int num_views = static_cast<int>(views.size());
  const RigSolver::State corners_only = solver->Save();
  const std::vector<double> ir_rms_corners = calib_internal::PoolCornerRms(*obs, n).ir_px;
  std::vector<PlaneSamples> planes;
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<std::vector<bool>> seen(num_views, std::vector<bool>(n, false));
    for (const Observation& o : *obs)
      if (o.used) seen[o.view][o.sensor] = true;
    planes.assign(static_cast<size_t>(num_views) * n, PlaneSamples());
    ParallelFor(0, static_cast<int64_t>(planes.size()), [&](int64_t i) {
      const int v = static_cast<int>(i / n), s = static_cast<int>(i % n);
      if (!seen[v][s] || !solver->BoardKnown(v)) return;
      planes[i] = calib_internal::CollectPlaneSamples(
          rig.sensors[s].depth_camera, views[v].frames[s], board,
          solver->DepthFromWorld(s) * solver->WorldFromBoard(v), options, v, s);
    });
    solver->SetPlanes(planes, corner_sigma_px);
    sum->solver_iterations += solver->Solve(*obs);
    solver->Evaluate(obs);
  }
  const std::vector<double> ir_rms_plane = calib_internal::PoolCornerRms(*obs, n).ir_px;
  sum->depth_plane_used = true;
  for (int s = 0; s < n; ++s) {
    if (ir_rms_corners[s] > 0 &&
        ir_rms_plane[s] > options.depth_plane_max_ir_rms_growth * ir_rms_corners[s]) {
      sum->depth_plane_used = false;
      std::ostringstream note;
      note << std::setprecision(3) << "board-plane depth not used: it raised the IR corner RMS of "
           << "sensor '" << rig.sensors[s].name << "' from " << ir_rms_corners[s] << " to "
           << ir_rms_plane[s] << " px (more than depth_plane_max_ir_rms_growth "
           << options.depth_plane_max_ir_rms_growth << "x): its depth disagrees with its corners";
      sum->depth_plane_note = note.str();
      break;
    }
  }
  if (!sum->depth_plane_used) {
    LogWarning("calibrate: ", sum->depth_plane_note);
    solver->Restore(corners_only);
    solver->Evaluate(obs);
    planes.clear();
  }
  return planes;
}

// The solution's poses into the result, with their change against the
// captures' in the sensors' reports; Error for a sensor left without views.
void ReportPoses(const CaptureInfo& rig, int num_views, const RigSolver& solver,
                 CalibrationResult* result) {
  CalibrationSummary& sum = result->summary;
  for (int s = 0; s < static_cast<int>(rig.sensors.size()); ++s) {
    const Sensor& sensor = rig.sensors[s];
    SensorCalibrationReport& r = sum.sensors[s];
    r.name = sensor.name;
    HAIRLAB_CHECK(r.ir_views + r.color_views > 0, "calibrate: sensor '", sensor.name,
                  "' has no usable board view left (all dropped as wrong detections)");
    r.color_from_depth_refined = solver.ColorRefined(s);
    SensorPose& pose = result->rig.sensors[sensor.name];
    pose.world_from_depth = solver.DepthFromWorld(s).Inverse();
    pose.world_from_depth.Orthonormalize();
    pose.color_from_depth = solver.ColorFromDepth(s);
    pose.color_from_depth.Orthonormalize();
    r.color_from_depth_change_deg =
        Degrees(RotationDistance(pose.color_from_depth, sensor.color_from_depth));
    r.color_from_depth_change_mm =
        TranslationDistance(pose.color_from_depth, sensor.color_from_depth) * 1e3;
    r.pose_change_deg =
        Degrees(RotationDistance(pose.world_from_depth, sensor.world_from_depth));
    r.pose_change_mm = TranslationDistance(pose.world_from_depth, sensor.world_from_depth) * 1e3;
    r.capture_depth_offset_mm = sensor.depth_offset_mm;
    r.depth_offset_mm = sensor.depth_offset_mm;
    r.depth_offset_per_view_mm.assign(num_views, std::numeric_limits<double>::quiet_NaN());
  }
}

// Step 5: every sensor's depth offset per view on the board plane of the
// solution (EstimateDepthOffset); the sensor's offset is the joint solve's
// when the board plane was in it, else the median over views.
void EstimateDepthOffsets(const CaptureInfo& rig, const std::vector<CalibrationView>& views,
                          const BoardSpec& board, const CalibrationOptions& options,
                          const RigSolver& solver, const std::vector<Observation>& obs,
                          const std::vector<PlaneSamples>& planes, CalibrationResult* result) {
  const int n = static_cast<int>(rig.sensors.size());
  const int num_views = static_cast<int>(views.size());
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
    SensorCalibrationReport& r = result->summary.sensors[s];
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
      result->rig.sensors[r.name].depth_offset_mm = r.depth_offset_mm;
    } else if (!per_view.empty()) {
      r.depth_offset_measured = true;
      r.depth_offset_mm = Median(per_view);
      result->rig.sensors[r.name].depth_offset_mm = r.depth_offset_mm;
    } else {
      LogWarning("calibrate: no depth on the board for sensor '", r.name,
                 "'; keeping the capture's depth_offset_mm ", r.depth_offset_mm);
    }
  }
}

}  // namespace

CalibrationResult CalibrateRig(const CaptureInfo& rig, const std::vector<CalibrationView>& views,
                               const BoardSpec& board, const CalibrationOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  board.Check();
  CheckOptions(options);
  CalibrationResult result;
  CalibrationSummary& sum = result.summary;
  sum.enabled = options.enabled;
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

  const auto t_detect = std::chrono::steady_clock::now();
  std::vector<Observation> obs = DetectBoards(rig, views, board, options);
  sum.detect_seconds = Seconds(t_detect);
  sum.observations = static_cast<int>(obs.size());
  for (const Observation& o : obs) sum.detected += o.detection.found ? 1 : 0;
  LogInfo("calibrate: board found in ", sum.detected, " of ", sum.observations, " camera views (",
          sum.detect_seconds, " s)");

  const auto t_solve = std::chrono::steady_clock::now();
  RigSolver solver(rig, board, options, num_views);
  SolveCorners(options, &solver, &obs, &sum);
  // The corner noise of the corner-only solution: the unit the depth pixels'
  // normalised residuals and the views' weights are scaled to.
  const calib_internal::PooledCornerRms corners = calib_internal::PoolCornerRms(obs, n);
  const double corner_sigma_px = std::max(0.01, corners.used > 0 ? corners.all_px : 1.0);
  if (options.weight_views_by_rms) {
    for (Observation& o : obs)
      if (o.used) o.weight = corner_sigma_px / std::max(o.rms_px, 0.5 * corner_sigma_px);
  }
  std::vector<PlaneSamples> planes;
  if (options.depth_plane) {
    planes = SolveWithBoardPlane(rig, views, board, options, corner_sigma_px, &solver, &obs, &sum);
  } else if (options.weight_views_by_rms) {
    sum.solver_iterations += solver.Solve(obs);
    solver.Evaluate(&obs);
  }
  sum.solve_seconds = Seconds(t_solve);

  const auto t_depth = std::chrono::steady_clock::now();
  sum.sensors.resize(n);
  calib_internal::ReportCornerResiduals(obs, &sum);
  ReportPoses(rig, num_views, solver, &result);
  if (options.estimate_depth_offset)
    EstimateDepthOffsets(rig, views, board, options, solver, obs, planes, &result);
  sum.depth_seconds = Seconds(t_depth);

  calib_internal::ReportObservations(obs, views, rig, &sum);
  sum.seconds = Seconds(t0);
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

}  // namespace hairlab
