#include "recon/pipeline2d.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/image_io.h"
#include "core/parallel.h"

namespace hairlab {
namespace {

// A stable, distinct colour per id (BGR).
cv::Scalar IdColor(int id) {
  uint32_t h = static_cast<uint32_t>(id) * 2654435761u;
  h ^= h >> 15;
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(h % 180, 200 + (h >> 8) % 56, 220 + (h >> 16) % 36));
  cv::Mat bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
  return {double(c[0]), double(c[1]), double(c[2])};
}

std::vector<cv::Point> ToCv(const std::vector<Eigen::Vector2f>& line) {
  std::vector<cv::Point> out;
  out.reserve(line.size());
  for (const auto& p : line) out.emplace_back(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
  return out;
}

}  // namespace

double Summary2D::Seconds() const {
  return head.seconds + mask.seconds + orientation.seconds + enhance.seconds + trace.seconds + segments.seconds +
         grow2d.seconds + streamlines.seconds;
}

View2D RunPipeline2D(const Inputs2D& inputs, const Options2D& options) {
  CheckOptions(options);
  const Sensor& sensor = inputs.sensor;
  const SensorFrames& frames = inputs.frames;
  HAIRLAB_CHECK(!frames.color.empty(), "pipeline2d: sensor '", sensor.name, "' has no color image");
  View2D view;
  view.sensor = sensor.name;
  Summary2D& sum = view.summary;

  if (inputs.head != nullptr) {
    view.head = *inputs.head;
    if (inputs.head_summary != nullptr) sum.head = *inputs.head_summary;
  } else {
    view.head = LocateHead(sensor, frames, options.head, &sum.head);
  }
  view.mask = ComputeHairMask(sensor, frames, options.mask, &sum.mask,
                              options.head.enabled ? &view.head : nullptr);

  const cv::Mat grey = GreyFloat(frames.color);
  OrientationField field = ComputeOrientationField(grey, view.mask, options.orientation, &sum.orientation);
  view.orientation = field.orientation;
  view.confidence = field.confidence;
  view.response = field.response;

  EnhanceResult enh = EnhanceRidges(
      {.grey = grey, .mask = view.mask, .gabor_orientation = field.orientation}, options.enhance,
      &sum.enhance);
  view.enhanced = enh.binary;

  TraceResult traced = TraceRidges(
      {.ridges = enh.binary, .mask = view.mask, .orientation = field.orientation}, options.trace,
      &sum.trace);
  view.skeleton = traced.skeleton;

  std::vector<Segment2D> segments =
      MakeSegments(traced.polylines, view.mask, options.segments, &sum.segments);

  // The join cues' images; the depth in color pixels only when a cue needs it.
  GrowInputs grow{.mask = view.mask, .candidates = inputs.candidates};
  grow.images.orientation = field.orientation;
  if (inputs.candidates != nullptr) {
    grow.images.color = frames.color;
    grow.images.confidence = field.confidence;
  }
  const bool need_depth = inputs.candidates != nullptr || options.grow2d.max_depth_step_mm > 0;
  const auto t_depth = std::chrono::steady_clock::now();
  if (need_depth && !frames.depth_mm.empty())
    DepthForegroundInColor(sensor, frames.depth_mm, options.mask, &grow.images.depth_m);
  const double depth_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_depth).count();
  std::vector<Strand2D> strands =
      GrowAndConnect(&segments, grow, options.grow2d, options.segments, &sum.grow2d);
  sum.grow2d.seconds += depth_s;
  if (need_depth) sum.grow2d.depth_map_s = depth_s;

  view.strands.sensor = sensor.name;
  view.strands.image_width = frames.color.cols;
  view.strands.image_height = frames.color.rows;
  view.strands.segments = std::move(segments);
  view.strands.strands = std::move(strands);

  view.streamlines = ComputeStreamlines({.orientation = view.orientation,
                                         .confidence = view.confidence,
                                         .mask = view.mask,
                                         .strands = &view.strands},
                                        options.streamlines, &sum.streamlines);
  return view;
}

