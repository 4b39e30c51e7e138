#include "eval/null_model.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/options.h"
#include "core/parallel.h"
#include "core/rng.h"

namespace hairlab {

void NullModelOptions::Check() const {
  CheckRange("step_mm", step_mm, 0.01, 100.0);
  const double g = std::sqrt(gravity[0] * gravity[0] + gravity[1] * gravity[1] +
                             gravity[2] * gravity[2]);
  HAIRLAB_CHECK(std::isfinite(g) && g > 1e-9, "gravity must be a non-zero vector");
  HAIRLAB_CHECK(depth_median_px >= 1 && depth_median_px <= 31 && depth_median_px % 2 == 1,
                "depth_median_px must be odd in [1, 31], got ", depth_median_px);
  CheckRange("max_jump_mm", max_jump_mm, 0.01, 1000.0);
  CheckRange("attempts", attempts, 1, 1000);
  CheckRange("occlusion_tolerance_mm", occlusion_tolerance_mm, 0.1, 1000.0);
  HAIRLAB_CHECK(registration == "recon" || registration == "capture",
                "null_model.registration must be \"recon\" or \"capture\", got \"", registration,
                "\"");
}

std::string NullModelSummary::BriefReport() const {
  return StrCat("null model: ", strands_built, " of ", strands_asked, " strands, ",
                length_built_m, " of ", length_asked_m, " m, from ", hair_pixels,
                " hair depth pixels; ", seconds, " s");
}

namespace {

// One sensor prepared for walking.
struct PreparedView {
  const Sensor* sensor;
  Rigid3 depth_from_world;
  std::vector<Eigen::Vector3f> rays;  // z = 1 ray per depth pixel
  cv::Mat hair_z;                     // CV_32F metres, filtered; 0 = not a hair depth pixel
  std::vector<int> hair_pixels;       // y * width + x
};

// A depth point seen through the color camera: where it lands and how far.
struct ColorHit {
  int cx = -1, cy = -1;  // rounded color pixel; -1: outside the color image
  float z = 0;           // color-camera depth, metres
};

// The color-space z-buffer of libfreenect2's registration filter: every
// mapped point lowers the minimum depth over a window of +-2 x +-1 color
// pixels around its pixel (one depth pixel covers about three color pixels
// at 0.8 m, so the window closes the gaps between neighbouring points).
cv::Mat ColorZBuffer(const std::vector<ColorHit>& hits, int width, int height) {
  cv::Mat zmin(height, width, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  for (const ColorHit& h : hits) {
    if (h.cx < 0) continue;
    for (int y = std::max(0, h.cy - 1); y <= std::min(height - 1, h.cy + 1); ++y) {
      float* row = zmin.ptr<float>(y);
      for (int x = std::max(0, h.cx - 2); x <= std::min(width - 1, h.cx + 2); ++x)
        row[x] = std::min(row[x], h.z);
    }
  }
  return zmin;
}

PreparedView Prepare(const NullModelView& view, int median_px, double occlusion_tolerance_m) {
  const Sensor& s = view.sensor;
  const CameraModel& dc = s.depth_camera;
  HAIRLAB_CHECK(view.depth_mm.type() == CV_16UC1 && view.depth_mm.cols == dc.width &&
                    view.depth_mm.rows == dc.height,
                "null model: sensor ", s.name, ": depth must be ", dc.width, "x", dc.height,
                " uint16");
  HAIRLAB_CHECK(view.hair_mask.type() == CV_8UC1 && view.hair_mask.cols == s.color_camera.width &&
                    view.hair_mask.rows == s.color_camera.height,
                "null model: sensor ", s.name, ": hair mask must be ", s.color_camera.width, "x",
                s.color_camera.height, " 8-bit");
  PreparedView p;
  p.sensor = &s;
  p.depth_from_world = s.world_from_depth.Inverse();
  p.rays = dc.PixelRays();
  const int w = dc.width, h = dc.height;
  // Corrected depth per pixel and where each point lands in the color image.
  cv::Mat z(h, w, CV_32F, cv::Scalar(0));
  std::vector<ColorHit> hits(static_cast<size_t>(w) * h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const uint16_t raw = view.depth_mm.at<uint16_t>(y, x);
      if (raw == 0) continue;
      const double zm = (raw + s.depth_offset_mm) * 1e-3;
      if (!(zm > 0)) continue;
      z.at<float>(y, x) = static_cast<float>(zm);
      const Eigen::Vector3d pd = p.rays[y * w + x].cast<double>() * zm;
      const Eigen::Vector3d pc = s.color_from_depth * pd;
      if (pc.z() <= 0) continue;
      const Eigen::Vector2d c = s.color_camera.Project(pc);
      if (!s.color_camera.Contains(c)) continue;
      ColorHit& hit = hits[static_cast<size_t>(y) * w + x];
      hit.cx = static_cast<int>(std::lround(c.x()));
      hit.cy = static_cast<int>(std::lround(c.y()));
      hit.z = static_cast<float>(pc.z());
    }
  }
  // The hair test: on the true hair mask and not hidden there.
  const cv::Mat zmin = ColorZBuffer(hits, s.color_camera.width, s.color_camera.height);
  cv::Mat hair(h, w, CV_8U, cv::Scalar(0));
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const ColorHit& hit = hits[static_cast<size_t>(y) * w + x];
      if (hit.cx < 0 || view.hair_mask.at<uint8_t>(hit.cy, hit.cx) < 128) continue;
      if (hit.z > zmin.at<float>(hit.cy, hit.cx) + occlusion_tolerance_m) continue;
      hair.at<uint8_t>(y, x) = 1;
    }
  }
  // Median of the valid hair depths in the window.
  p.hair_z = cv::Mat(h, w, CV_32F, cv::Scalar(0));
  const int r = median_px / 2;
  std::vector<float> window;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (!hair.at<uint8_t>(y, x)) continue;
      window.clear();
      for (int yy = std::max(0, y - r); yy <= std::min(h - 1, y + r); ++yy)
        for (int xx = std::max(0, x - r); xx <= std::min(w - 1, x + r); ++xx)
          if (hair.at<uint8_t>(yy, xx)) window.push_back(z.at<float>(yy, xx));
      std::nth_element(window.begin(), window.begin() + window.size() / 2, window.end());
      p.hair_z.at<float>(y, x) = window[window.size() / 2];
      p.hair_pixels.push_back(y * w + x);
    }
  }
  return p;
}

