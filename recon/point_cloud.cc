#include "recon/point_cloud.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include <Eigen/Eigenvalues>

#include "core/error.h"
#include "core/fs.h"
#include "core/math.h"
#include "core/options.h"
#include "core/parallel.h"

namespace hairlab {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

bool Valid(const cv::Vec3f& p) { return !std::isnan(p[2]); }

Eigen::Vector3f ToEigen(const cv::Vec3f& p) { return {p[0], p[1], p[2]}; }

}  // namespace

void PointCloudOptions::Check() const {
  CheckPositive("min_depth_m", min_depth_m);
  HAIRLAB_CHECK(max_depth_m > min_depth_m, "max_depth_m must exceed min_depth_m, got ",
                max_depth_m, " <= ", min_depth_m);
  CheckRange("min_neighbors", min_neighbors, 0, 8);
  CheckPositive("max_neighbor_jump_m", max_neighbor_jump_m);
  CheckRange("normal_step_px", normal_step_px, 1, 16);
  CheckPositive("max_edge_jump_m", max_edge_jump_m);
  CheckRange("relative_edge_jump", relative_edge_jump, 0.0, 1.0);
  CheckRange("occlusion_tolerance", occlusion_tolerance, 0.0, 1.0);
  CheckRange("stride", stride, 1, 64);
}

void SensorCloud::Transform(const Rigid3& world_from_depth) {
  const Eigen::Matrix3f r = world_from_depth.rotation.cast<float>();
  const Eigen::Vector3f t = world_from_depth.translation.cast<float>();
  const int w = points_depth.cols;
  for (size_t i = 0; i < pixel.size(); ++i) {
    const int y = pixel[i] / w, x = pixel[i] % w;
    points[i] = r * ToEigen(points_depth.at<cv::Vec3f>(y, x)) + t;
    normals[i] = r * ToEigen(normals_depth.at<cv::Vec3f>(y, x));
  }
}

namespace {

// Raw depth + offset -> planar Z -> points through the undistorted rays;
// NaN where there is no depth or it falls outside the clip range.
cv::Mat UnprojectDepth(const Sensor& sensor, const cv::Mat& depth_mm,
                       const PointCloudOptions& options, int64_t* valid) {
  const CameraModel& dc = sensor.depth_camera;
  const int w = dc.width, h = dc.height;
  const std::vector<Eigen::Vector3f> rays = dc.PixelRays();
  cv::Mat raw(h, w, CV_32FC3, cv::Scalar(kNaN, kNaN, kNaN));
  *valid = 0;
  for (int y = 0; y < h; ++y) {
    const uint16_t* d = depth_mm.ptr<uint16_t>(y);
    for (int x = 0; x < w; ++x) {
      if (d[x] == 0) continue;
      const double z = (d[x] + sensor.depth_offset_mm) * 1e-3;
      if (!(z >= options.min_depth_m && z <= options.max_depth_m)) continue;
      const Eigen::Vector3f p = rays[y * w + x] * static_cast<float>(z);
      raw.at<cv::Vec3f>(y, x) = cv::Vec3f(p.x(), p.y(), p.z());
      ++*valid;
    }
  }
  return raw;
}

// Flying-pixel filter: isolated depths and mixed pixels at silhouettes. A
// pixel stays when enough of its 8 neighbours (scaled at the image border,
// where fewer exist) are valid and close in depth.
cv::Mat RemoveFlyingPixels(const cv::Mat& raw, const PointCloudOptions& options,
                           int64_t* removed) {
  cv::Mat kept = raw.clone();
  *removed = 0;
  if (options.min_neighbors == 0) return kept;
  const int w = raw.cols, h = raw.rows;
  const float jump = static_cast<float>(options.max_neighbor_jump_m);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const cv::Vec3f& p = raw.at<cv::Vec3f>(y, x);
      if (!Valid(p)) continue;
      int close = 0, available = 0;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          if ((dx == 0 && dy == 0) || x + dx < 0 || y + dy < 0 || x + dx >= w || y + dy >= h)
            continue;
          ++available;
          const cv::Vec3f& q = raw.at<cv::Vec3f>(y + dy, x + dx);
          if (Valid(q) && std::abs(q[2] - p[2]) <= jump) ++close;
        }
      }
      if (close * 8 < options.min_neighbors * available) {
        kept.at<cv::Vec3f>(y, x) = cv::Vec3f(kNaN, kNaN, kNaN);
        ++*removed;
      }
    }
  }
  return kept;
}

