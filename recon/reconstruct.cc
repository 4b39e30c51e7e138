#include "recon/reconstruct.h"

#include <algorithm>
#include <chrono>
#include <exception>
#include <functional>

#include "core/capture.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/hair_io.h"
#include "core/json_io.h"
#include "core/log.h"
#include "core/parallel.h"
#include "recon/model_figures.h"

namespace hairlab {

namespace {

class WallTimer {
 public:
  double Seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

// What the read step gives: the capture's description, its sensors (with
// --rig's poses when given) and their frames.
struct CaptureInput {
  CaptureInfo info;
  std::vector<Sensor> sensors;
  std::vector<SensorFrames> frames;
};

CaptureInput ReadInput(const std::filesystem::path& capture_dir, const ReconstructRun& run) {
  CaptureInput in;
  in.info = ReadCaptureInfo(capture_dir);
  in.sensors = in.info.sensors;
  if (!run.rig.empty()) ApplyRigPoses(ReadRigPoses(run.rig), &in.sensors, run.rig.string());
  const int ns = static_cast<int>(in.sensors.size());
  HAIRLAB_CHECK(ns > 0, capture_dir.string(), ": the capture has no sensors");
  in.frames.resize(ns);
  ParallelFor(0, ns, [&](int64_t i) { in.frames[i] = ReadSensorFrames(capture_dir, in.sensors[i]); });
  return in;
}

// The 3D model and what its figures need.
struct Model3D {
  std::vector<SensorCloud> clouds;
  Eigen::Vector3f up{0, 1, 0};
  HairModel guides_before, guides, strands;
};

// The full model's first strands are the guides (colored); the guides alone.
HairModel GuidesOf(const Strands3D& connected, const HairModel& full) {
  HairModel guides;
  for (int64_t s = 0; s < static_cast<int64_t>(connected.size()); ++s) {
    if (connected[s].points.size() < 2) continue;
    const int64_t g = guides.NumStrands();
    guides.AddStrand(full.Strand(g), {},
                     std::span<const Eigen::Vector3f>(full.colors.data() + full.offsets[g],
                                                      full.StrandSize(g)));
  }
  return guides;
}

// The children's volume: every sensor's cloud points, colours and color visibility.
HairVolume VolumeOf(const std::vector<SensorCloud>& clouds, const ChildOptions& options) {
  std::vector<Eigen::Vector3f> pts, cols;
  std::vector<uint8_t> seen;
  for (const SensorCloud& c : clouds) {
    pts.insert(pts.end(), c.points.begin(), c.points.end());
    cols.insert(cols.end(), c.colors.begin(), c.colors.end());
    seen.insert(seen.end(), c.seen_by_color.begin(), c.seen_by_color.end());
  }
  return HairVolume(pts, cols, seen, options.voxel_m, options.volume_tolerance_m);
}

// Section 5 on the 2D views: every stage in order, into *m (without
// children unless `grow_children`). `on_aligned` runs once the clouds are
// final (after ICP), so that their files can be written while the later
// stages run.
void Run3D(const CaptureInput& in, const std::vector<View2D>& views,
           const ReconstructOptions& options, std::vector<Sensor>* sensors,
           bool grow_children, ReconstructSummary* sum, Model3D* m,
           const std::function<void()>& on_aligned) {
  const int ns = static_cast<int>(sensors->size());
  m->clouds.resize(ns);
  WallTimer t;
  ParallelFor(0, ns, [&](int64_t i) {
    m->clouds[i] =
        BuildSensorCloud((*sensors)[i], in.frames[i], options.cloud, &sum->sensors[i].cloud);
  });
  sum->wall.cloud = t.Seconds();

  t = WallTimer();
  AlignInputs align{.reference = in.info.reference_sensor};
  for (const View2D& v : views) align.hair_masks.push_back(v.mask);  // hair points for ICP
  std::vector<IcpSummary> icp;
  AlignSensors(align, options.icp, sensors, &m->clouds, &icp);
  for (int i = 0; i < ns; ++i) sum->sensors[i].icp = icp[i];
  sum->wall.icp = t.Seconds();
  on_aligned();

  t = WallTimer();
  m->up = EstimateUp(*sensors);
  std::vector<Strands3D> lifted(ns);
  ParallelFor(0, ns, [&](int64_t i) {
    lifted[i] = LiftStrands({.sensor = (*sensors)[i],
                             .sensor_index = static_cast<int>(i),
                             .cloud = m->clouds[i],
                             .strands = views[i].streamlines,
                             .up = m->up,
                             .hair_mask = views[i].mask},
                            options.lift, &sum->sensors[i].lift);
  });
  Strands3D all;
  for (Strands3D& l : lifted)
    for (Strand3D& s : l) all.push_back(std::move(s));
  sum->wall.lift = t.Seconds();

  const Strands3D merged = MergeViews(all, options.merge, &sum->model.merge);
  sum->wall.merge = sum->model.merge.seconds;
  m->guides_before = ToHairModel(merged);

  const Strands3D connected = Connect3D(merged, options.connect3d, &sum->model.connect3d);
  sum->wall.connect3d = sum->model.connect3d.seconds;

  t = WallTimer();
  const HairVolume volume = VolumeOf(m->clouds, options.children);
  const double volume_s = t.Seconds();
  // The children are in strands.* and Figure 10 only: a metrics-only run
  // colours the guides (the same guides.hair) and grows none.
  ChildOptions children = options.children;
  if (!grow_children) children.count_per_guide = 0;
  m->strands = GrowChildren(connected, volume, children, &sum->model.children);
  sum->model.children.seconds += volume_s;
  sum->wall.children = sum->model.children.seconds;
  m->guides = GuidesOf(connected, m->strands);
}

// Writes the reconstruction folder as the stages make its parts: every file
// is its own background task, started as soon as what it holds is final
// (each view's 2D outputs after the 2D stage, the clouds and Figure 6 after
// ICP, the model's files and figures at the end), so that writing and PNG
// encoding fill the cores the stages leave idle. With run.metrics_only, only
// what `hairlab evaluate` reads.
class ReconstructionWriter {
 public:
  ReconstructionWriter(const std::filesystem::path& dir, const CaptureInput& in,
                       const ReconstructRun& run)
      : dir_(dir),
        in_(in),
        run_(run),
        full_(run.until == "3d"),
        figures_(run.figures && !run.metrics_only) {}