// The point of the filtered hair surface at a continuous depth pixel: false
// when it is off the image or off the hair.
bool SurfaceAt(const PreparedView& v, const Eigen::Vector2d& px, Eigen::Vector3d* world) {
  const CameraModel& dc = v.sensor->depth_camera;
  if (!dc.Contains(px)) return false;
  const int nx = static_cast<int>(std::lround(px.x())), ny = static_cast<int>(std::lround(px.y()));
  if (v.hair_z.at<float>(ny, nx) <= 0) return false;  // left the hair mask
  // Bilinear depth and ray over the valid hair neighbours.
  const int x0 = static_cast<int>(std::floor(px.x())), y0 = static_cast<int>(std::floor(px.y()));
  const double fx = px.x() - x0, fy = px.y() - y0;
  double wsum = 0, zsum = 0;
  Eigen::Vector3d ray = Eigen::Vector3d::Zero();
  double rsum = 0;
  for (int dy = 0; dy <= 1; ++dy) {
    for (int dx = 0; dx <= 1; ++dx) {
      const int x = x0 + dx, y = y0 + dy;
      if (x < 0 || y < 0 || x >= dc.width || y >= dc.height) continue;
      const double wgt = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy);
      ray += wgt * v.rays[y * dc.width + x].cast<double>();
      rsum += wgt;
      const float z = v.hair_z.at<float>(y, x);
      if (z <= 0) continue;
      wsum += wgt;
      zsum += wgt * z;
    }
  }
  if (wsum <= 1e-9 || rsum <= 1e-9) return false;
  *world = v.sensor->world_from_depth * Eigen::Vector3d(ray / rsum * (zsum / wsum));
  return true;
}

