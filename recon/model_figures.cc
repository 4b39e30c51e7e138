#include "recon/model_figures.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/image_io.h"
#include "core/parallel.h"

namespace hairlab {

namespace {

// Orthographic view basis: right, up, toward the viewer.
struct View {
  Eigen::Vector3f right, up, dir;
  View(const Eigen::Vector3f& view_dir, const Eigen::Vector3f& up_hint) {
    dir = view_dir.normalized();
    Eigen::Vector3f u = up_hint - up_hint.dot(dir) * dir;
    if (u.norm() < 1e-6) u = dir.unitOrthogonal();
    up = u.normalized();
    // OpenCV camera axes: x = y x z with y = -up and z = dir.
    right = dir.cross(up).normalized();
  }
};

struct Frame2D {
  float minx = 0, maxx = 1, miny = 0, maxy = 1, scale = 1, ox = 0, oy = 0;
};

template <class Range>
Frame2D FitFrame(const Range& pts, const View& v, int size) {
  Frame2D f;
  f.minx = f.miny = std::numeric_limits<float>::max();
  f.maxx = f.maxy = -std::numeric_limits<float>::max();
  for (const Eigen::Vector3f& p : pts) {
    const float x = p.dot(v.right), y = p.dot(v.up);
    f.minx = std::min(f.minx, x), f.maxx = std::max(f.maxx, x);
    f.miny = std::min(f.miny, y), f.maxy = std::max(f.maxy, y);
  }
  if (f.minx > f.maxx) f.minx = f.miny = 0, f.maxx = f.maxy = 1;
  const float span = std::max({f.maxx - f.minx, f.maxy - f.miny, 1e-6f});
  f.scale = 0.92f * size / span;
  f.ox = 0.5f * size - 0.5f * (f.minx + f.maxx) * f.scale;
  f.oy = 0.5f * size + 0.5f * (f.miny + f.maxy) * f.scale;
  return f;
}

cv::Point2f ToPixel(const Eigen::Vector3f& p, const View& v, const Frame2D& f) {
  return {p.dot(v.right) * f.scale + f.ox, -p.dot(v.up) * f.scale + f.oy};
}

cv::Mat Label(cv::Mat img, const std::string& text) {
  cv::putText(img, text, {12, 30}, cv::FONT_HERSHEY_SIMPLEX, 0.8, cv::Scalar(255, 255, 255), 2);
  return img;
}

cv::Mat HConcat(const std::vector<cv::Mat>& panels) {
  cv::Mat out;
  cv::hconcat(panels, out);
  return out;
}

}  // namespace

cv::Mat RenderPoints(const std::vector<Eigen::Vector3f>& points,
                     const std::vector<Eigen::Vector3f>& colors, const Eigen::Vector3f& view_dir,
                     const Eigen::Vector3f& up, int size) {
  const View v(view_dir, up);
  const Frame2D f = FitFrame(points, v, size);
  cv::Mat img(size, size, CV_8UC3, cv::Scalar(30, 30, 30));
  cv::Mat zbuf(size, size, CV_32FC1, cv::Scalar(std::numeric_limits<float>::max()));
  for (size_t i = 0; i < points.size(); ++i) {
    const cv::Point2f q = ToPixel(points[i], v, f);
    const float z = points[i].dot(v.dir);  // larger = farther from the viewer
    const int x0 = static_cast<int>(q.x), y0 = static_cast<int>(q.y);
    for (int dy = 0; dy <= 1; ++dy)
      for (int dx = 0; dx <= 1; ++dx) {
        const int x = x0 + dx, y = y0 + dy;
        if (x < 0 || y < 0 || x >= size || y >= size || z >= zbuf.at<float>(y, x)) continue;
        zbuf.at<float>(y, x) = z;
        const Eigen::Vector3f& c = colors[i];
        img.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uint8_t>(c.z() * 255),
                                            cv::saturate_cast<uint8_t>(c.y() * 255),
                                            cv::saturate_cast<uint8_t>(c.x() * 255));
      }
  }
  return img;
}

