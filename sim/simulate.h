// Simulate: a scene -> a complete capture folder (docs/formats.md, "Capture folder"):
// capture.json with the written (perturbed) calibration, per sensor depth.png,
// ir.png and color.jpg, preview/<sensor>.png, and truth/ (true strands and wisp
// ids, the true rig, noise-free depth, hair mask, orientation, strand ids,
// visibility). A scene with a calibration board and N poses writes N captures,
// out/00, out/01, ..., each with truth/board.json (the board's true inner
// corners in the world frame).
//
// The head and the wig are built once; the Embree BVH once per capture (the
// board moves between poses) and shared by every sensor and pass. Every random
// choice is a per-item stream of the scene's seed, so a capture is byte-identical
// at any thread count; the capture holds no timings (they go in the summary).
// A change that makes the simulator write a different capture for the same
// scene and seed must bump kSimulatorModelVersion (core/simulator_version.h),
// or sweeps keep scoring the old captures in their caches.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/json_io.h"
#include "sim/scene.h"

namespace hairlab {

struct SimulateOptions {
  bool progress = true;       // progress bars (quiet anyway when stderr is no terminal)
  bool write_preview = true;  // preview/<sensor>.png

  template <class V>
  void Fields(V& v) {
    v("progress", progress, "show progress bars");
    v("write_preview", write_preview, "write preview/<sensor>.png");
  }
};

struct SimulateSummary {
  std::vector<std::filesystem::path> captures;
  int64_t strands = 0, strand_points = 0, curve_segments = 0;
  int64_t depth_rays = 0, color_rays = 0, visibility_rays = 0;
  int64_t depth_valid_pixels = 0, depth_pixels = 0;
  double seconds = 0;
  double seconds_scene = 0;   // head and wig
  double seconds_bvh = 0;
  double seconds_depth = 0, seconds_color = 0, seconds_visibility = 0, seconds_write = 0;
  // Process CPU time (all threads) of the same stages: comparable across machine
  // loads where the wall times above are not.
  double cpu_seconds = 0, cpu_scene = 0, cpu_bvh = 0, cpu_depth = 0, cpu_color = 0,
         cpu_visibility = 0, cpu_write = 0;
  int64_t rays() const { return depth_rays + color_rays + visibility_rays; }
  double RaysPerSecond() const {
    const double render = seconds_depth + seconds_color + seconds_visibility;
    return render > 0 ? rays() / render : 0.0;
  }
  std::string BriefReport() const;
  Json ToJson() const;
};

SimulateSummary Simulate(const Scene& scene, const std::filesystem::path& out_dir,
                         const SimulateOptions& options = {});

// The capture_id of a scene (and board pose): a hash of the resolved options.
std::string SceneCaptureId(const SceneOptions& options, int board_pose);

}  // namespace hairlab