  // WriteView2D's figures are counted as writing.
  void Views(const std::vector<Sensor>& sensors, const std::vector<View2D>& views) {
    for (size_t i = 0; i < sensors.size(); ++i)
      tasks_.Run([this, &views, i, view_dir = dir_ / sensors[i].name] {
        WriteView2D(views[i], in_.frames[i], view_dir, figures_, run_.metrics_only);
      });
  }

  void Clouds(const std::vector<Sensor>& sensors, const Model3D& m) {
    if (!full_ || run_.metrics_only) return;
    std::filesystem::create_directories(dir_ / "clouds");
    for (size_t i = 0; i < sensors.size(); ++i)
      tasks_.Run([this, &sensors, &m, i] {
        WriteCloudPly(dir_ / "clouds" / (sensors[i].name + ".ply"), m.clouds[i].points,
                      m.clouds[i].normals, m.clouds[i].colors);
      });
    if (figures_) Figure(&WriteFigure6, sensors, m, 0);
  }

  // The model's files, largest first so that no big file starts last.
  void Model(const std::vector<Sensor>& sensors, const Model3D& m) {
    if (!full_) return;
    if (!run_.metrics_only)
      for (const std::string ext : {".usda", ".ply", ".hair"})
        tasks_.Run([this, &m, ext] { WriteHair(dir_ / ("strands" + ext), m.strands); });
    if (figures_) {
      Figure(&WriteFigure10, sensors, m, 2);
      Figure(&WriteFigure9, sensors, m, 1);
    }
    for (const std::string ext : {".hair", ".usda", ".ply"}) {
      if (run_.metrics_only && ext != ".hair") continue;  // evaluate reads guides.hair
      tasks_.Run([this, &m, ext] { WriteHair(dir_ / ("guides" + ext), m.guides); });
    }
  }

