#include "sim/simulate.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <memory>
#include <optional>

#include <opencv2/imgproc.hpp>

#include "core/capture.h"
#include "core/error.h"
#include "core/log.h"
#include "core/options.h"
#include "core/progress.h"
#include "core/truth.h"
#include "core/units.h"
#include "sim/color_render.h"
#include "sim/embree_scene.h"
#include "sim/head.h"
#include "sim/tof_depth.h"
#include "sim/truth_render.h"
#include "sim/wig.h"

namespace hairlab {
namespace {

double Since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// CPU time of the whole process (all threads), seconds.
double CpuNow() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

uint64_t Fnv1a(const std::string& s) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

// Fails with a clear message when a file the scene names is missing.
void CheckSceneFile(const std::string& file, const std::filesystem::path& base_dir,
                    const char* option, const std::string& scene_name) {
  if (file.empty()) return;
  std::filesystem::path p(file);
  if (p.is_relative()) p = base_dir / p;
  if (!std::filesystem::exists(p))
    Fail("scene '", scene_name, "': ", option, " '", file, "' (resolved to ", p.lexically_normal().string(),
         ") does not exist; scenes using external data need ../shared/data beside the checkout");
}

// A tile of the preview, fitted into w x h (letterboxed).
cv::Mat FitTile(const cv::Mat& image, int w, int h) {
  cv::Mat tile(h, w, CV_8UC3, cv::Scalar(0, 0, 0));
  const double s = std::min(static_cast<double>(w) / image.cols, static_cast<double>(h) / image.rows);
  cv::Mat resized;
  cv::resize(image, resized, cv::Size(), s, s, s < 1 ? cv::INTER_AREA : cv::INTER_NEAREST);
  resized.copyTo(tile(cv::Rect((w - resized.cols) / 2, (h - resized.rows) / 2, resized.cols, resized.rows)));
  return tile;
}

// preview/<sensor>.png: color | true orientation as hue / depth colour-mapped | IR.
cv::Mat MakePreview(const DepthFrame& depth, const ColorFrame& color) {
  const int tw = 960, th = 540;
  cv::Mat depth8(depth.depth_mm.size(), CV_8UC1);
  for (int y = 0; y < depth8.rows; ++y)
    for (int x = 0; x < depth8.cols; ++x) {
      const uint16_t d = depth.depth_mm.at<uint16_t>(y, x);
      depth8.at<uint8_t>(y, x) = d == 0 ? 0 : static_cast<uint8_t>(std::clamp((d - 400) / 8, 1, 255));
    }
  cv::Mat depth_color;
  cv::applyColorMap(depth8, depth_color, cv::COLORMAP_TURBO);
  for (int y = 0; y < depth8.rows; ++y)
    for (int x = 0; x < depth8.cols; ++x)
      if (depth8.at<uint8_t>(y, x) == 0) depth_color.at<cv::Vec3b>(y, x) = cv::Vec3b(0, 0, 0);
  cv::Mat ir8;
  depth.ir.convertTo(ir8, CV_8UC1, 255.0 / 4000.0);
  cv::Mat ir_color;
  cv::cvtColor(ir8, ir_color, cv::COLOR_GRAY2BGR);
  cv::Mat hsv(color.orientation.size(), CV_8UC3, cv::Scalar(0, 0, 0));
  for (int y = 0; y < hsv.rows; ++y)
    for (int x = 0; x < hsv.cols; ++x) {
      const float a = color.orientation.at<float>(y, x);
      if (std::isfinite(a))
        hsv.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uint8_t>(a / M_PI * 180.0) % 180, 255, 255);
    }
  cv::Mat orient;
  cv::cvtColor(hsv, orient, cv::COLOR_HSV2BGR);
  cv::Mat top, bottom, out;
  cv::hconcat(FitTile(color.color, tw, th), FitTile(orient, tw, th), top);
  cv::hconcat(FitTile(depth_color, tw, th), FitTile(ir_color, tw, th), bottom);
  cv::vconcat(top, bottom, out);
  return out;
}

}  // namespace

