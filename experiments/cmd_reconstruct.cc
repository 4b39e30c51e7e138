// `hairlab reconstruct --capture DIR --out OUT [--config FILE] [--set k=v ...]
//  [--until 2d|3d] [--rig RIG.json] [--no-figures] [--metrics-only] [--threads N]`:
// the paper's whole pipeline (recon/reconstruct.h) on one capture folder,
// written as the reconstruction folder of docs/formats.md (with
// --metrics-only, only the files `hairlab evaluate` reads: what a sweep point
// writes). Prints per-stage timings and the totals.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "core/error.h"
#include "core/log.h"
#include "core/options.h"
#include "experiments/command.h"
#include "recon/reconstruct.h"

namespace hairlab {
namespace {

struct ReconstructArgs {
  std::string capture;
  std::string out;
  std::string until = "3d";
  std::string rig;
  bool no_figures = false;
  bool metrics_only = false;
  bool list_options = false;
  CommonArgs common;
};

void RunReconstruct(const ReconstructArgs& args) {
  ApplyCommonArgs(args.common);
  ReconstructOptions options;
  if (args.list_options) {
    for (const auto& row : DescribeOptions(options))
      std::printf("%-45s %-12s %s\n", row[0].c_str(), row[1].c_str(), row[2].c_str());
    return;
  }
  HAIRLAB_CHECK(!args.capture.empty(), "--capture is required");
  HAIRLAB_CHECK(!args.out.empty(), "--out is required");
  HAIRLAB_CHECK(std::filesystem::is_directory(args.capture), "--capture ", args.capture,
                ": not a folder");
  HAIRLAB_CHECK(args.until == "2d" || args.until == "3d", "--until must be 2d or 3d, got '",
                args.until, "'");
  HAIRLAB_CHECK(args.rig.empty() || std::filesystem::is_regular_file(args.rig), "--rig ",
                args.rig, ": no such file");
  ResolveOptions(&options, args.common.config_files, args.common.sets);
  ReconstructRun run;
  run.until = args.until;
  run.rig = args.rig;
  run.figures = !args.no_figures;
  run.metrics_only = args.metrics_only;
  const ReconstructSummary summary = Reconstruct(args.capture, args.out, options, run);
  std::printf("%s", summary.BriefReport().c_str());
  std::printf("compute_seconds %.3f\nwrote %s\n", summary.compute_seconds, args.out.c_str());
}

void SetupReconstruct(CLI::App* app) {
  auto args = std::make_shared<ReconstructArgs>();
  app->add_option("--capture", args->capture, "capture folder (simulate or import wrote it)");
  app->add_option("--out", args->out, "reconstruction folder to write (replaced whole)");
  app->add_option("--until", args->until, "stop after 2d or run all of 3d")
      ->check(CLI::IsMember({"2d", "3d"}))
      ->capture_default_str();
  app->add_option("--rig", args->rig, "rig.json (hairlab calibrate) in place of the capture's calibration");
  app->add_flag("--no-figures", args->no_figures, "skip the figures");
  app->add_flag("--metrics-only", args->metrics_only,
                "write only what `hairlab evaluate` reads (summary, config, rig, guides.hair, "
                "each sensor's orientation.exr, mask.png, strands2d.json); no figures, no child "
                "strands grown");
  app->add_flag("--list-options", args->list_options, "print every option (dotted path, default, doc)");
  AddCommonArgs(app, &args->common);
  app->callback([args] { RunReconstruct(*args); });
}

}  // namespace

HAIRLAB_REGISTER_COMMAND(reconstruct, "the paper's pipeline: capture folder -> strands", SetupReconstruct);

}  // namespace hairlab