// Normals by central differences on the grid (one-sided where a side is
// missing or across a jump), facing the sensor; NaN where neither side works.
cv::Mat GridNormals(const cv::Mat& points, const PointCloudOptions& options) {
  const int w = points.cols, h = points.rows;
  cv::Mat normals(h, w, CV_32FC3, cv::Scalar(kNaN, kNaN, kNaN));
  const int s = options.normal_step_px;
  const float jump = static_cast<float>(options.max_neighbor_jump_m) * s;
  auto at = [&](int x, int y) -> const cv::Vec3f* {
    if (x < 0 || y < 0 || x >= w || y >= h) return nullptr;
    const cv::Vec3f& q = points.at<cv::Vec3f>(y, x);
    return Valid(q) ? &q : nullptr;
  };
  ParallelForRange(0, h, 8, [&](int64_t y0, int64_t y1) {
    for (int y = static_cast<int>(y0); y < y1; ++y) {
      for (int x = 0; x < w; ++x) {
        const cv::Vec3f* c = at(x, y);
        if (!c) continue;
        auto diff = [&](const cv::Vec3f* a, const cv::Vec3f* b, Eigen::Vector3f* out) {
          const bool ok_a = a && std::abs((*a)[2] - (*c)[2]) <= jump;
          const bool ok_b = b && std::abs((*b)[2] - (*c)[2]) <= jump;
          if (ok_a && ok_b) *out = ToEigen(*a) - ToEigen(*b);
          else if (ok_a) *out = ToEigen(*a) - ToEigen(*c);
          else if (ok_b) *out = ToEigen(*c) - ToEigen(*b);
          else return false;
          return true;
        };
        Eigen::Vector3f dx, dy;
        if (!diff(at(x + s, y), at(x - s, y), &dx) || !diff(at(x, y + s), at(x, y - s), &dy))
          continue;
        Eigen::Vector3f n = dx.cross(dy);
        const float len = n.norm();
        if (!(len > 0)) continue;
        n /= len;
        if (n.dot(ToEigen(*c)) > 0) n = -n;
        normals.at<cv::Vec3f>(y, x) = cv::Vec3f(n.x(), n.y(), n.z());
      }
    }
  });
  return normals;
}