std::string SimulateSummary::BriefReport() const {
  return StrCat("simulate: ", captures.size(), " capture(s), ", strands, " strands, ", rays(),
                " rays (depth ", depth_rays, ", color ", color_rays, ", visibility ", visibility_rays,
                ") in ", seconds, " s; ", RaysPerSecond() / 1e6, " M rays/s while rendering; scene ",
                seconds_scene, " s, bvh ", seconds_bvh, " s, depth ", seconds_depth, " s, color ",
                seconds_color, " s, visibility ", seconds_visibility, " s, write ", seconds_write,
                " s; depth valid ", depth_valid_pixels, "/", depth_pixels, "; cpu ", cpu_seconds,
                " s (scene ", cpu_scene, ", bvh ", cpu_bvh, ", depth ", cpu_depth, ", color ",
                cpu_color, ", visibility ", cpu_visibility, ", write ", cpu_write, ")");
}

Json SimulateSummary::ToJson() const {
  Json j;
  j["captures"] = static_cast<int64_t>(captures.size());
  j["strands"] = strands;
  j["strand_points"] = strand_points;
  j["curve_segments"] = curve_segments;
  j["rays"] = rays();
  j["depth_rays"] = depth_rays;
  j["color_rays"] = color_rays;
  j["visibility_rays"] = visibility_rays;
  j["seconds"] = seconds;
  j["rays_per_second"] = RaysPerSecond();
  j["seconds_scene"] = seconds_scene;
  j["seconds_bvh"] = seconds_bvh;
  j["seconds_depth"] = seconds_depth;
  j["seconds_color"] = seconds_color;
  j["seconds_visibility"] = seconds_visibility;
  j["seconds_write"] = seconds_write;
  j["cpu_seconds"] = cpu_seconds;
  j["cpu_scene"] = cpu_scene;
  j["cpu_bvh"] = cpu_bvh;
  j["cpu_depth"] = cpu_depth;
  j["cpu_color"] = cpu_color;
  j["cpu_visibility"] = cpu_visibility;
  j["cpu_write"] = cpu_write;
  j["depth_valid_pixels"] = depth_valid_pixels;
  j["depth_pixels"] = depth_pixels;
  return j;
}

std::string SceneCaptureId(const SceneOptions& options, int board_pose) {
  const std::string text = OptionsToJson(options).dump() + StrCat("#pose", board_pose);
  char buf[40];
  std::snprintf(buf, sizeof(buf), "sim-%016llx", static_cast<unsigned long long>(Fnv1a(text)));
  return buf;
}