// Snaps a world point onto the view's filtered hair surface along its depth ray.
bool Snap(const PreparedView& v, const Eigen::Vector3d& world, Eigen::Vector3d* snapped) {
  const Eigen::Vector3d q = v.depth_from_world * world;
  if (q.z() <= 0) return false;
  return SurfaceAt(v, v.sensor->depth_camera.Project(q), snapped);
}

}  // namespace

HairModel BuildNullModel(const std::vector<NullModelView>& views, std::span<const double> lengths_m,
                         const NullModelOptions& options, NullModelSummary* summary) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  std::vector<PreparedView> prepared(views.size());
  ParallelFor(0, static_cast<int64_t>(views.size()),
              [&](int64_t i) { prepared[i] = Prepare(views[i], options.depth_median_px,
                                                      options.occlusion_tolerance_mm * 1e-3); });
  // Seed pixels of all views, in view order.
  std::vector<int64_t> first_pixel = {0};
  for (const auto& p : prepared)
    first_pixel.push_back(first_pixel.back() + static_cast<int64_t>(p.hair_pixels.size()));
  const int64_t total_pixels = first_pixel.back();
  HAIRLAB_CHECK(lengths_m.empty() || total_pixels > 0,
                "null model: no depth pixel of any sensor lies on the true hair mask");

  Eigen::Vector3d g(options.gravity[0], options.gravity[1], options.gravity[2]);
  g.normalize();
  const double step = options.step_mm * 1e-3, max_jump = options.max_jump_mm * 1e-3;
  const int64_t n = static_cast<int64_t>(lengths_m.size());
  std::vector<std::vector<Eigen::Vector3f>> walks(n);
  std::vector<double> walked(n, 0.0);
  ParallelFor(
      0, n,
      [&](int64_t i) {
        Rng rng(static_cast<uint64_t>(options.seed), {static_cast<uint64_t>(i)});
        const double want = lengths_m[i];
        std::vector<Eigen::Vector3f> walk;
        for (int attempt = 0; attempt < options.attempts; ++attempt) {
          const int64_t pick = static_cast<int64_t>(rng.UniformInt(total_pixels));
          const size_t vi = std::upper_bound(first_pixel.begin(), first_pixel.end(), pick) -
                            first_pixel.begin() - 1;
          const PreparedView& v = prepared[vi];
          const int pixel = v.hair_pixels[pick - first_pixel[vi]];
          const int width = v.sensor->depth_camera.width;
          // Anywhere in the pixel's footprint, not only at its centre (a
          // Kinect depth pixel is ~3 mm wide at 1 m: centres alone would lay
          // the baseline on a grid).
          const Eigen::Vector2d px(pixel % width + rng.Uniform(-0.5, 0.5),
                                   pixel / width + rng.Uniform(-0.5, 0.5));
          Eigen::Vector3d p;
          if (!SurfaceAt(v, px, &p)) continue;
          walk.clear();
          walk.push_back(p.cast<float>());
          double length = 0;
          const int64_t max_steps = static_cast<int64_t>(4 * want / step) + 16;
          for (int64_t k = 0; k < max_steps && length < want; ++k) {
            Eigen::Vector3d next;
            if (!Snap(v, p + step * g, &next)) break;
            double d = (next - p).norm();
            if (d > max_jump || d <= 0) break;
            if (length + d > want) {  // end exactly at the asked length
              next = p + (next - p) * ((want - length) / d);
              d = want - length;
            }
            length += d;
            p = next;
            walk.push_back(p.cast<float>());
          }
          if (length > walked[i]) {
            walked[i] = length;
            walks[i] = walk;
          }
          if (length >= want * (1 - 1e-9)) break;
        }
      },
      16);
  HairModel out;
  NullModelSummary s;
  s.strands_asked = n;
  s.hair_pixels = total_pixels;
  for (int64_t i = 0; i < n; ++i) {
    s.length_asked_m += lengths_m[i];
    if (walks[i].size() < 2) continue;
    out.AddStrand(walks[i]);
    s.length_built_m += walked[i];
  }
  s.strands_built = out.NumStrands();
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (summary != nullptr) *summary = s;
  return out;
}

}  // namespace hairlab