cv::Mat RenderStrands(const HairModel& hair, const Eigen::Vector3f& view_dir,
                      const Eigen::Vector3f& up, int size, bool mark_ends) {
  const View v(view_dir, up);
  const Frame2D f = FitFrame(hair.points, v, size);
  cv::Mat img(size, size, CV_8UC3, cv::Scalar(30, 30, 30));
  for (int64_t s = 0; s < hair.NumStrands(); ++s) {
    const auto pts = hair.Strand(s);
    for (size_t k = 1; k < pts.size(); ++k) {
      cv::Scalar col(200, 200, 200);
      if (hair.HasColors() && !mark_ends) {
        const Eigen::Vector3f& c = hair.colors[hair.offsets[s] + k];
        col = cv::Scalar(c.z() * 255, c.y() * 255, c.x() * 255);
      }
      cv::line(img, ToPixel(pts[k - 1], v, f), ToPixel(pts[k], v, f), col, 1, cv::LINE_AA);
    }
    if (mark_ends && !pts.empty()) {
      cv::circle(img, ToPixel(pts.front(), v, f), 2, cv::Scalar(0, 0, 255), cv::FILLED);
      cv::circle(img, ToPixel(pts.back(), v, f), 2, cv::Scalar(255, 0, 0), cv::FILLED);
    }
  }
  return img;
}

namespace {

constexpr int kFigureSize = 640;  // pixels, each panel

Eigen::Vector3f ReferenceDir(const ModelFigureInputs& in) {
  return (in.reference.world_from_depth.rotation * Eigen::Vector3d(0, 0, 1)).cast<float>();
}

// A quarter turn about the rig's up: the side views.
Eigen::AngleAxisf Side(const ModelFigureInputs& in) {
  return Eigen::AngleAxisf(static_cast<float>(M_PI / 2), in.up);
}

// Renders the panels side by side (each its own task), then joins them.
cv::Mat Panels(const std::vector<std::function<cv::Mat()>>& panels) {
  std::vector<cv::Mat> images(panels.size());
  ParallelFor(0, static_cast<int64_t>(panels.size()), [&](int64_t i) { images[i] = panels[i](); });
  return HConcat(images);
}

}  // namespace

void WriteFigure6(const std::filesystem::path& dir, const ModelFigureInputs& in) {
  std::filesystem::create_directories(dir);
  const std::vector<SensorCloud>& clouds = *in.clouds;
  const Eigen::Vector3f& up = in.up;
  const Eigen::Vector3f ref_dir = ReferenceDir(in);
  // Each cloud in its own tint (alignment), then textured.
  const std::vector<Eigen::Vector3f> tints{{1, 0.3f, 0.3f}, {0.3f, 1, 0.3f}, {0.3f, 0.5f, 1},
                                           {1, 1, 0.3f}, {1, 0.3f, 1}, {0.3f, 1, 1}};
  std::vector<Eigen::Vector3f> pts, tint, tex;
  for (size_t i = 0; i < clouds.size(); ++i)
    for (size_t k = 0; k < clouds[i].points.size(); k += 2) {
      pts.push_back(clouds[i].points[k]);
      tint.push_back(tints[i % tints.size()]);
      tex.push_back(clouds[i].colors[k]);
    }
  const Eigen::AngleAxisf side = Side(in);
  WritePng(dir / "fig6_aligned_clouds.png",
           Panels({[&] {
                     return Label(RenderPoints(pts, tint, ref_dir, up, kFigureSize),
                                  "aligned (per sensor)");
                   },
                   [&] { return Label(RenderPoints(pts, tex, ref_dir, up, kFigureSize), "textured"); },
                   [&] {
                     return Label(RenderPoints(pts, tex, side * ref_dir, up, kFigureSize),
                                  "textured, side");
                   }}));
}

void WriteFigure9(const std::filesystem::path& dir, const ModelFigureInputs& in) {
  std::filesystem::create_directories(dir);
  const Eigen::Vector3f ref_dir = ReferenceDir(in);
  WritePng(dir / "fig9_guides_connection.png",
           Panels({[&] {
                     return Label(RenderStrands(*in.guides_before, ref_dir, in.up, kFigureSize, true),
                                  "before connection");
                   },
                   [&] {
                     return Label(RenderStrands(*in.guides, ref_dir, in.up, kFigureSize, true),
                                  "after connection");
                   }}));
}

void WriteFigure10(const std::filesystem::path& dir, const ModelFigureInputs& in) {
  std::filesystem::create_directories(dir);
  const Eigen::Vector3f ref_dir = ReferenceDir(in);
  const Eigen::AngleAxisf side = Side(in);
  const HairModel& full = *in.strands;
  auto view = [&](const Eigen::Vector3f& d, const char* label) {
    return [&, d, label] { return Label(RenderStrands(full, d, in.up, kFigureSize, false), label); };
  };
  WritePng(dir / "fig10_model.png", Panels({view(ref_dir, "model"), view(side * ref_dir, "side"),
                                            view(side.inverse() * ref_dir, "other side")}));
}

void WriteModelFigures(const std::filesystem::path& dir, const ModelFigureInputs& in) {
  ParallelTasks({[&] { WriteFigure6(dir, in); }, [&] { WriteFigure9(dir, in); },
                 [&] { WriteFigure10(dir, in); }});
}

}  // namespace hairlab
