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
//
// What the sensors share (measured on the simulated captures with the true
// poses): back and side sensors overlap on hair (ToF depth biased ~1.3 mm
// into the hair volume, rms 3.5 mm) and on the wall behind the head (rms
// 1.8 mm, unbiased); left and right share almost nothing. The wall alone
// fixes only its normal translation and two rotations, so AlignSensors also
// detects room planes per cloud (DetectPlanes) and uses them as infinite
// planes: the back sensor's thin floor strip and a side sensor's large floor
// patch do not overlap, yet they fix the roll. Points at grazing incidence and
// next to depth jumps (flying pixels) are left out, and so are mixed-depth
// pixels whose neighbourhood fits no plane (SelectIcpPoints).
// Given the 2D hair masks, the hair's ToF bias along each sensor's rays can
// be removed (a fixed amount, optionally refined in the solve) and hair
// residuals weighted (IcpOptions hair_*; off by default); hair_bias=none with
// use_planes=false, max_incidence_deg=90, edge_margin_px=0 and max_fit_rms_m=0 is the paper's
// plain point-to-plane ICP.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/sensor.h"
#include "core/stage.h"
#include "core/transform.h"
#include "core/kd_tree.h"
#include "recon/point_cloud.h"

namespace hairlab {

struct IcpOptions {
  bool enabled = true;  // off: keep the capture's calibration
  std::string solver = "gauss_newton";  // "gauss_newton" or "ceres"
  std::string loss = "huber";           // "none", "huber" or "cauchy"
  // Robust loss scale: about 2 sigmas of Kinect v2 depth noise at 1 m (1.3 mm).
  double loss_scale_m = 0.003;
  int max_iterations = 30;  // 25 and 60 agree within 0.002 deg / 0.1 mm on the simulated scenes
  // Correspondence gate, annealed linearly from max to final over the first
  // half of the iterations. 1 degree at 1 m is ~17 mm, plus 10 mm of
  // calibration translation error: the start gate covers both.
  double max_correspondence_m = 0.04;
  double final_correspondence_m = 0.006;
  double trim_fraction = 0.1;          // share of the worst residuals dropped
  double max_normal_angle_deg = 60.0;  // normals this far apart are not the same surface
  int source_stride = 4;               // use every n-th source point (~25k of a 100k cloud)
  // Reliable pixels only (AlignSensors): ToF depth is worst at grazing
  // incidence (Fankhauser et al.: +6.4 mm at 80 deg) and next to depth
  // discontinuities (flying pixels mixing foreground and background).
  double max_incidence_deg = 70.0;     // angle between the normal and the view ray
  // Pixels next to a hole or a depth jump (a 3x3 neighbour this much
  // farther/closer) are dropped, and those within the margin of one.
  int edge_margin_px = 0;
  double edge_jump_m = 0.03;
  // Mixed-depth pixels: a (2 fit_radius_px + 1)^2 window fitting no plane
  // within this rms, m (0 = off): where ribbons leave gaps the ToF sum mixes
  // hair with the neck or wall. A surface fits within ~1.5 mm at Kinect v2
  // noise; 2.5 mm took `default`'s side sensors from 4.2-18.8 mm of error to
  // 0.8-3.3 mm (with the plane rules below); 2.0 mm was worse.
  double max_fit_rms_m = 0.0025;
  int fit_radius_px = 2;
  // Noise-relative threshold (> 0 replaces max_fit_rms_m): this times the
  // cloud's median window-fit rms. Off: no one factor beat 2.5 mm on every
  // tune capture and noise level (results/depth_noise).
  double fit_rms_scale = 0.0;
  // Stop when an update is smaller than both (after the gate has annealed).
  double min_rotation_update_deg = 1e-4;
  double min_translation_update_m = 1e-7;
  int min_correspondences = 50;
  // Room planes (walls, floor) as infinite planes: the sensors see different
  // patches of them, which nearest-neighbour correspondences cannot pair, yet
  // a plane fixes its normal translation and two rotations. Around a head
  // they are the only rigid non-hair surfaces the sensors share (the hair's
  // ToF depth is biased into the hair volume).
  bool use_planes = true;
  int max_planes = 4;                  // per sensor cloud
  double plane_inlier_m = 0.01;        // RANSAC inlier distance (several noise sigmas at 2 m)
  int min_plane_points = 400;          // fewer inliers: not a plane
  double min_plane_extent_m = 0.4;     // a plane's larger spread (2 sigmas); excludes head patches
  // Its smaller in-plane spread (2 sigmas). A narrow strip's normal is poorly
  // fixed about its long axis: the back sensor sees the floor only as a 6 cm
  // sliver at the wall corner, whose fit tilts 0.5 deg, 8 mm off under the
  // head; as a plane it put 0.1-0.3 deg into the side sensors' pitch. Its
  // points still pair with a side sensor's wide floor plane.
  double min_plane_width_m = 0.1;
  // Plane inliers take their plane's normal in the point pairs: noisy point
  // normals on a wall give pairs a spurious grip on motions along the wall
  // (a side sensor's viewing axis), which held seed 2's right sensor 15 mm off.
  bool plane_normals = true;
  // The other cloud's points near a plane: within this distance (calibration
  // error ~10 mm, plus margin) and normal angle (loose: normals mix at corners).
  double plane_match_angle_deg = 30.0;
  double plane_match_offset_m = 0.03;
  int plane_points = 3000;             // points used per plane constraint
  double plane_weight = 1.0;           // weight of a plane residual relative to a point pair
  // Hair points (on the 2D hair masks): ToF depth on hair lies too far along
  // each sensor's rays, which pulls the side sensors 2-4 mm out along their
  // viewing axes.
  //  "none"       the paper's ICP: hair points as they are;
  //  "fixed"      every hair point moves hair_bias_m back toward its sensor;
  //  "shared"     that, then one more bias for all hair, estimated in the solve;
  //  "per_sensor" that, then one estimated bias per cloud (nearly degenerate
  //               with the translation along the viewing axis).
  // "none": on the ribbon-wisp scenes "fixed" was worse (`default` left 4.34
  // / right 2.18 mm against 4.22 / 1.89), and the amount depends on the hair.
  std::string hair_bias = "none";
  double hair_bias_m = 0.004;  // m; 3-8 mm all cut the error on interleaved-wisp captures
  double hair_weight = 1.0;  // weight of a source hair point's residual (1: as any point)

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
    v("max_incidence_deg", max_incidence_deg, "drop points seen at more than this incidence");
    v("edge_margin_px", edge_margin_px,
      "also drop points this close (pixels) to a hole or depth jump");
    v("edge_jump_m", edge_jump_m, "depth difference that counts as a jump");
    v("max_fit_rms_m", max_fit_rms_m,
      "mixed depth: largest plane-fit rms of a point's window (0 = off)");
    v("fit_radius_px", fit_radius_px, "mixed depth: window radius (depth pixels)");
    v("fit_rms_scale", fit_rms_scale,
      "mixed depth: threshold = this times the cloud's median fit rms (0 = max_fit_rms_m)");
    v("min_rotation_update_deg", min_rotation_update_deg, "convergence: rotation update");
    v("min_translation_update_m", min_translation_update_m, "convergence: translation update");
    v("min_correspondences", min_correspondences, "fewer: keep the calibration, warn");
    v("use_planes", use_planes, "add room planes (walls, floor) as infinite-plane constraints");
    v("max_planes", max_planes, "planes detected per sensor cloud");
    v("plane_inlier_m", plane_inlier_m, "plane RANSAC inlier distance");
    v("min_plane_points", min_plane_points, "fewest inliers of a plane");
    v("min_plane_extent_m", min_plane_extent_m, "smallest larger spread of a plane");
    v("min_plane_width_m", min_plane_width_m, "smallest smaller in-plane spread of a plane");
    v("plane_normals", plane_normals, "plane inliers take their plane's normal in point pairs");
    v("plane_match_angle_deg", plane_match_angle_deg, "points near a plane: normal angle");
    v("plane_match_offset_m", plane_match_offset_m, "points near a plane: distance");
    v("plane_points", plane_points, "points used per plane constraint");
    v("plane_weight", plane_weight, "weight of a plane residual");
    v("hair_bias", hair_bias, "hair depth bias along the rays: none, fixed, shared, per_sensor");
    v("hair_bias_m", hair_bias_m, "hair depth bias removed before the solve (metres)");
    v("hair_weight", hair_weight, "weight of hair residuals (needs the hair masks)");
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
  // Hair bias estimated by the solve (options.hair_bias shared/per_sensor;
  // AlignSensors adds the removed hair_bias_m to both).
  double source_hair_bias_m = 0;
  double target_hair_bias_m = 0;
};

// A plane n . x = offset (unit n) and the indices of its inliers.
struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double offset = 0;
  double extent_m = 0;  // 2 sigmas along the plane's larger spread
  double width_m = 0;   // 2 sigmas along its smaller in-plane spread
  std::vector<int> inliers;
};
// Up to options.max_planes large planes among points[candidates] (normal-guided
// RANSAC, then least squares), largest first. Deterministic.
std::vector<Plane> DetectPlanes(const std::vector<Eigen::Vector3f>& points,
                                const std::vector<Eigen::Vector3f>& normals,
                                const std::vector<int>& candidates, const IcpOptions& options);
