// The whole pipeline on one capture folder (the paper's Sections 4 and 5), a
// plain sequence of stages: per sensor the 2D pipeline (recon/pipeline2d.h,
// ending with the streamline stage), then point clouds and the color<->depth
// mapping, ICP onto the reference sensor, lifting the 2D strands, merging the
// views, 3D connection, and child strands.
//
// Takes a capture folder (simulated or real; never its truth/) and writes the
// reconstruction folder of docs/formats.md, whole or not at all
// (core/fs.h StagingDir):
//   guides.hair strands.hair guides.usda strands.usda guides.ply strands.ply
//   rig.json        estimated world_from_depth and depth_offset_mm per sensor
//   config.json     the resolved ReconstructOptions (re-runnable with --config)
//   summary.json    {"format": "hairlab.reconstruction_summary", "version": 2,
//                    "capture_id", "until", "reference_sensor",
//                    "head": {"found" (a head in any view), "reason" (per view)},
//                    "sensors": {name: {stage: {"enabled", "seconds", counts...}}},
//                    "stages": {stage: the same summed over sensors},
//                    "counts": {"guides", "guide_points", "strands", "strand_points",
//                               "guides_before_connection"},
//                    "wall_seconds": {"read", "2d", "cloud", "icp", "lift", "merge",
//                                     "connect3d", "children", "write", "figures"},
//                    "compute_seconds" (every stage, without reading, writing or figures),
//                    "read_seconds", "write_seconds", "figure_seconds", "total_seconds"}
//                   A stage's "seconds" in "stages" add its sensors' times (the
//                   sensors run in parallel); "wall_seconds" are elapsed. Each
//                   file is written as soon as what it holds is final, beside
//                   the stages that follow, so "write" is the writing's tail
//                   after the last stage and "figures" the model figures' own
//                   seconds (added; they run beside the other files).
//   clouds/<sensor>.ply   aligned clouds, world frame
//   <sensor>/...          WriteView2D's outputs (and <sensor>/figures/)
//   figures/fig6_aligned_clouds.png, fig9_guides_connection.png, fig10_model.png
// With until = "2d" only the 2D part runs (no guides, no clouds; rig.json
// is the calibration used).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/options.h"
#include "core/stage.h"
#include "recon/children.h"
#include "recon/connect3d.h"
#include "recon/icp.h"
#include "recon/lift.h"
#include "recon/merge_views.h"
#include "recon/pipeline2d.h"
#include "recon/point_cloud.h"

namespace hairlab {

struct ReconstructOptions {
  Options2D stages2d;  // its fields sit at the top level: mask.*, ..., streamlines.*
  PointCloudOptions cloud;
  IcpOptions icp;
  LiftOptions lift;
  MergeOptions merge;
  Connect3DOptions connect3d;
  ChildOptions children;

  // The streamline stage was a part of the lift's options.
  static constexpr RenamedOption kRenamedOptions[] = {{"lift.streamlines", "streamlines"}};

  template <class V>
  void Fields(V& v) {
    stages2d.Fields(v);
    v("cloud", cloud);
    v("icp", icp);
    v("lift", lift);
    v("merge", merge);
    v("connect3d", connect3d);
    v("children", children);
  }
};

struct ReconstructRun {
  std::string until = "3d";       // "2d" or "3d"
  std::filesystem::path rig;      // empty: the capture's calibration
  bool figures = true;
  // Only what `hairlab evaluate` reads (summary.json, config.json, rig.json,
  // guides.hair, each sensor's orientation.exr, mask.png and strands2d.json):
  // a sweep point whose folder is scored and deleted. No figures, and no
  // child strands grown (only strands.* and Figure 10 hold them): the files
  // written are the plain run's, byte for byte; summary.json counts no children.
  bool metrics_only = false;
};

// One sensor's stages (summary.json "sensors"; summed into "stages").
struct SensorSummary {
  Summary2D stages2d;
  PointCloudSummary cloud;
  IcpSummary icp;
  LiftSummary lift;

  template <class V>
  void Fields(V& v) {
    stages2d.Fields(v);
    v("cloud", cloud);
    v("icp", icp);
    v("lift", lift);
  }
};

// The stages that run once over all sensors.
struct ModelSummary {
  MergeSummary merge;
  Connect3DSummary connect3d;
  ChildSummary children;

  template <class V>
  void Fields(V& v) {
    v("merge", merge);
    v("connect3d", connect3d);
    v("children", children);
  }
};

// Elapsed seconds of each step.
struct WallSeconds {
  double read = 0, stages2d = 0, cloud = 0, icp = 0, lift = 0, merge = 0, connect3d = 0,
         children = 0, write = 0, figures = 0;
  double Compute() const { return stages2d + cloud + icp + lift + merge + connect3d + children; }
  template <class V>
  void Fields(V& v) {
    v("read", read);
    v("2d", stages2d);
    v("cloud", cloud);
    v("icp", icp);
    v("lift", lift);
    v("merge", merge);
    v("connect3d", connect3d);
    v("children", children);
    v("write", write);
    v("figures", figures);
  }
};

struct ReconstructSummary {
  std::string capture_id;
  std::vector<std::string> sensor_names;
  std::vector<SensorSummary> sensors;  // one per sensor, capture order
  ModelSummary model;
  WallSeconds wall;
  Json summary;  // what summary.json holds
  double compute_seconds = 0;
  // One line per stage and sensor, then the totals.
  std::string BriefReport() const;
};

// Runs and writes `out_dir` (replaced if it exists). Throws Error on bad
// input (naming the file) or bad options.
ReconstructSummary Reconstruct(const std::filesystem::path& capture_dir,
                               const std::filesystem::path& out_dir,
                               const ReconstructOptions& options, const ReconstructRun& run);

}  // namespace hairlab
