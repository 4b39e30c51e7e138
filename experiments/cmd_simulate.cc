// `hairlab simulate --scene scenes/default.json --out DIR [--seed N] [--threads N]
//  [--config FILE] [--set scene.key=value]`: a synthetic Kinect v2 capture of a
// scene (sim/simulate.h). --config files are JSON overlays on the scene and
// --set overrides one scene option (e.g. --set wig.num_strands=5000). Prints
// rays cast, time and rays/s; timings also go to DIR.log beside the capture
// (never into it, so captures compare byte for byte).
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "core/error.h"
#include "core/json_io.h"
#include "core/log.h"
#include "core/options.h"
#include "experiments/command.h"
#include "sim/scene.h"
#include "sim/simulate.h"

namespace hairlab {
namespace {

namespace fs = std::filesystem;

struct SimulateArgs {
  CommonArgs common;
  std::string scene;
  std::string out;
  std::optional<uint64_t> seed;
  bool no_preview = false;
  bool no_log = false;
};

void RunSimulate(const SimulateArgs& args) {
  ApplyCommonArgs(args.common);
  Scene scene;
  {
    // Overlays first (--config), then --set, then the seed; LoadScene checks.
    std::vector<std::string> sets;
    Scene loaded = LoadScene(args.scene);
    for (const auto& file : args.common.config_files)
      OptionsFromJson(ReadJsonFile(file), &loaded.options, file);
    for (const auto& s : args.common.sets) SetOption(&loaded.options, s);
    if (args.seed) loaded.options.seed = *args.seed;
    CheckOptions(loaded.options);
    scene = std::move(loaded);
  }
  fs::path out(args.out);
  HAIRLAB_CHECK(!out.empty(), "--out must not be empty");
  if (out.filename().empty()) out = out.parent_path();  // "DIR/" -> "DIR"
  if (!args.no_log) {
    const fs::path log = fs::path(out.string() + ".log");
    SetLogFile(log);
  }
  LogInfo("simulate: scene ", args.scene, " -> ", out.string(), " (seed ", scene.options.seed, ")");
  SimulateOptions options;
  options.write_preview = !args.no_preview;
  const SimulateSummary summary = Simulate(scene, out, options);
  LogInfo(summary.BriefReport());
  std::printf("simulated %zu capture(s) of scene '%s' into %s\n", summary.captures.size(),
              scene.options.name.c_str(), out.string().c_str());
  std::printf("rays cast: %lld (depth %lld, color %lld, visibility %lld)\n",
              static_cast<long long>(summary.rays()), static_cast<long long>(summary.depth_rays),
              static_cast<long long>(summary.color_rays),
              static_cast<long long>(summary.visibility_rays));
  std::printf("time: %.2f s (scene %.2f, bvh %.2f, depth %.2f, color %.2f, visibility %.2f, write %.2f)\n",
              summary.seconds, summary.seconds_scene, summary.seconds_bvh, summary.seconds_depth,
              summary.seconds_color, summary.seconds_visibility, summary.seconds_write);
  std::printf("rays/s: %.2f M (while rendering)\n", summary.RaysPerSecond() / 1e6);
  std::printf(
      "cpu: %.2f s (scene %.2f, bvh %.2f, depth %.2f, color %.2f, visibility %.2f, write %.2f)\n",
              summary.cpu_seconds, summary.cpu_scene, summary.cpu_bvh, summary.cpu_depth,
              summary.cpu_color, summary.cpu_visibility, summary.cpu_write);
  SetLogFile({});
}

void SetupSimulate(CLI::App* app) {
  auto args = std::make_shared<SimulateArgs>();
  app->add_option("--scene", args->scene, "scene file (scenes/*.json)")->required();
  app->add_option("--out", args->out, "capture folder to write (DIR/00, DIR/01, ... for a board scene)")
      ->required();
  app->add_option("--seed", args->seed, "random seed (overrides the scene's)");
  app->add_flag("--no-preview", args->no_preview, "do not write preview/<sensor>.png");
  app->add_flag("--no-log", args->no_log, "do not write DIR.log beside the capture");
  AddCommonArgs(app, &args->common, /*with_options=*/true);
  app->callback([args] { RunSimulate(*args); });
}

}  // namespace

HAIRLAB_REGISTER_COMMAND(simulate, "simulate a Kinect v2 capture of a scene (synthetic, with truth)",
                         SetupSimulate);

}  // namespace hairlab