// Points that must lie on a plane (n . x = offset): source points on a
// target plane (they move with the estimate), or, with `on_source_plane`,
// target points on a plane of the source cloud (the plane moves with it;
// normal and offset in the source's starting world frame).
struct PlaneConstraint {
  std::vector<Eigen::Vector3f> points;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double offset = 0;
  bool on_source_plane = false;
};

// Per-point tags of a cloud for the hair handling (AlignSensors fills them).
// Empty: no point is hair; else one entry per point in both vectors.
struct IcpPointTags {
  std::vector<uint8_t> hair;         // 1 = on the 2D hair mask
  std::vector<Eigen::Vector3f> ray;  // unit view ray from the sensor, same frame as the points
};

IcpResult AlignPointToPlane(const std::vector<Eigen::Vector3f>& source,
                            const std::vector<Eigen::Vector3f>& source_normals,
                            const std::vector<Eigen::Vector3f>& target,
                            const std::vector<Eigen::Vector3f>& target_normals,
                            const CloudKdTree& target_index, const IcpOptions& options,
                            const std::vector<PlaneConstraint>& planes = {},
                            const IcpPointTags& source_tags = {},
                            const IcpPointTags& target_tags = {});
// Convenience: builds the index.
IcpResult AlignPointToPlane(const std::vector<Eigen::Vector3f>& source,
                            const std::vector<Eigen::Vector3f>& source_normals,
                            const std::vector<Eigen::Vector3f>& target,
                            const std::vector<Eigen::Vector3f>& target_normals,
                            const IcpOptions& options);

