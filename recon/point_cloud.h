// Point clouds of each sensor and the color<->depth mapping (the paper's
// Section 5.1 input, and its "Kinect coordinate mapping" of Section 5.2).
//
// Takes one sensor's calibration and depth/color frames; gives
//  - the organised depth-frame points (raw depth.png + depth_offset_mm, planar Z,
//    unprojected through the depth camera's distortion model), with a
//    flying-pixel filter and normals from the organised grid;
//  - the same points and normals in the world frame (world_from_depth) with a
//    color for every point the color camera sees;
//  - the mapping from color pixels to 3D: the depth grid is rasterised as a
//    triangle mesh into the color image with a z-buffer, so every color pixel
//    the depth camera sees holds the planar depth of the nearest surface in the
//    color frame (`color_depth`). Triangles across a depth jump are not drawn.
//    A depth pixel counts as seen by the color camera when its color-frame depth
//    is within `occlusion_tolerance` (relative) of the z-buffer at the pixel it
//    maps to: the portable equivalent of libfreenect2's z-buffer filter
//    (docs/references.md: 5x3 window, 1 % tolerance), with the exact pinhole model and
//    color_from_depth in place of the device's polynomial.
// The merged cloud of all sensors is the hair volume (the paper uses the
// clouds directly as the volume).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/capture.h"
#include "core/sensor.h"
#include "core/stage.h"

namespace hairlab {

struct PointCloudOptions {
  // libfreenect2's default clip range (docs/references.md).
  double min_depth_m = 0.5;
  double max_depth_m = 4.5;
  // Flying-pixel filter: a pixel is kept when at least `min_neighbors` of its 8
  // neighbours are valid and within max_neighbor_jump_m (relative jump
  // scaled by depth below). 0 disables the filter.
  int min_neighbors = 4;
  double max_neighbor_jump_m = 0.02;  // ~10 noise sigmas at 1 m (Fankhauser et al.)
  // Normals from central differences over +-normal_step_px on the grid.
  int normal_step_px = 2;
  // Mesh triangles whose vertices differ in depth by more than this (metres,
  // plus relative_edge_jump * depth) are not drawn into the color mapping.
  double max_edge_jump_m = 0.02;
  double relative_edge_jump = 0.01;
  // libfreenect2's z-buffer tolerance: 1 %.
  double occlusion_tolerance = 0.01;
  // Keep every `stride`-th valid pixel in the world-frame list (1 = all).
  int stride = 1;

  template <class V>
  void Fields(V& v) {
    v("min_depth_m", min_depth_m, "near clip (libfreenect2: 0.5 m)");
    v("max_depth_m", max_depth_m, "far clip (libfreenect2: 4.5 m)");
    v("min_neighbors", min_neighbors, "flying-pixel filter: valid close neighbours needed (0 = off)");
    v("max_neighbor_jump_m", max_neighbor_jump_m, "flying-pixel filter: neighbour depth jump");
    v("normal_step_px", normal_step_px, "normals: central-difference step on the depth grid");
    v("max_edge_jump_m", max_edge_jump_m, "mapping: mesh edges longer in depth are cut");
    v("relative_edge_jump", relative_edge_jump, "mapping: relative part of the edge cut");
    v("occlusion_tolerance", occlusion_tolerance, "z-buffer occlusion test (libfreenect2: 0.01)");
    v("stride", stride, "keep every stride-th valid pixel in the cloud");
  }
  void Check() const;
};

struct SensorCloud {
  std::string sensor;
  // Organised, depth frame: CV_32FC3 points and normals (NaN where invalid).
  cv::Mat points_depth;
  cv::Mat normals_depth;
  // The mapping: CV_32FC1 at color size, planar depth (metres) in the color
  // frame of the nearest surface the depth camera saw there; 0 = none.
  cv::Mat color_depth;
  // CV_32FC1, depth size: the IR amplitude times the squared range (m^2), a
  // reflectance proxy (ToF amplitude falls off as 1 / range^2): dark hair
  // (~0.1 at 850 nm) is several times dimmer than skin or a wall. 0 where the
  // pixel is invalid; empty when the frames carry no IR image.
  cv::Mat ir_reflectance;
  // World frame (world_from_depth of the sensor when built; see Transform()).
  std::vector<Eigen::Vector3f> points;
  std::vector<Eigen::Vector3f> normals;  // unit, facing the sensor
  std::vector<Eigen::Vector3f> colors;   // RGB [0, 1]; grey where the color camera is occluded
  std::vector<uint8_t> seen_by_color;    // 1 where the z-buffer test passes
  std::vector<int> pixel;                // depth pixel index y * width + x

  // Recomputes points/normals from points_depth with a new world_from_depth.
  void Transform(const Rigid3& world_from_depth);
};

struct PointCloudSummary : Summary<PointCloudSummary> {
  PointCloudSummary() : Summary("cloud") {}
  int64_t valid_pixels = 0;         // depth pixels with a depth
  int64_t flying_removed = 0;       // flying pixels dropped
  int64_t points = 0;               // points in the cloud
  int64_t seen_by_color = 0;        // points the color camera sees
  int64_t color_pixels_mapped = 0;  // color pixels given a depth
  template <class V>
  void Fields(V& v) {
    v("valid_pixels", valid_pixels, "depth pixels with a depth");
    v("flying_removed", flying_removed, "flying pixels dropped");
    v("points", points, "points in the cloud");
    v("seen_by_color", seen_by_color, "points the color camera sees");
    v("color_pixels_mapped", color_pixels_mapped, "color pixels given a depth");
  }
};

SensorCloud BuildSensorCloud(const Sensor& sensor, const SensorFrames& frames,
                             const PointCloudOptions& options, PointCloudSummary* summary = nullptr);

// The color<->depth mapping, through `cloud.color_depth`: the world point the
// color camera sees at `color_pixel` (nearest mapped pixel within
// `search_radius_px`, nearest first). False when none is mapped.
bool ColorPixelToWorld(const Sensor& sensor, const SensorCloud& cloud,
                       const Eigen::Vector2d& color_pixel, int search_radius_px,
                       Eigen::Vector3d* world);
// Color-frame planar depth at a pixel (bilinear over mapped neighbours), 0 if none.
float SampleColorDepth(const cv::Mat& color_depth, const Eigen::Vector2d& pixel);

// Mixed depth (shared by ICP and lifting): for every depth pixel, the rms
// distance of the valid points of its (2 radius + 1)^2 window from their
// least-squares plane (the smallest eigenvalue of their covariance, square
// root), metres; NaN where the pixel is invalid or fewer than 4 window points
// are. Where ribbons of hair leave gaps, the ToF phasor sum mixes hair with
// the neck or wall behind it into depths in between, smaller than a jump; a
// surface's window fits its plane within the noise, a mixed window does not.
// CV_64FC1, depth size. Rows run in parallel; the result does not depend on
// the thread count.
cv::Mat WindowPlaneFitRms(const cv::Mat& points_depth, int radius);

// A robust scale of the noise: the median of the finite values of `fit_rms`
// at the nonzero pixels of `where` (CV_8UC1, same size; empty = everywhere).
// 0 when there is none.
double MedianFitRms(const cv::Mat& fit_rms, const cv::Mat& where = cv::Mat());

// A merged cloud written as a PLY point cloud (x y z nx ny nz red green blue).
void WriteCloudPly(const std::filesystem::path& path, const std::vector<Eigen::Vector3f>& points,
                   const std::vector<Eigen::Vector3f>& normals,
                   const std::vector<Eigen::Vector3f>& colors);

}  // namespace hairlab
