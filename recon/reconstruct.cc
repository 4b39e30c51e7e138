#include "recon/reconstruct.h"

#include <atomic>
#include <chrono>
#include <exception>
#include <functional>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "core/capture.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/hair_io.h"
#include "core/image_io.h"
#include "core/json_io.h"
#include "core/log.h"
#include "core/parallel.h"

namespace hairlab {

namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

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

Json StagesJson(const std::vector<StageSummary>& stages) {
  Json j = Json::object();
  for (const StageSummary& s : stages) j[s.name] = s.ToJson();
  return j;
}

}  // namespace

std::string ReconstructSummary::BriefReport() const {
  std::string s;
  for (const auto& l : lines) s += l + "\n";
  return s;
}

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

ReconstructSummary Reconstruct(const std::filesystem::path& capture_dir,
                               const std::filesystem::path& out_dir,
                               const ReconstructOptions& options, const ReconstructRun& run) {
  HAIRLAB_CHECK(run.until == "2d" || run.until == "3d", "--until must be 2d or 3d, got '",
                run.until, "'");
  CheckOptions(options);
  const auto t_start = Clock::now();
  ReconstructSummary result;
  double compute = 0, read_s = 0, write_s = 0, figure_s = 0;

  // ---- read ----
  auto t = Clock::now();
  const CaptureInfo info = ReadCaptureInfo(capture_dir);
  std::vector<Sensor> sensors = info.sensors;
  if (!run.rig.empty()) {
    const RigPoses rig = ReadRigPoses(run.rig);
    ApplyRigPoses(rig, &sensors, run.rig.string());
  }
  const int ns = static_cast<int>(sensors.size());
  HAIRLAB_CHECK(ns > 0, capture_dir.string(), ": the capture has no sensors");
  std::vector<SensorFrames> frames(ns);
  ParallelFor(0, ns, [&](int64_t i) { frames[i] = ReadSensorFrames(capture_dir, sensors[i]); });
  read_s += Since(t);
  result.capture_id = info.capture_id;

  // ---- 2D, per sensor ----
  std::vector<View2D> views(ns);
  t = Clock::now();
  ParallelFor(0, ns, [&](int64_t i) { views[i] = RunPipeline2D(sensors[i], frames[i], options.stages2d); });
  const double seconds_2d = Since(t);
  compute += seconds_2d;
  Json sensors_json = Json::object();
  for (int i = 0; i < ns; ++i) {
    sensors_json[sensors[i].name] = StagesJson(views[i].stages);
    for (const StageSummary& s : views[i].stages)
      result.lines.push_back(StrCat(sensors[i].name, " ", s.BriefReport()));
  }
  result.lines.push_back(StrCat("2d (all sensors, wall): ", seconds_2d, " s"));

  Json stages = Json::object();
  Json counts = Json::object();
  HairModel guides_before, guides, full;
  std::vector<SensorCloud> clouds;
  Eigen::Vector3f up(0, 1, 0);
  if (run.until == "3d") {
    // ---- point clouds + mapping ----
    std::vector<PointCloudSummary> cs(ns);
    clouds.resize(ns);
    t = Clock::now();
    ParallelFor(0, ns, [&](int64_t i) {
      clouds[i] = BuildSensorCloud(sensors[i], frames[i], options.cloud, &cs[i]);
    });
    StageSummary cloud_stage{"cloud"};
    cloud_stage.seconds = Since(t);
    for (int i = 0; i < ns; ++i) cloud_stage.Count(StrCat(sensors[i].name, ".points"), cs[i].points);
    stages["cloud"] = cloud_stage.ToJson();
    result.lines.push_back(cloud_stage.BriefReport());
    compute += cloud_stage.seconds;

    // ---- ICP ----
    std::vector<cv::Mat> hair_masks(ns);  // the 2D masks mark hair points for ICP
    for (int i = 0; i < ns; ++i) hair_masks[i] = views[i].mask;
    const AlignmentSummary align =
        AlignSensors(info.reference_sensor, &sensors, &clouds, options.icp, hair_masks);
    stages["icp"] = align.stage.ToJson();
    result.lines.push_back(align.stage.BriefReport());
    compute += align.stage.seconds;

    // ---- lift ----
    up = EstimateUp(sensors);
    std::vector<LiftSummary> ls(ns);
    std::vector<Strands3D> lifted(ns);
    t = Clock::now();
    std::vector<StageSummary> stream_sums(ns);
    ParallelFor(0, ns, [&](int64_t i) {
      // The traced strands plus orientation-field streamlines between them.
      Strands2D to_lift = views[i].strands;
      const StreamlineOptions& so = options.lift.streamlines;
      if (options.lift.enabled && so.enabled) {
        std::vector<std::vector<Eigen::Vector2f>> traced;
        for (const Strand2D& s : to_lift.strands) traced.push_back(s.polyline);
        double cut_px = 0;
        const std::vector<std::vector<Eigen::Vector2f>> kept =
            SplitAtFieldDisagreement(traced, views[i].orientation, so.max_field_deviation_deg,
                                     so.field_tangent_px, so.min_piece_px, &cut_px);
        to_lift.strands.clear();
        for (const auto& line : kept) {
          Strand2D s;
          s.id = static_cast<int>(to_lift.strands.size());
          s.polyline = line;
          to_lift.strands.push_back(std::move(s));
        }
        stream_sums[i].Count("cut_px", cut_px);
        for (auto& line : TraceStreamlines(views[i].orientation, views[i].confidence, views[i].mask,
                                           kept, so, &stream_sums[i])) {
          Strand2D s;
          s.id = static_cast<int>(to_lift.strands.size());
          s.polyline = std::move(line);
          to_lift.strands.push_back(std::move(s));
        }
      }
      lifted[i] = LiftStrands(sensors[i], static_cast<int>(i), clouds[i], to_lift, up,
                              options.lift, &ls[i], views[i].mask);
    });
    StageSummary lift_stage{"lift"};
    lift_stage.enabled = options.lift.enabled;
    lift_stage.seconds = Since(t);
    Strands3D all;
    int64_t in = 0, outliers = 0, holes = 0, splits = 0, off_hair = 0;
    for (int i = 0; i < ns; ++i) {
      in += ls[i].strands_in, outliers += ls[i].outliers, holes += ls[i].holes_filled,
          splits += ls[i].splits, off_hair += ls[i].off_hair_pixels;
      for (auto& s : lifted[i]) all.push_back(std::move(s));
    }
    lift_stage.Count("strands_in", in);
    lift_stage.Count("strands_out", static_cast<double>(all.size()));
    lift_stage.Count("holes_filled", holes);
    lift_stage.Count("outliers", outliers);
    lift_stage.Count("splits", splits);
    int64_t mixed = 0;
    for (int i = 0; i < ns; ++i) {
      mixed += ls[i].mixed_depth;
      lift_stage.Count(StrCat(sensors[i].name, ".fit_threshold_mm"), ls[i].fit_threshold_m * 1e3);
    }
    lift_stage.Count("mixed_depth", mixed);
    int64_t robust = 0;
    for (int i = 0; i < ns; ++i) robust += ls[i].robust_outliers;
    lift_stage.Count("robust_outliers", robust);
    int64_t bright = 0;
    for (int i = 0; i < ns; ++i) {
      bright += ls[i].bright;
      lift_stage.Count(StrCat(sensors[i].name, ".ir_threshold"), ls[i].ir_threshold);
    }
    lift_stage.Count("bright", bright);
    lift_stage.Count("off_hair_pixels", off_hair);
    double stream_lines = 0, stream_px = 0, cut_total = 0;
    for (const StageSummary& ss : stream_sums)
      for (const auto& [k, v] : ss.counts) {
        if (k == "lines") stream_lines += v;
        if (k == "length_px") stream_px += v;
        if (k == "cut_px") cut_total += v;
      }
    lift_stage.Count("streamlines", stream_lines);
    lift_stage.Count("streamline_length_px", stream_px);
    lift_stage.Count("field_cut_px", cut_total);
    stages["lift"] = lift_stage.ToJson();
    result.lines.push_back(lift_stage.BriefReport());
    compute += lift_stage.seconds;

    // ---- merge views ----
    MergeSummary ms;
    const Strands3D merged = MergeViews(all, options.merge, &ms);
    stages["merge"] = ms.stage.ToJson();
    result.lines.push_back(ms.stage.BriefReport());
    compute += ms.stage.seconds;
    guides_before = ToHairModel(merged);

    // ---- 3D connection ----
    Connect3DSummary c3;
    Strands3D connected = Connect3D(merged, options.connect3d, &c3);
    stages["connect3d"] = c3.stage.ToJson();
    result.lines.push_back(c3.stage.BriefReport());
    compute += c3.stage.seconds;

    // ---- children (and colors) ----
    t = Clock::now();
    std::vector<Eigen::Vector3f> vol_pts, vol_cols;
    std::vector<uint8_t> vol_seen;
    for (const SensorCloud& c : clouds) {
      vol_pts.insert(vol_pts.end(), c.points.begin(), c.points.end());
      vol_cols.insert(vol_cols.end(), c.colors.begin(), c.colors.end());
      vol_seen.insert(vol_seen.end(), c.seen_by_color.begin(), c.seen_by_color.end());
    }
    const HairVolume volume(vol_pts, vol_cols, vol_seen, options.children.voxel_m,
                            options.children.volume_tolerance_m);
    const double volume_s = Since(t);
    ChildSummary chs;
    full = GrowChildren(connected, volume, options.children, &chs);
    chs.stage.seconds += volume_s;
    stages["children"] = chs.stage.ToJson();
    result.lines.push_back(chs.stage.BriefReport());
    compute += chs.stage.seconds;
    // The guides are the first strands of the full model (colored).
    for (int64_t s = 0; s < static_cast<int64_t>(connected.size()); ++s) {
      if (connected[s].points.size() < 2) continue;
      const int64_t g = guides.NumStrands();
      guides.AddStrand(full.Strand(g), {},
                       std::span<const Eigen::Vector3f>(full.colors.data() + full.offsets[g],
                                                        full.StrandSize(g)));
    }
    counts["guides_before_connection"] = guides_before.NumStrands();
    counts["guides"] = guides.NumStrands();
    counts["guide_points"] = guides.NumPoints();
    counts["strands"] = full.NumStrands();
    counts["strand_points"] = full.NumPoints();
  }

  // ---- write ----
  // Every file is its own task, run side by side (the files are independent,
  // and the largest, strands.usda, is as long as all the others together);
  // the figures are tasks too. write_seconds is the wall time of them all,
  // figure_seconds the figures' own time within it.
  t = Clock::now();
  StagingDir staging(out_dir);
  const std::filesystem::path dir = staging.path();
  const bool figures = run.figures && !run.metrics_only;
  std::vector<std::function<void()>> writes;
  std::atomic<int64_t> figure_ns{0};
  auto figure = [&](std::function<void()> fn) {
    return [&figure_ns, fn = std::move(fn)] {
      const auto f0 = Clock::now();
      fn();
      figure_ns += std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - f0).count();
    };
  };
  if (run.until == "3d") {
    // Largest first, so that no big file starts last.
    if (!run.metrics_only) {
      for (const std::string ext : {".usda", ".ply", ".hair"})
        writes.push_back([&, ext] { WriteHair(dir / ("strands" + ext), full); });
    }
    for (const std::string ext : {".hair", ".usda", ".ply"}) {
      if (run.metrics_only && ext != ".hair") continue;  // evaluate reads guides.hair
      writes.push_back([&, ext] { WriteHair(dir / ("guides" + ext), guides); });
    }
    if (!run.metrics_only) {
      std::filesystem::create_directories(dir / "clouds");
      for (int i = 0; i < ns; ++i)
        writes.push_back([&, i] {
          WriteCloudPly(dir / "clouds" / (sensors[i].name + ".ply"), clouds[i].points,
                        clouds[i].normals, clouds[i].colors);
        });
    }
  }
  // WriteView2D's figures are counted as writing.
  for (int i = 0; i < ns; ++i)
    writes.push_back([&, i] {
      WriteView2D(views[i], frames[i], dir / sensors[i].name, figures, run.metrics_only);
    });
  writes.push_back([&] {
    RigPoses rig;
    rig.reference_sensor = info.reference_sensor;
    for (const Sensor& s : sensors) {
      SensorPose p;
      p.world_from_depth = s.world_from_depth;
      p.depth_offset_mm = s.depth_offset_mm;
      rig.sensors[s.name] = p;
    }
    Json rig_report = Json::object();
    rig_report["source"] = run.until == "3d" && options.icp.enabled ? "icp" : "calibration";
    WriteRigPoses(dir / "rig.json", rig, rig_report);
    WriteJsonFile(dir / "config.json", OptionsToJson(options));
  });

  if (figures && run.until == "3d") {
    std::filesystem::create_directories(dir / "figures");
    const int ref = std::max(0, info.SensorIndex(info.reference_sensor));
    const Eigen::Vector3f ref_dir =
        (sensors[ref].world_from_depth.rotation * Eigen::Vector3d(0, 0, 1)).cast<float>();
    const int size = 640;
    const Eigen::AngleAxisf side(static_cast<float>(M_PI / 2), up);
    // Figure 10 first: three renders of the whole model, the longest figure.
    writes.insert(writes.begin() + 1, figure([&, ref_dir, side] {
      WritePng(dir / "figures" / "fig10_model.png",
               HConcat({Label(RenderStrands(full, ref_dir, up, size, false), "model"),
                        Label(RenderStrands(full, side * ref_dir, up, size, false), "side"),
                        Label(RenderStrands(full, side.inverse() * ref_dir, up, size, false),
                              "other side")}));
    }));
    writes.push_back(figure([&, ref_dir, side] {
      // Figure 6: each cloud in its own tint (alignment), then textured.
      const std::vector<Eigen::Vector3f> tints{{1, 0.3f, 0.3f}, {0.3f, 1, 0.3f}, {0.3f, 0.5f, 1},
                                               {1, 1, 0.3f},    {1, 0.3f, 1},    {0.3f, 1, 1}};
      std::vector<Eigen::Vector3f> pts, tint, tex;
      for (int i = 0; i < ns; ++i)
        for (size_t k = 0; k < clouds[i].points.size(); k += 2) {
          pts.push_back(clouds[i].points[k]);
          tint.push_back(tints[i % tints.size()]);
          tex.push_back(clouds[i].colors[k]);
        }
      WritePng(dir / "figures" / "fig6_aligned_clouds.png",
               HConcat({Label(RenderPoints(pts, tint, ref_dir, up, size), "aligned (per sensor)"),
                        Label(RenderPoints(pts, tex, ref_dir, up, size), "textured"),
                        Label(RenderPoints(pts, tex, side * ref_dir, up, size), "textured, side")}));
    }));
    writes.push_back(figure([&, ref_dir] {
      WritePng(dir / "figures" / "fig9_guides_connection.png",
               HConcat({Label(RenderStrands(guides_before, ref_dir, up, size, true),
                              "before connection"),
                        Label(RenderStrands(guides, ref_dir, up, size, true), "after connection")}));
    }));
  }
  // Exceptions (a full disk, a bad path) are carried out of the workers; the
  // first in task order is rethrown.
  std::vector<std::exception_ptr> errors(writes.size());
  ParallelFor(0, static_cast<int64_t>(writes.size()), [&](int64_t i) {
    try {
      writes[i]();
    } catch (...) {
      errors[i] = std::current_exception();
    }
  });
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
  write_s += Since(t);
  figure_s += 1e-9 * static_cast<double>(figure_ns.load());

  Json summary = Json::object();
  summary["format"] = "hairlab.reconstruction_summary";
  summary["version"] = 1;
  summary["capture_id"] = info.capture_id;
  summary["until"] = run.until;
  summary["reference_sensor"] = info.reference_sensor;
  summary["sensors"] = sensors_json;
  summary["stages"] = stages;
  summary["counts"] = counts;
  summary["compute_seconds"] = compute;
  summary["read_seconds"] = read_s;
  summary["write_seconds"] = write_s;
  summary["figure_seconds"] = figure_s;
  summary["total_seconds"] = Since(t_start);
  WriteJsonFile(dir / "summary.json", summary);
  staging.Commit();
  result.summary = summary;
  result.compute_seconds = compute;
  result.lines.push_back(StrCat("compute ", compute, " s, read ", read_s, " s, write ", write_s,
                                " s, figures ", figure_s, " s"));
  return result;
}

}  // namespace hairlab