SimulateSummary Simulate(const Scene& scene, const std::filesystem::path& out_dir,
                         const SimulateOptions& sim_options) {
  const auto start = std::chrono::steady_clock::now();
  const double cpu_start = CpuNow();
  double c0 = cpu_start;
  const SceneOptions& opt = scene.options;
  CheckOptions(opt);
  SimulateSummary summary;

  // Head and wig.
  auto t0 = std::chrono::steady_clock::now();
  std::optional<Head> head;
  if (opt.head_enabled) {
    CheckSceneFile(opt.head.mesh_file, scene.base_dir, "head.mesh_file", opt.name);
    head = Head::Build(opt.head, scene.base_dir);
  }
  Wig wig;
  if (opt.wig.enabled) {
    HAIRLAB_CHECK(head.has_value(), "scene '", opt.name,
                  "': a wig needs a head (head_enabled is false but wig.enabled is true)");
    CheckSceneFile(opt.wig.strand_file, scene.base_dir, "wig.strand_file", opt.name);
    for (const std::string& f : opt.wig.strand_files)
      CheckSceneFile(f, scene.base_dir, "wig.strand_files", opt.name);
    wig = GenerateWig(opt.wig, *head, opt.seed, scene.base_dir);
  }
  summary.strands = wig.strands.NumStrands();
  summary.strand_points = wig.strands.NumPoints();
  summary.seconds_scene = Since(t0);
  summary.cpu_scene = CpuNow() - c0;
  LogInfo("scene '", opt.name, "': ", summary.strands, " strands, ", summary.strand_points,
          " points (", summary.seconds_scene, " s)");

  const std::vector<SimSensor> rig = BuildRig(opt);
  const int num_poses = opt.board.enabled ? static_cast<int>(opt.board.poses.size()) : 0;
  const int num_captures = std::max(1, num_poses);
  // Several captures (board poses): each sensor's ray tables built once, as
  // the rig is fixed and every capture renders through the same rays (one
  // capture: the renders build them, and memory is not held for nothing).
  std::vector<std::shared_ptr<const CameraRays>> depth_rays(rig.size()), color_rays(rig.size());
  for (size_t i = 0; i < rig.size() && num_captures > 1; ++i) {
    const SimSensor& s = rig[i];
    depth_rays[i] =
        std::make_shared<const CameraRays>(s.truth.depth_camera, s.truth.world_from_depth);
    color_rays[i] =
        std::make_shared<const CameraRays>(s.truth.color_camera, s.truth.world_from_color());
  }
  for (int capture = 0; capture < num_captures; ++capture) {
    const int pose = num_poses > 0 ? capture : -1;
    std::filesystem::path dir = out_dir;
    if (num_poses > 0) {
      char name[16];
      std::snprintf(name, sizeof(name), "%02d", capture);
      dir = out_dir / name;
    }
    t0 = std::chrono::steady_clock::now();
    c0 = CpuNow();
    SceneGeometry geometry =
        MakeSceneGeometry(opt, head ? &head->mesh() : nullptr,
                          opt.wig.enabled ? &wig.strands : nullptr, pose,
                          head ? &head->body_mesh() : nullptr);
    const EmbreeScene embree(std::move(geometry), opt);
    summary.seconds_bvh += Since(t0);
    summary.cpu_bvh += CpuNow() - c0;
    summary.curve_segments = embree.num_curve_segments();

    CaptureWriter writer(dir);
    std::vector<ColorView> color_views;
    std::vector<std::string> names;
    // Per-sensor random streams also depend on the capture (board pose).
    const uint64_t seed = num_poses > 0 ? MixSeed(opt.seed, {300, static_cast<uint64_t>(capture)})
                                        : opt.seed;
    for (size_t i = 0; i < rig.size(); ++i) {
      const Sensor& truth = rig[i].truth;
      DepthView dv;
      dv.camera = truth.depth_camera;
      dv.world_from_depth = truth.world_from_depth;
      dv.true_offset_mm = rig[i].true_offset_mm;
      dv.sensor_index = rig[i].index;  // the full rig's streams (rig.sensor_count)
      dv.rays = depth_rays[i];
      ColorView cv_view;
      cv_view.camera = truth.color_camera;
      cv_view.world_from_color = truth.world_from_color();
      cv_view.sensor_index = rig[i].index;
      cv_view.rays = color_rays[i];
      color_views.push_back(cv_view);
      names.push_back(truth.name);

      c0 = CpuNow();
      std::optional<Progress> pd;
      if (sim_options.progress) pd.emplace(StrCat(truth.name, " depth"), dv.camera.height);
      const DepthFrame depth = RenderDepth(embree, dv, opt.depth, seed, {}, pd ? &*pd : nullptr);
      if (pd) pd->Finish();
      summary.seconds_depth += depth.seconds;
      summary.cpu_depth += CpuNow() - c0;
      summary.depth_rays += depth.rays;
      summary.depth_valid_pixels += depth.valid;
      summary.depth_pixels += depth.pixels;
      LogInfo(truth.name, " ", depth.BriefReport());

      c0 = CpuNow();
      std::optional<Progress> pc;
      if (sim_options.progress) pc.emplace(StrCat(truth.name, " color"), cv_view.camera.height);
      const ColorFrame color = RenderColor(embree, cv_view, opt.color, seed, {}, pc ? &*pc : nullptr);
      if (pc) pc->Finish();
      summary.seconds_color += color.seconds;
      summary.cpu_color += CpuNow() - c0;
      summary.color_rays += color.rays();
      LogInfo(truth.name, " ", color.BriefReport());

      t0 = std::chrono::steady_clock::now();
      c0 = CpuNow();
      SensorFrames frames;
      frames.depth_mm = depth.depth_mm;
      frames.ir = depth.ir;
      frames.color = color.color;
      writer.WriteFrames(truth.name, frames, opt.color.jpeg_quality, opt.color.write_png);
      if (sim_options.write_preview) writer.WritePreview(truth.name, MakePreview(depth, color));
      if (opt.truth.enabled) {
        TruthSensorImages images;
        images.depth_m = depth.truth_depth_m;
        images.hair_mask = color.hair_mask;
        images.orientation = color.orientation;
        images.strand_id = color.strand_id;
        WriteTruthSensor(writer.TruthDir(), truth.name, images);
      }
      summary.seconds_write += Since(t0);
      summary.cpu_write += CpuNow() - c0;
    }

    if (opt.truth.enabled) {
      c0 = CpuNow();
      VisibilitySummary vs;
      const Visibility vis = ComputeVisibility(embree, wig.strands, names, color_views,
                                               opt.truth.visibility_tolerance_m, &vs);
      summary.seconds_visibility += vs.seconds;
      summary.cpu_visibility += CpuNow() - c0;
      summary.visibility_rays += vs.rays;
      LogInfo(vs.BriefReport());
      t0 = std::chrono::steady_clock::now();
      c0 = CpuNow();
      WriteTruthStrands(writer.TruthDir(), wig.strands, wig.wisp_id);  // no copy of the strands
      WriteVisibility(writer.TruthDir() / "visibility.bin", vis);
      RigPoses poses;
      poses.reference_sensor = opt.rig.reference;
      for (const auto& s : rig) {
        SensorPose sp;
        sp.world_from_depth = s.truth.world_from_depth;
        sp.depth_offset_mm = s.truth.depth_offset_mm;
        sp.has_color_from_depth = true;
        sp.color_from_depth = s.truth.color_from_depth;
        poses.sensors[s.truth.name] = sp;
      }
      WriteRigPoses(writer.TruthDir() / "rig.json", poses);
      // The head as rendered, with its body (the clothing) when the scene has
      // one, for viewers (the Blender import, the report's 3D view); the same
      // bytes for the same scene.
      if (head) {
        TriangleMesh shown = head->mesh();
        shown.Append(head->body_mesh());
        WriteObj(writer.TruthDir() / "head.obj", shown);
      }
      if (pose >= 0) {
        // The board's true inner corners (world frame), for rig-calibration tests.
        const Rigid3 world_from_board = BoardPoseTransform(opt.board.poses[pose]);
        Json board = Json::object();
        board["format"] = "hairlab.truth_board";
        board["version"] = 1;
        board["inner_cols"] = opt.board.inner_cols;
        board["inner_rows"] = opt.board.inner_rows;
        board["square_m"] = opt.board.square_m;
        board["world_from_board"] = RigidToJson(world_from_board);
        Json corners = Json::array();
        for (const auto& c : BoardCorners(opt.board)) {
          const Eigen::Vector3d w = world_from_board * c;
          corners.push_back({w.x(), w.y(), w.z()});
        }
        board["corners_world_m"] = corners;
        WriteJsonFile(writer.TruthDir() / "board.json", board);
      }
      summary.seconds_write += Since(t0);
      summary.cpu_write += CpuNow() - c0;
    }

    t0 = std::chrono::steady_clock::now();
    c0 = CpuNow();
    CaptureInfo info;
    info.capture_id = SceneCaptureId(opt, pose);
    info.provenance = "synthetic";
    info.reference_sensor = opt.rig.reference;
    for (const auto& s : rig) info.sensors.push_back(s.written);
    info.source = Json::object();
    info.source["simulator"] = "hairlab simulate";
    info.source["scene"] = opt.name;
    info.source["seed"] = opt.seed;
    if (pose >= 0) info.source["board_pose"] = pose;
    info.source["scene_options"] = OptionsToJson(opt);
    writer.Commit(info);
    summary.seconds_write += Since(t0);
    summary.cpu_write += CpuNow() - c0;
    summary.captures.push_back(dir);
  }
  summary.seconds = Since(start);
  summary.cpu_seconds = CpuNow() - cpu_start;
  return summary;
}

}  // namespace hairlab
