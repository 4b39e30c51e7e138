// Head localisation of one sensor's view, before the hair mask (the paper
// captures a seated person and says nothing of finding the head; this is
// hairlab's choice). The hair mask keeps only hair attached to the head it
// finds, so shoulders, clothes, furniture and walls stay out of the mask; a
// view with no head gets no hair at all.
//
// Reads only what a real capture has: the depth image and the calibration
// (the colour image is not needed to find the head; its size and camera
// place the head region). Method, in the depth camera frame:
//  1. Valid depth pixels within [min_depth_m, max_depth_m] are unprojected;
//     a normal per pixel comes from the covariance of the points in a
//     (2 normal_radius_px + 1)^2 window (no window across a depth step of
//     more than max_depth_jump_m); windows that are not locally planar
//     (surface variation above max_surface_variation) give no normal.
//  2. Every point with a normal votes for sphere centres p - R n (n towards
//     the camera) at radii R in [min_radius_m, max_radius_m] (radius_step_m
//     apart) into voxels of vote_voxel_m, weighted by the pixel's area on the
//     surface (m^2): a head (with its hair) is a sphere-like cap and its
//     votes meet; a plane's spread over a plane, a cylinder's along a line.
//  3. The max_candidates strongest peaks (3x3x3 voxel sums; of peaks whose
//     directions from the camera are closer than their angular radius, the
//     strongest) are refined by a least-squares sphere fit to their
//     inliers and checked on the sphere's projected disc in the depth image:
//     the share of its measured pixels on the sphere (within
//     inlier_tolerance_m, normal within max_normal_angle_deg) must reach
//     min_coverage, the measured share of the disc min_valid_share (dark hair
//     reads 0 on a Kinect v2, so holes are allowed), the share of pixels in
//     front of the sphere stay below max_front_share, and a ring just outside
//     the disc (ring_inner to ring_outer radii) must be at least
//     min_ring_background behind the sphere's centre or unmeasured (a head
//     stands out of its surroundings; a patch of a larger curved surface
//     does not), the same of its upper half min_top_background. A
//     candidate's score is its covered area times the upper ring's
//     background share squared; of those within min_score_share of the best
//     score, the highest in the image is the head (the body is below it).
//  4. The head region in the colour image: a capsule around the head's
//     projected centre, region_radius head radii wide, reaching region_down
//     head radii further down the image (hair hangs; cameras are upright);
//     the head disc is the sphere's projection.
//  5. Across views (AgreeOnHead, run by Reconstruct before the masks): the
//     sensors see one head, so where two or more views' heads agree in the
//     world frame, a view whose own is elsewhere (a shoulder, a ponytail
//     hiding the head) or missing takes the agreed one.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/capture.h"
#include "core/options.h"
#include "core/sensor.h"
#include "core/stage.h"

namespace hairlab {

// The thresholds were chosen on the tune split's captures (seed 1; the
// candidates' numbers of `default`, `ponytail`, `wavy`, `straight_dark`)
// against the real iai_kinect2 room (frames 0000, 0001), where every
// candidate must fail: heads cover 0.48-0.63 of their disc, the room's
// best candidates 0.29-0.33; shoulders are as round as heads but have 0.70-0.82
// of their upper ring behind them, heads 0.85-0.98.
struct HeadLocatorOptions {
  bool enabled = true;  // false: no localisation; the mask searches the whole depth foreground
  double min_depth_m = 0.4;  // head centre range: nearer than the Kinect v2's 0.5 m cannot be measured
  double max_depth_m = 2.0;  // farther, a head is under 60 colour px across and its hair unresolved
  double min_radius_m = 0.07;  // head-with-hair sphere radius range: adult heads 0.075-0.1, hair adds
  double max_radius_m = 0.15;
  double radius_step_m = 0.01;  // radii voted for
  int normal_radius_px = 4;     // normal window half-size, depth px (~2 cm at 0.8 m)
  double max_depth_jump_m = 0.03;  // a larger step to the window centre is another surface
  double max_surface_variation = 0.05;  // smallest / summed covariance eigenvalue: above, no normal
  double vote_voxel_m = 0.015;  // vote grid
  int max_candidates = 12;      // vote peaks checked
  double inlier_tolerance_m = 0.015;  // on the sphere: |distance - R| below this
  double max_normal_angle_deg = 35.0;  // and its normal this close to the sphere's
  double min_coverage = 0.4;  // measured disc pixels on the sphere (a plane ~0.25, the room <= 0.33)
  double min_valid_share = 0.25;  // measured share of the disc
  double max_front_share = 0.35;  // disc pixels in front of the sphere (`ponytail` back: its tail, 0.29)
  double ring_inner = 1.2;   // background ring, head radii
  double ring_outer = 1.6;
  double min_ring_background = 0.35;  // ring share behind the centre or unmeasured
  double min_top_background = 0.6;    // the same of the ring's upper half (nothing sits on a head)
  // Of the candidates scoring at least this share of the strongest (covered
  // area x background above squared), the highest in the image is the head.
  double min_score_share = 0.3;
  // Head region in the colour image, head radii (region_down: `default`
  // right view mask IoU 0.49 at 4 radii, 0.94 at 2.5: the sweater below the
  // hair; `ponytail` right 0.86 -> 0.85).
  double region_radius = 2.0;
  double region_down = 2.5;
  // Several sensors see one head: where at least two views' heads agree
  // within agree_m (world frame), a view whose own head is elsewhere or
  // missing takes theirs (`ponytail` back view: the tail hides the head, and
  // a shoulder was taken for it).
  bool multi_view = true;
  double agree_m = 0.08;