cv::Mat Figure2Response(const View2D& view) {
  cv::Mat r = view.response.clone();
  std::vector<float> v;
  for (int y = 0; y < r.rows; y += 2)
    for (int x = 0; x < r.cols; x += 2)
      if (r.at<float>(y, x) > 0) v.push_back(r.at<float>(y, x));
  float top = 1e-6f;
  if (!v.empty()) {
    std::nth_element(v.begin(), v.begin() + v.size() * 99 / 100, v.end());
    top = std::max(top, v[v.size() * 99 / 100]);
  }
  cv::Mat out;
  r.convertTo(out, CV_8U, 255.0 / top);
  cv::cvtColor(out, out, cv::COLOR_GRAY2BGR);
  return out;
}

cv::Mat Figure3Enhanced(const View2D& view) {
  cv::Mat out;
  cv::cvtColor(view.enhanced, out, cv::COLOR_GRAY2BGR);
  return out;
}

cv::Mat Figure4Segments(const View2D& view) {
  cv::Mat out(view.skeleton.size(), CV_8UC3, cv::Scalar(0, 0, 0));
  out.setTo(cv::Scalar(90, 90, 90), view.skeleton);
  for (const auto& s : view.strands.segments)
    cv::polylines(out, ToCv(s.polyline), false, IdColor(s.id), 1, cv::LINE_8);
  return out;
}

cv::Mat Figure5Strands(const View2D& view, const cv::Mat& color) {
  cv::Mat out = color.empty() ? cv::Mat(view.mask.size(), CV_8UC3, cv::Scalar(0, 0, 0)) : color * 0.5;
  for (const auto& s : view.strands.strands)
    cv::polylines(out, ToCv(s.polyline), false, IdColor(s.id), 1, cv::LINE_AA);
  for (const auto& s : view.strands.segments) {
    for (int k = 0; k < kControlPointsPerSegment; ++k) {
      const auto& p = s.control_points[k];
      const cv::Scalar c = k == 0 ? cv::Scalar(0, 255, 0) : (k == 9 ? cv::Scalar(0, 0, 255) : cv::Scalar(255, 255, 255));
      out.at<cv::Vec3b>(std::clamp(static_cast<int>(std::lround(p.y())), 0, out.rows - 1),
                        std::clamp(static_cast<int>(std::lround(p.x())), 0, out.cols - 1)) =
          cv::Vec3b(c[0], c[1], c[2]);
    }
  }
  return out;
}

void WriteView2D(const View2D& view, const SensorFrames& frames, const std::filesystem::path& dir,
                 bool figures, bool metrics_only) {
  const auto fig = dir / "figures";
  std::filesystem::create_directories(figures ? fig : dir);
  // Each file is its own task: the figures' PNG encoding is most of the time.
  std::vector<std::function<void()>> files = {
      [&] { WriteExr(dir / "orientation.exr", view.orientation); },
      [&] { WritePng(dir / "mask.png", view.mask); },
      [&] { WriteStrands2D(dir / "strands2d.json", view.strands); }};
  if (!metrics_only) {
    files.push_back([&] { WriteExr(dir / "confidence.exr", view.confidence); });
    files.push_back([&] { WriteStrands2D(dir / "streamlines2d.json", view.streamlines); });
  }
  if (figures) {
    files.push_back([&] { WritePng(fig / "fig5_strands.png", Figure5Strands(view, frames.color)); });
    files.push_back([&] { WritePng(fig / "fig2_gabor_response.png", Figure2Response(view)); });
    files.push_back([&] { WritePng(fig / "fig3_enhanced.png", Figure3Enhanced(view)); });
    files.push_back([&] { WritePng(fig / "fig4_segments.png", Figure4Segments(view)); });
  }
  ParallelTasks(files);
}

}  // namespace hairlab