// The IR amplitude times the squared range at every valid point, 0 elsewhere.
cv::Mat IrReflectance(const cv::Mat& points, const cv::Mat& ir) {
  cv::Mat reflectance(points.rows, points.cols, CV_32FC1, cv::Scalar(0));
  for (int y = 0; y < points.rows; ++y)
    for (int x = 0; x < points.cols; ++x) {
      const cv::Vec3f& p = points.at<cv::Vec3f>(y, x);
      if (Valid(p))
        reflectance.at<float>(y, x) = ir.at<uint16_t>(y, x) * (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    }
  return reflectance;
}

// Every valid depth pixel projected into the color camera: (color x, color y,
// color-frame z), NaN where invalid or behind the color camera.
std::vector<Eigen::Vector3f> ProjectToColor(const Sensor& sensor, const cv::Mat& points) {
  std::vector<Eigen::Vector3f> proj(points.total(), Eigen::Vector3f(kNaN, kNaN, kNaN));
  for (int y = 0; y < points.rows; ++y) {
    for (int x = 0; x < points.cols; ++x) {
      const cv::Vec3f& p = points.at<cv::Vec3f>(y, x);
      if (!Valid(p)) continue;
      const Eigen::Vector3d pc = sensor.color_from_depth * Eigen::Vector3d(ToEigen(p).cast<double>());
      if (pc.z() <= 1e-3) continue;
      const Eigen::Vector2d px = sensor.color_camera.Project(pc);
      proj[y * points.cols + x] = Eigen::Vector3f(px.x(), px.y(), pc.z());
    }
  }
  return proj;
}

// The mapping: the depth grid (`proj`, w x h) rasterised as a triangle mesh into
// a color-size z-buffer, nearest surface wins; triangles across a depth jump
// are not drawn. 0 where no triangle covers the pixel.
cv::Mat RasterizeColorDepth(const std::vector<Eigen::Vector3f>& proj, int w, int h,
                            const CameraModel& cc, const PointCloudOptions& options) {
  cv::Mat zbuf(cc.height, cc.width, CV_32FC1, cv::Scalar(0));
  auto raster = [&](const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c) {
    const float zmin = std::min({a.z(), b.z(), c.z()}), zmax = std::max({a.z(), b.z(), c.z()});
    if (zmax - zmin > options.max_edge_jump_m + options.relative_edge_jump * zmin) return;
    const int x0 = std::max(0, static_cast<int>(std::ceil(std::min({a.x(), b.x(), c.x()}))));
    const int x1 = std::min(cc.width - 1, static_cast<int>(std::floor(std::max({a.x(), b.x(), c.x()}))));
    const int y0 = std::max(0, static_cast<int>(std::ceil(std::min({a.y(), b.y(), c.y()}))));
    const int y1 = std::min(cc.height - 1, static_cast<int>(std::floor(std::max({a.y(), b.y(), c.y()}))));
    if (x0 > x1 || y0 > y1 || x1 - x0 > 64 || y1 - y0 > 64) return;
    const float area = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
    if (std::abs(area) < 1e-9f) return;
    const float inv_area = 1.0f / area;
    const float ia = 1.0f / a.z(), ib = 1.0f / b.z(), ic = 1.0f / c.z();
    for (int py = y0; py <= y1; ++py) {
      float* row = zbuf.ptr<float>(py);
      for (int px = x0; px <= x1; ++px) {
        const float w0 = ((b.x() - px) * (c.y() - py) - (b.y() - py) * (c.x() - px)) * inv_area;
        const float w1 = ((c.x() - px) * (a.y() - py) - (c.y() - py) * (a.x() - px)) * inv_area;
        const float w2 = 1.0f - w0 - w1;
        if (w0 < -1e-5f || w1 < -1e-5f || w2 < -1e-5f) continue;
        // Perspective-correct: 1/z is affine in the image.
        const float z = 1.0f / (w0 * ia + w1 * ib + w2 * ic);
        if (row[px] == 0 || z < row[px]) row[px] = z;
      }
    }
  };
  for (int y = 0; y + 1 < h; ++y) {
    for (int x = 0; x + 1 < w; ++x) {
      const Eigen::Vector3f& p00 = proj[y * w + x];
      const Eigen::Vector3f& p10 = proj[y * w + x + 1];
      const Eigen::Vector3f& p01 = proj[(y + 1) * w + x];
      const Eigen::Vector3f& p11 = proj[(y + 1) * w + x + 1];
      const bool v00 = !std::isnan(p00.z()), v10 = !std::isnan(p10.z()),
                 v01 = !std::isnan(p01.z()), v11 = !std::isnan(p11.z());
      if (v00 && v10 && v01) raster(p00, p10, p01);
      if (v10 && v11 && v01) raster(p10, p11, p01);
      // Cover the other diagonal where one corner of the first split is missing.
      if (!v01 && v00 && v10 && v11) raster(p00, p10, p11);
      if (!v10 && v00 && v01 && v11) raster(p00, p11, p01);
    }
  }
  return zbuf;
}

// The pixels of the world-frame list: every `stride`-th point with a normal.
std::vector<int> ListedPixels(const cv::Mat& points, const cv::Mat& normals, int stride) {
  std::vector<int> pixel;
  int64_t count = 0;
  for (int y = 0; y < points.rows; ++y) {
    for (int x = 0; x < points.cols; ++x) {
      if (!Valid(points.at<cv::Vec3f>(y, x)) || std::isnan(normals.at<cv::Vec3f>(y, x)[2]))
        continue;
      if (count++ % stride != 0) continue;
      pixel.push_back(y * points.cols + x);
    }
  }
  return pixel;
}

// libfreenect2-style occlusion test over a 5x3 window of the z-buffer: the
// listed points the color camera sees take their color from `color` (when
// given) and are marked in seen_by_color. Returns how many are seen.
int64_t ColorTheSeenPoints(const std::vector<Eigen::Vector3f>& proj, const cv::Mat& color,
                           const PointCloudOptions& options, SensorCloud* cloud) {
  const cv::Mat& zbuf = cloud->color_depth;
  int64_t seen = 0;
  for (size_t i = 0; i < cloud->pixel.size(); ++i) {
    const Eigen::Vector3f& pr = proj[cloud->pixel[i]];
    if (std::isnan(pr.z())) continue;
    const int px = static_cast<int>(std::lround(pr.x())), py = static_cast<int>(std::lround(pr.y()));
    if (px < 0 || py < 0 || px >= zbuf.cols || py >= zbuf.rows) continue;
    float zref = std::numeric_limits<float>::infinity();
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -2; dx <= 2; ++dx) {
        const int qx = px + dx, qy = py + dy;
        if (qx < 0 || qy < 0 || qx >= zbuf.cols || qy >= zbuf.rows) continue;
        const float z = zbuf.at<float>(qy, qx);
        if (z > 0) zref = std::min(zref, z);
      }
    if (!(pr.z() <= zref * (1.0 + options.occlusion_tolerance)) && std::isfinite(zref)) continue;
    cloud->seen_by_color[i] = 1;
    ++seen;
    if (!color.empty()) {
      const cv::Vec3b bgr = color.at<cv::Vec3b>(py, px);
      cloud->colors[i] = Eigen::Vector3f(bgr[2], bgr[1], bgr[0]) / 255.0f;
    }
  }
  return seen;
}

}  // namespace