  // rig.json (the poses used: after ICP when it ran) and config.json.
  void RigAndConfig(const std::vector<Sensor>& sensors, const ReconstructOptions& options) {
    tasks_.Run([this, &sensors, &options] {
      RigPoses rig;
      rig.reference_sensor = in_.info.reference_sensor;
      for (const Sensor& s : sensors) {
        SensorPose p;
        p.world_from_depth = s.world_from_depth;
        p.depth_offset_mm = s.depth_offset_mm;
        rig.sensors[s.name] = p;
      }
      Json rig_report = Json::object();
      rig_report["source"] = full_ && options.icp.enabled ? "icp" : "calibration";
      WriteRigPoses(dir_ / "rig.json", rig, rig_report);
      WriteJsonFile(dir_ / "config.json", OptionsToJson(options));
    });
  }

  // Waits for every file; rethrows the first failure.
  void Wait() { tasks_.Wait(); }

  // The model figures' own seconds, added.
  double FigureSeconds() const { return figure_seconds_[0] + figure_seconds_[1] + figure_seconds_[2]; }

 private:
  using FigureFn = void (*)(const std::filesystem::path&, const ModelFigureInputs&);
  void Figure(FigureFn write, const std::vector<Sensor>& sensors, const Model3D& m, int slot) {
    tasks_.Run([this, write, &sensors, &m, slot] {
      const WallTimer t;
      const int ref = std::max(0, in_.info.SensorIndex(in_.info.reference_sensor));
      write(dir_ / "figures", {.reference = sensors[ref],
                               .clouds = &m.clouds,
                               .guides_before = &m.guides_before,
                               .guides = &m.guides,
                               .strands = &m.strands,
                               .up = m.up});
      figure_seconds_[slot] = t.Seconds();
    });
  }

