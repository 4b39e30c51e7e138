// The Kinect v2 color camera model (docs/simulator.md, "Color"), and the per-color-pixel
// ground truth that falls out of the same samples.
//
// 1920x1080 through the distorted color camera at world_from_color. Stratified
// supersampling: with `adaptive`, a first pass of initial_samples per pixel
// over the whole image, then samples_per_pixel more in every pixel whose first
// pass sees hair or the board, that has a hair neighbour, or whose 3x3
// neighbourhood's first-pass radiances spread by more than adaptive_threshold
// (edges, penumbrae); otherwise samples_per_pixel everywhere. Shading (linear
// RGB): diffuse surfaces (skin, walls, floor, the checkerboard's texture) lit
// by the key light and the fill;
// hair fibres with Kajiya-Kay diffuse (sin of the fibre-light angle) plus two
// Marschner-style longitudinal lobes around the half angle: the primary (R,
// white, shifted by highlight_shift_deg, times the cos(phi/2) azimuthal term)
// and the tinted secondary (TRT, shifted by -1.5x, twice as wide); the per-strand
// albedo spread makes the strand texture. Shadows: one shadow ray per sample to a
// random point of the key light's disc, against the whole scene (hair fibres are
// opaque, so hair shadows itself and the head softly, in proportion to its
// coverage). Then sensor noise (read + shot), the sRGB tone curve, 8 bits; the
// JPEG step is the capture writer's (jpeg_quality).
//
// Truth per color pixel from the same samples: hair mask = at least half of the
// samples hit hair; orientation = the doubled-angle mean of the hair samples'
// tangents projected through the camera (radians in [0, pi), NaN off the mask);
// strand id = the true strand of the hair sample nearest the pixel centre.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include <opencv2/core.hpp>

#include "core/progress.h"
#include "sim/embree_scene.h"
#include "sim/scene.h"

namespace hairlab {

struct ColorView {
  CameraModel camera;
  Rigid3 world_from_color;  // true pose
  int sensor_index = 0;
  // The color camera's ray table, CameraRays(camera, world_from_color), shared
  // by a fixed sensor's frames as DepthView::rays. Empty: RenderColor builds it.
  std::shared_ptr<const CameraRays> rays;
};

struct ColorFrame {
  cv::Mat color;        // CV_8UC3 BGR
  cv::Mat hair_mask;    // CV_8UC1, 255 = hair
  cv::Mat orientation;  // CV_32FC1, radians in [0, pi), NaN off hair
  cv::Mat strand_id;    // CV_32SC1 holding uint32 ids, 0xFFFFFFFF none
  int64_t primary_rays = 0, shadow_rays = 0, refined_pixels = 0;
  double seconds = 0;
  int64_t rays() const { return primary_rays + shadow_rays; }
  std::string BriefReport() const;
};

ColorFrame RenderColor(const EmbreeScene& scene, const ColorView& view,
                       const ColorModelOptions& options, uint64_t seed, cv::Rect roi = {},
                       Progress* progress = nullptr);

// Orientation in the image (radians in [0, pi)) of a 3D tangent at a point,
// through the camera's projection (with distortion).
float ProjectedOrientation(const CameraModel& camera, const Rigid3& camera_from_world,
                           const Eigen::Vector3f& point, const Eigen::Vector3f& tangent);

}  // namespace hairlab