SensorCloud BuildSensorCloud(const Sensor& sensor, const SensorFrames& frames,
                             const PointCloudOptions& options, PointCloudSummary* summary) {
  PointCloudSummary local;
  PointCloudSummary& sum = summary ? *summary : local;
  StageTimer timer(&sum);
  const CameraModel& dc = sensor.depth_camera;
  const CameraModel& cc = sensor.color_camera;
  HAIRLAB_CHECK(frames.depth_mm.type() == CV_16UC1 && frames.depth_mm.cols == dc.width &&
                    frames.depth_mm.rows == dc.height,
                "sensor '", sensor.name, "': depth must be CV_16UC1 ", dc.width, "x", dc.height);
  if (!frames.color.empty())
    HAIRLAB_CHECK(frames.color.type() == CV_8UC3 && frames.color.cols == cc.width &&
                      frames.color.rows == cc.height,
                  "sensor '", sensor.name, "': color must be CV_8UC3 ", cc.width, "x", cc.height);
  if (!frames.ir.empty())
    HAIRLAB_CHECK(frames.ir.type() == CV_16UC1 && frames.ir.size() == frames.depth_mm.size(),
                  "sensor '", sensor.name, "': ir must be CV_16UC1 ", dc.width, "x", dc.height);

  SensorCloud cloud;
  cloud.sensor = sensor.name;
  const cv::Mat raw = UnprojectDepth(sensor, frames.depth_mm, options, &sum.valid_pixels);
  cloud.points_depth = RemoveFlyingPixels(raw, options, &sum.flying_removed);
  cloud.normals_depth = GridNormals(cloud.points_depth, options);
  if (!frames.ir.empty()) cloud.ir_reflectance = IrReflectance(cloud.points_depth, frames.ir);

  const std::vector<Eigen::Vector3f> proj = ProjectToColor(sensor, cloud.points_depth);
  cloud.color_depth = RasterizeColorDepth(proj, dc.width, dc.height, cc, options);
  sum.color_pixels_mapped = cv::countNonZero(cloud.color_depth > 0);

  cloud.pixel = ListedPixels(cloud.points_depth, cloud.normals_depth, options.stride);
  const size_t n = cloud.pixel.size();
  cloud.points.resize(n);
  cloud.normals.resize(n);
  cloud.colors.assign(n, Eigen::Vector3f(0.5f, 0.5f, 0.5f));
  cloud.seen_by_color.assign(n, 0);
  cloud.Transform(sensor.world_from_depth);
  sum.points = static_cast<int64_t>(n);
  sum.seen_by_color = ColorTheSeenPoints(proj, frames.color, options, &cloud);
  return cloud;
}

float SampleColorDepth(const cv::Mat& color_depth, const Eigen::Vector2d& pixel) {
  const int x0 = static_cast<int>(std::floor(pixel.x())), y0 = static_cast<int>(std::floor(pixel.y()));
  const double fx = pixel.x() - x0, fy = pixel.y() - y0;
  double sum = 0, wsum = 0;
  for (int dy = 0; dy <= 1; ++dy)
    for (int dx = 0; dx <= 1; ++dx) {
      const int x = x0 + dx, y = y0 + dy;
      if (x < 0 || y < 0 || x >= color_depth.cols || y >= color_depth.rows) continue;
      const float z = color_depth.at<float>(y, x);
      if (z <= 0) continue;
      const double wgt = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy) + 1e-6;
      sum += wgt * z;
      wsum += wgt;
    }
  return wsum > 0 ? static_cast<float>(sum / wsum) : 0.0f;
}