  const std::filesystem::path dir_;
  const CaptureInput& in_;
  const ReconstructRun& run_;
  const bool full_, figures_;
  double figure_seconds_[3] = {0, 0, 0};
  BackgroundTasks tasks_;  // last: destroyed (waited for) first
};

// summary.json's "head": found in any view, and per view why or where.
Json HeadJson(const std::vector<std::string>& names, const std::vector<View2D>& views,
              const ReconstructOptions& options) {
  Json j = Json::object();
  if (!options.stages2d.head.enabled) {
    j["found"] = true;
    j["reason"] = "head localisation off (head.enabled = false): the whole depth foreground searched";
    return j;
  }
  bool found = false;
  std::string reason;
  for (size_t i = 0; i < views.size(); ++i) {
    found = found || views[i].head.found;
    reason += StrCat(i > 0 ? "; " : "", names[i], ": ", views[i].head.reason);
  }
  j["found"] = found;
  j["reason"] = found ? reason : "no head in view (" + reason + ")";
  return j;
}

Json SummaryFileJson(const CaptureInput& in, const ReconstructRun& run, const Model3D& m,
                     const std::vector<View2D>& views, const ReconstructOptions& options,
                     const ReconstructSummary& sum, double total_seconds) {
  const bool full = run.until == "3d";
  Json sensors = Json::object();
  for (size_t i = 0; i < sum.sensors.size(); ++i)
    sensors[sum.sensor_names[i]] =
        full ? SummaryJson(sum.sensors[i]) : SummaryJson(sum.sensors[i].stages2d);
  const SensorSummary total = SumSummaries(sum.sensors);
  Json stages = full ? SummaryJson(total) : SummaryJson(total.stages2d);
  Json counts = Json::object();
  if (full) {
    const Json model = SummaryJson(sum.model);
    for (auto it = model.begin(); it != model.end(); ++it) stages[it.key()] = it.value();
    counts["guides_before_connection"] = m.guides_before.NumStrands();
    counts["guides"] = m.guides.NumStrands();
    counts["guide_points"] = m.guides.NumPoints();
    counts["strands"] = m.strands.NumStrands();
    counts["strand_points"] = m.strands.NumPoints();
  }
  Json j = Json::object();
  j["format"] = "hairlab.reconstruction_summary";
  j["version"] = 2;
  j["capture_id"] = in.info.capture_id;
  j["until"] = run.until;
  j["reference_sensor"] = in.info.reference_sensor;
  j["head"] = HeadJson(sum.sensor_names, views, options);
  j["sensors"] = sensors;
  j["stages"] = stages;
  j["counts"] = counts;
  j["wall_seconds"] = SummaryJson(sum.wall);
  j["compute_seconds"] = sum.wall.Compute();
  j["read_seconds"] = sum.wall.read;
  j["write_seconds"] = sum.wall.write;
  j["figure_seconds"] = sum.wall.figures;
  j["total_seconds"] = total_seconds;
  return j;
}

}  // namespace

std::string ReconstructSummary::BriefReport() const {
  std::vector<std::string> lines;
  for (size_t i = 0; i < sensors.size(); ++i) AppendReports(sensors[i], &lines, sensor_names[i] + " ");
  AppendReports(model, &lines);
  std::string s;
  for (const auto& l : lines) s += l + "\n";
  s += StrCat("2d (all sensors, wall): ", wall.stages2d, " s\n");
  s += StrCat("compute ", compute_seconds, " s, read ", wall.read, " s, write ", wall.write,
              " s, figures ", wall.figures, " s\n");
  return s;
}

ReconstructSummary Reconstruct(const std::filesystem::path& capture_dir,
                               const std::filesystem::path& out_dir,
                               const ReconstructOptions& options, const ReconstructRun& run) {
  HAIRLAB_CHECK(run.until == "2d" || run.until == "3d", "--until must be 2d or 3d, got '",
                run.until, "'");
  CheckOptions(options);
  const WallTimer total;
  ReconstructSummary sum;

  WallTimer t;
  const CaptureInput in = ReadInput(capture_dir, run);
  std::vector<Sensor> sensors = in.sensors;
  const int ns = static_cast<int>(sensors.size());
  sum.capture_id = in.info.capture_id;
  for (const Sensor& s : sensors) sum.sensor_names.push_back(s.name);
  sum.sensors.resize(ns);
  sum.wall.read = t.Seconds();

  StagingDir staging(out_dir);
  std::vector<View2D> views(ns);
  Model3D model;
  // After everything its tasks read, so that it is destroyed (and waits) first.
  ReconstructionWriter writer(staging.path(), in, run);

  t = WallTimer();
  // The head of every view first, so that views can agree on it.
  std::vector<HeadLocation> heads(ns);
  std::vector<HeadSummary> head_sums(ns);
  ParallelFor(0, ns, [&](int64_t i) {
    heads[i] = LocateHead(sensors[i], in.frames[i], options.stages2d.head, &head_sums[i]);
  });
  {
    std::vector<HeadSummary*> ptrs;
    for (HeadSummary& h : head_sums) ptrs.push_back(&h);
    AgreeOnHead(sensors, options.stages2d.head, &heads, ptrs);
  }
  ParallelFor(0, ns, [&](int64_t i) {
    views[i] = RunPipeline2D({.sensor = sensors[i],
                              .frames = in.frames[i],
                              .head = &heads[i],
                              .head_summary = &head_sums[i]},
                             options.stages2d);
    sum.sensors[i].stages2d = views[i].summary;
  });
  sum.wall.stages2d = t.Seconds();
  writer.Views(sensors, views);
  if (options.stages2d.head.enabled &&
      std::none_of(views.begin(), views.end(), [](const View2D& v) { return v.head.found; }))
    LogWarning("reconstruct: no head in view in any sensor; the model is empty");

  if (run.until == "3d") {
    Run3D(in, views, options, &sensors, !run.metrics_only, &sum, &model,
          [&] { writer.Clouds(sensors, model); });
    writer.Model(sensors, model);
  } else {
    // The 3D stages did not run.
    for (SensorSummary& s : sum.sensors) s.cloud.enabled = s.icp.enabled = s.lift.enabled = false;
  }
  writer.RigAndConfig(sensors, options);

  // The files were written beside the stages: what is left is the writing's tail.
  t = WallTimer();
  writer.Wait();
  sum.wall.write = t.Seconds();
  sum.wall.figures = writer.FigureSeconds();

  sum.compute_seconds = sum.wall.Compute();
  sum.summary = SummaryFileJson(in, run, model, views, options, sum, total.Seconds());
  WriteJsonFile(staging.path() / "summary.json", sum.summary);
  staging.Commit();
  return sum;
}

}  // namespace hairlab
