// The whole pipeline on one capture folder (the paper's Sections 4 and 5):
// per sensor the 2D pipeline (recon/pipeline2d.h), then point clouds and the
// color<->depth mapping, ICP onto the reference sensor, lifting the 2D
// strands, merging the views, 3D connection, and child strands.
//
// Takes a capture folder (simulated or real; never its truth/) and writes the
// reconstruction folder of DESIGN.md "Interfaces", whole or not at all
// (core/fs.h StagingDir):
//   guides.hair strands.hair guides.usda strands.usda guides.ply strands.ply
//   rig.json        estimated world_from_depth and depth_offset_mm per sensor
//   config.json     the resolved ReconstructOptions (re-runnable with --config)
//   summary.json    {"format": "hairlab.reconstruction_summary", "version": 1,
//                    "capture_id", "until", "reference_sensor",
//                    "sensors": {name: {stage: {"enabled", "seconds", counts...}}},
//                    "stages": {"read", "cloud", "icp", "lift", "merge",
//                               "connect3d", "children": {...}},
//                    "counts": {"guides", "guide_points", "strands", "strand_points",
//                               "guides_before_connection"},
//                    "compute_seconds" (every stage, without reading, writing or figures),
//                    "read_seconds", "write_seconds", "figure_seconds", "total_seconds"}
//   clouds/<sensor>.ply   aligned clouds, world frame
//   <sensor>/...          WriteView2D's outputs (and <sensor>/figures/)
//   figures/fig6_aligned_clouds.png, fig9_guides_connection.png, fig10_model.png
// With until = "2d" only the 2D part runs (no guides, no clouds; rig.json
// is the calibration used).
#pragma once

#include <filesystem>
#include <string>

#include "core/options.h"
#include "recon/children.h"
#include "recon/connect3d.h"
#include "recon/icp.h"
#include "recon/lift.h"
#include "recon/merge_views.h"
#include "recon/pipeline2d.h"
#include "recon/point_cloud.h"

namespace hairlab {

struct ReconstructOptions {
  Options2D stages2d;  // its fields sit at the top level: mask.*, orientation.*, ...
  PointCloudOptions cloud;
  IcpOptions icp;
  LiftOptions lift;
  MergeOptions merge;
  Connect3DOptions connect3d;
  ChildOptions children;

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
  // a sweep point whose folder is scored and deleted. No figures.
  bool metrics_only = false;
};

struct ReconstructSummary {
  std::string capture_id;
  Json summary;  // what summary.json holds
  double compute_seconds = 0;
  std::vector<std::string> lines;  // per-stage one-line reports, in order
  std::string BriefReport() const;
};

// Runs and writes `out_dir` (replaced if it exists). Throws Error on bad
// input (naming the file) or bad options.
ReconstructSummary Reconstruct(const std::filesystem::path& capture_dir,
                               const std::filesystem::path& out_dir,
                               const ReconstructOptions& options, const ReconstructRun& run);

// Figures (BGR), orthographic splats seen along `view_dir` with `up` up.
cv::Mat RenderPoints(const std::vector<Eigen::Vector3f>& points,
                     const std::vector<Eigen::Vector3f>& colors, const Eigen::Vector3f& view_dir,
                     const Eigen::Vector3f& up, int size);
cv::Mat RenderStrands(const HairModel& hair, const Eigen::Vector3f& view_dir,
                      const Eigen::Vector3f& up, int size, bool mark_ends);

}  // namespace hairlab