bool ColorPixelToWorld(const Sensor& sensor, const SensorCloud& cloud,
                       const Eigen::Vector2d& color_pixel, int search_radius_px,
                       Eigen::Vector3d* world) {
  const cv::Mat& cd = cloud.color_depth;
  float z = SampleColorDepth(cd, color_pixel);
  Eigen::Vector2d at = color_pixel;
  if (z <= 0) {
    const int cx = static_cast<int>(std::lround(color_pixel.x()));
    const int cy = static_cast<int>(std::lround(color_pixel.y()));
    int best = std::numeric_limits<int>::max();
    for (int dy = -search_radius_px; dy <= search_radius_px; ++dy)
      for (int dx = -search_radius_px; dx <= search_radius_px; ++dx) {
        const int x = cx + dx, y = cy + dy;
        if (x < 0 || y < 0 || x >= cd.cols || y >= cd.rows) continue;
        const float zz = cd.at<float>(y, x);
        if (zz > 0 && dx * dx + dy * dy < best) {
          best = dx * dx + dy * dy;
          z = zz;
        }
      }
    if (z <= 0) return false;
  }
  const Eigen::Vector3d pc = sensor.color_camera.Unproject(at, z);
  *world = sensor.world_from_color() * pc;
  return true;
}

void WriteCloudPly(const std::filesystem::path& path, const std::vector<Eigen::Vector3f>& points,
                   const std::vector<Eigen::Vector3f>& normals,
                   const std::vector<Eigen::Vector3f>& colors) {
  HAIRLAB_CHECK(normals.size() == points.size() && colors.size() == points.size(), path.string(),
                ": points, normals and colors must have equal sizes");
  std::string bytes = StrCat("ply\nformat binary_little_endian 1.0\nelement vertex ", points.size(),
                             "\nproperty float x\nproperty float y\nproperty float z\n"
                             "property float nx\nproperty float ny\nproperty float nz\n"
                             "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                             "end_header\n");
  const size_t header = bytes.size();
  bytes.resize(header + points.size() * 27);
  char* out = bytes.data() + header;
  for (size_t i = 0; i < points.size(); ++i) {
    std::memcpy(out, points[i].data(), 12);
    std::memcpy(out + 12, normals[i].data(), 12);
    for (int c = 0; c < 3; ++c)
      out[24 + c] = static_cast<char>(std::clamp(std::lround(colors[i][c] * 255.0f), 0L, 255L));
    out += 27;
  }
  AtomicWriteFile(path, bytes);
}

cv::Mat WindowPlaneFitRms(const cv::Mat& points_depth, int radius) {
  HAIRLAB_CHECK(points_depth.type() == CV_32FC3, "WindowPlaneFitRms: points must be CV_32FC3");
  HAIRLAB_CHECK(radius >= 1, "WindowPlaneFitRms: radius must be >= 1, got ", radius);
  const int w = points_depth.cols, h = points_depth.rows;
  cv::Mat out(h, w, CV_64FC1, cv::Scalar(std::numeric_limits<double>::quiet_NaN()));
  ParallelFor(0, h, [&](int64_t y64) {
    const int y = static_cast<int>(y64);
    for (int x = 0; x < w; ++x) {
      if (!Valid(points_depth.at<cv::Vec3f>(y, x))) continue;
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
      int count = 0;
      for (int dy = -radius; dy <= radius; ++dy)
        for (int dx = -radius; dx <= radius; ++dx) {
          const int qx = x + dx, qy = y + dy;
          if (qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
          const cv::Vec3f& q = points_depth.at<cv::Vec3f>(qy, qx);
          if (!Valid(q)) continue;
          const Eigen::Vector3d e(q[0], q[1], q[2]);
          mean += e;
          outer.noalias() += e * e.transpose();
          ++count;
        }
      if (count < 4) continue;
      mean /= count;
      const Eigen::Matrix3d cov = outer / count - mean * mean.transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
      es.computeDirect(cov, Eigen::EigenvaluesOnly);  // closed form: ~10x the iterative solver
      out.at<double>(y, x) = std::sqrt(std::max(0.0, es.eigenvalues()(0)));
    }
  });
  return out;
}

double MedianFitRms(const cv::Mat& fit_rms, const cv::Mat& where) {
  HAIRLAB_CHECK(fit_rms.type() == CV_64FC1, "MedianFitRms: fit_rms must be CV_64FC1");
  HAIRLAB_CHECK(where.empty() || (where.type() == CV_8UC1 && where.size() == fit_rms.size()),
                "MedianFitRms: the pixel mask must be CV_8UC1 of the fit's size");
  std::vector<double> v;
  for (int y = 0; y < fit_rms.rows; ++y)
    for (int x = 0; x < fit_rms.cols; ++x) {
      const double r = fit_rms.at<double>(y, x);
      if (std::isfinite(r) && (where.empty() || where.at<uint8_t>(y, x))) v.push_back(r);
    }
  return v.empty() ? 0 : MedianHigh(v);
}

}  // namespace hairlab