  template <class V>
  void Fields(V& v) {
    v("enabled", enabled, "find the head before the hair mask (false: the whole depth foreground)");
    v("min_depth_m", min_depth_m, "nearest head centre, metres from the depth camera");
    v("max_depth_m", max_depth_m, "farthest head centre, metres from the depth camera");
    v("min_radius_m", min_radius_m, "smallest head sphere radius (hair included), metres");
    v("max_radius_m", max_radius_m, "largest head sphere radius (hair included), metres");
    v("radius_step_m", radius_step_m, "spacing of the radii voted for, metres");
    v("normal_radius_px", normal_radius_px, "normal window half-size, depth px");
    v("max_depth_jump_m", max_depth_jump_m, "depth step that separates surfaces in a window, metres");
    v("max_surface_variation", max_surface_variation,
      "smallest over summed covariance eigenvalue above which a window has no normal");
    v("vote_voxel_m", vote_voxel_m, "sphere-centre vote voxel, metres");
    v("max_candidates", max_candidates, "vote peaks checked");
    v("inlier_tolerance_m", inlier_tolerance_m, "a point this close to the sphere is on it, metres");
    v("max_normal_angle_deg", max_normal_angle_deg,
      "an inlier's normal is within this of the sphere's, degrees");
    v("min_coverage", min_coverage, "least share of the disc's measured pixels on the sphere");
    v("min_valid_share", min_valid_share, "least measured share of the sphere's disc");
    v("max_front_share", max_front_share, "most share of the disc in front of the sphere");
    v("ring_inner", ring_inner, "background ring inner radius, head radii");
    v("ring_outer", ring_outer, "background ring outer radius, head radii");
    v("min_ring_background", min_ring_background,
      "least share of the ring behind the head's centre or unmeasured");
    v("min_top_background", min_top_background,
      "least share of the ring's upper half (image up) behind the head's centre or unmeasured");
    v("min_score_share", min_score_share,
      "candidates scoring this share of the strongest compete; the highest in the image wins");
    v("region_radius", region_radius, "hair region half-width around the head centre, head radii");
    v("region_down", region_down, "hair region reach below the head centre (image down), head radii");
    v("multi_view", multi_view, "views whose head disagrees with the others' take the agreed head");
    v("agree_m", agree_m, "two views' heads agree within this distance (world frame), metres");
  }
  void Check() const;
};

// What the localisation found in one view.
struct HeadLocation {
  bool found = false;
  std::string reason;                  // why (found: where; not found: what failed)
  Eigen::Vector3d centre_depth{0, 0, 0};  // sphere centre, depth camera frame, metres
  double radius_m = 0;
  double coverage = 0;                 // of the chosen (or best rejected) candidate
  Eigen::Vector2d centre_color_px{0, 0};  // the centre projected into the colour image
  double radius_color_px = 0;          // the sphere's radius there, px
  cv::Mat disc;    // CV_8UC1 colour size: the head sphere's projection (found only)
  cv::Mat region;  // CV_8UC1 colour size: where hair attached to the head may lie (found only)
};

struct HeadSummary : Summary<HeadSummary> {
  HeadSummary() : Summary("head") {}
  int found = 0;              // 1 when a head was found
  int candidates = 0;         // vote peaks checked
  double coverage = 0;        // measured disc pixels on the sphere (best candidate)
  double valid_share = 0;     // measured share of the disc (best candidate)
  double ring_background = 0; // ring share behind or unmeasured (best candidate)
  double radius_m = 0;        // head sphere radius (found)
  double range_m = 0;         // distance of its centre from the depth camera (found)
  int from_views = 0;         // 1 when the head was placed from the other views' agreed head
  template <class V>
  void Fields(V& v) {
    v("found", found, "views where a head was found");
    v("candidates", candidates, "sphere candidates checked");
    v("coverage", coverage, "best candidate's disc pixels on the sphere", Combine::kMax);
    v("valid_share", valid_share, "best candidate's measured share of its disc", Combine::kMax);
    v("ring_background", ring_background, "best candidate's ring share behind it", Combine::kMax);
    v("radius_m", radius_m, "head sphere radius, metres", Combine::kMax);
    v("range_m", range_m, "head centre distance from the depth camera, metres", Combine::kMax);
    v("from_views", from_views, "views whose head was placed from the other views'");
  }
};

// Finds the head in one view (see the header comment). Needs frames.depth_mm
// (CV_16UC1 of the depth camera's size); frames.color is not read.
HeadLocation LocateHead(const Sensor& sensor, const SensorFrames& frames, const HeadLocatorOptions& options,
                      HeadSummary* summary = nullptr);

// The multi-view check (HeadLocatorOptions::multi_view): `heads[i]` is
// sensors[i]'s; views that disagree with (or lack) a head on which at least
// two views agree get it, projected into their own cameras (summaries[i],
// when given, records it). Needs the sensors' world_from_depth.
void AgreeOnHead(const std::vector<Sensor>& sensors, const HeadLocatorOptions& options,
                 std::vector<HeadLocation>* heads, std::vector<HeadSummary*> summaries = {});

// Step 4 alone: the head's disc and region in the colour image of `sensor`
// for a sphere at `centre_depth` (depth camera frame) of `radius_m`; fills
// the colour fields of *head.
void PlaceHeadInColor(const Sensor& sensor, const HeadLocatorOptions& options, HeadLocation* head);

}  // namespace hairlab