// One sensor's part of AlignSensors (the reference sensor: its planes and
// threshold only).
struct IcpSummary : Summary<IcpSummary> {
  IcpSummary() : Summary("icp") {}
  int64_t planes = 0;                // room planes found in the sensor's cloud
  double fit_rms_threshold_mm = 0;   // the mixed-depth threshold of its points (0: off)
  int64_t matched_planes = 0;        // plane constraints of its solve
  double rotation_update_deg = 0;    // the rotation ICP applied
  double translation_update_mm = 0;  // the translation ICP applied
  double rmse_mm = 0;                // point-to-plane RMS after the solve
  int64_t correspondences = 0;
  int64_t iterations = 0;
  double hair_bias_mm = 0;            // estimated hair depth bias (hair_bias modes)
  double reference_hair_bias_mm = 0;  // the reference cloud's, in the same solve
  template <class V>
  void Fields(V& v) {
    v("planes", planes, "room planes found");
    v("fit_rms_threshold_mm", fit_rms_threshold_mm, "mixed-depth threshold, mm", Combine::kMax);
    v("matched_planes", matched_planes, "plane constraints used");
    v("rotation_update_deg", rotation_update_deg, "rotation applied, deg", Combine::kMax);
    v("translation_update_mm", translation_update_mm, "translation applied, mm", Combine::kMax);
    v("rmse_mm", rmse_mm, "point-to-plane RMS after the solve, mm", Combine::kMax);
    v("correspondences", correspondences, "point pairs of the last iteration");
    v("iterations", iterations, "iterations", Combine::kMax);
    v("hair_bias_mm", hair_bias_mm, "estimated hair depth bias, mm", Combine::kMax);
    v("reference_hair_bias_mm", reference_hair_bias_mm, "the reference's hair bias, mm",
      Combine::kMax);
  }
};

// Sets normals[k] to the plane's normal for every inlier k of every plane.
void AssignPlaneNormals(const std::vector<Plane>& planes, std::vector<Eigen::Vector3f>* normals);

// Indices into cloud.points of the points ICP uses (reliable pixels: not at
// grazing incidence, not at a hole or depth jump, not mixed depth).
// `fit_threshold_m` (optional) receives the mixed-depth threshold used (0: off).
std::vector<int> SelectIcpPoints(const SensorCloud& cloud, const Rigid3& world_from_depth,
                                 const IcpOptions& options, double* fit_threshold_m = nullptr);

// Hair points moved `bias_m` back toward their sensor (p - bias_m * ray).
std::vector<Eigen::Vector3f> RemoveHairBias(const std::vector<Eigen::Vector3f>& points,
                                            const IcpPointTags& tags, double bias_m);

// 1 where the point cloud.points[indices[s]] maps (through color_from_depth)
// onto a hair pixel of `hair_mask` (CV_8UC1, color size); all 0 when empty.
std::vector<uint8_t> HairFlags(const Sensor& sensor, const SensorCloud& cloud,
                               const std::vector<int>& indices, const cv::Mat& hair_mask);

struct AlignInputs {
  std::string reference;  // the sensor the others are aligned onto
  // Empty, or one per sensor: the 2D stage's CV_8UC1 color-size masks; they
  // mark the hair points for the hair options; without them every point is
  // treated alike (the paper's ICP).
  std::vector<cv::Mat> hair_masks;
};

// Aligns every non-reference sensor onto the reference: updates
// sensors[i].world_from_depth and re-transforms clouds[i] (same order).
// `summaries` (optional) receives one summary per sensor, in order; each
// one's seconds are its own point selection and solve.
void AlignSensors(const AlignInputs& inputs, const IcpOptions& options,
                  std::vector<Sensor>* sensors, std::vector<SensorCloud>* clouds,
                  std::vector<IcpSummary>* summaries = nullptr);

}  // namespace hairlab
