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
  // Mixed-depth pixels: a window of (2 fit_radius_px + 1)^2 depth pixels
  // whose points fit no plane within max_fit_rms_m (rms distance; 0 = off).
  // Where ribbons of hair leave gaps, the neck and the wall show through and
  // the ToF phasor sum mixes them with the hair, depths differing by less
  // than a jump. Kinect v2 noise at 1 m is ~1.3 mm (Fankhauser et al.), so a
  // surface fits within ~1.5 mm; 2.5 mm keeps smooth hair. Measured on the
  // ribbon scenes (default seeds 1/2, from the calibration): this rule in
  // place of the old 3 px edge margin, with the two plane rules below, took
  // the side sensors from 4.2/1.9 and 7.9/18.8 mm to 3.3/1.5 and 0.8/1.4 mm;
  // 2.0 mm or a 1-2 px margin on top were worse (up to 11 mm on seed 2).
  double max_fit_rms_m = 0.0025;
  int fit_radius_px = 2;
  // Noise-relative form of the test (> 0 replaces max_fit_rms_m): the
  // threshold is this many times the median window-fit rms of the cloud's
  // candidate points (WindowPlaneFitRms, MedianFitRms), a robust estimate of
  // the capture's own noise: an absolute 2.5 mm kept more mixed pixels at
  // half the Kinect's noise (depth_noise study: F1 0.350 at 0.5 against
  // 0.404 at 1.0), where the mixing, not the noise, sets a window's rms.
  // The medians are 1.45 (back) and 1.8-1.9 mm (sides) at the Kinect's
  // noise. Not the default: measured left / right translation error (mm),
  // absolute 2.5 mm against k = 1.5 / 2 / 2.5: default s1 3.53 / 1.69 against
  // 3.42 / 1.44 at 1.5; default s2 1.78 / 1.40 against 1.67 / 0.99 at 1.5 and
  // 2.96 / 0.85 at 2.5; noise 0.5 s1 3.08 / 1.27 against 3.23 / 1.17 at 1.5;
  // noise 0.5 s2 8.25 / 1.24 against 28.9 / 1.27 at 1.5, 10.3 / 1.38 at 2 and
  // 3.09 / 1.13 at 2.5. No one k is better everywhere.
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
  // Hair points (those on the 2D hair mask, when AlignSensors is given the
  // masks). ToF depth on hair mixes returns from fibres behind the first one,
  // so each sensor's hair lies too far along its own rays. With the true
  // poses and depth offsets of the simulated captures, a side sensor's hair
  // sits 0.7-1.9 mm inside the back sensor's along the normal where they
  // overlap, which pulls the side sensors 2-4 mm out along their viewing
  // axes: the only rigid surfaces they share with the back (wall, floor)
  // cannot fix that axis.
  //  "none"       the paper's ICP: hair points as they are;
  //  "fixed"      every hair point moves hair_bias_m back toward its sensor;
  //  "shared"     that, then one more bias for all hair, estimated in the solve;
  //  "per_sensor" that, then one estimated bias per cloud. Measured: nearly
  //               degenerate with the translation along the viewing axis (the
  //               left bias ran to 15 mm on default), so not the default.
  // hair_bias_m = 4 mm: on the session-2 captures (interleaved wisps) 3-8 mm
  // all cut the along-axis error, 4 mm by 0.5-2 mm where hair decides it;
  // "shared" estimated only 0.2-0.9 mm more and did not help. On the ribbon
  // wisps of the bundled scenes since, "fixed" was worse than "none" (default
  // seed 1: left 4.34 / right 2.18 mm against 4.22 / 1.89), so the default is
  // the paper's "none": the amount depends on the hair and is no constant a
  // real rig could take from us (Kinect v2 on hair: none published we know).
  std::string hair_bias = "none";
  double hair_bias_m = 0.004;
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

// A KD-tree over a fixed set of points (nanoflann); built once per target.
class CloudKdTree {
 public:
  explicit CloudKdTree(const std::vector<Eigen::Vector3f>* points);
  ~CloudKdTree();
  CloudKdTree(const CloudKdTree&) = delete;
  CloudKdTree& operator=(const CloudKdTree&) = delete;
  // Nearest point index (-1 when empty) and its squared distance.
  int Nearest(const Eigen::Vector3f& query, float* dist_sq) const;
  // All points within `radius`, indices only.
  void Radius(const Eigen::Vector3f& query, float radius, std::vector<int>* out) const;

 private:
  struct Impl;
  Impl* impl_;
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

struct AlignmentSummary {
  StageSummary stage{"icp"};
  std::vector<std::pair<std::string, IcpResult>> per_sensor;
  std::string BriefReport() const { return stage.BriefReport(); }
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

// Aligns every non-reference sensor onto `reference`: updates
// sensors[i].world_from_depth and re-transforms clouds[i] (same order).
// `hair_masks` (empty, or one per sensor: the 2D stage's CV_8UC1 color-size
// masks) mark the hair points for the hair options; without them every point
// is treated alike (the paper's ICP).
AlignmentSummary AlignSensors(const std::string& reference, std::vector<Sensor>* sensors,
                              std::vector<SensorCloud>* clouds, const IcpOptions& options,
                              const std::vector<cv::Mat>& hair_masks = {});

}  // namespace hairlab
