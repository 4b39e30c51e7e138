// `hairlab evaluate --truth CAPTURE --strands FILE [--units U] [--json OUT]`
// scores a strand file against a synthetic capture's truth;
// `hairlab evaluate --truth CAPTURE --recon DIR [--json OUT]` scores what a
// reconstruction folder holds (guides, 2D outputs, rig). Prints the table
// (null model beside) and writes the Evaluation JSON of docs/formats.md
// "Interfaces" atomically (eval/evaluate.h). `--errors FILE.ply` also writes
// each scored point's distance and angle to the truth (eval/point_errors.h).
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "core/error.h"
#include "core/json_io.h"
#include "core/log.h"
#include "core/options.h"
#include "core/units.h"
#include "eval/evaluate.h"
#include "experiments/command.h"

namespace hairlab {
namespace {

struct EvaluateArgs {
  std::string truth;
  std::string strands;
  std::string recon;
  std::string units = "m";
  std::string json;
  std::string errors;
  CommonArgs common;
};

void RunEvaluate(const EvaluateArgs& args) {
  ApplyCommonArgs(args.common);
  HAIRLAB_CHECK(args.strands.empty() != args.recon.empty(),
                "give exactly one of --strands FILE and --recon DIR");
  HAIRLAB_CHECK(args.errors.empty() || std::filesystem::path(args.errors).extension() == ".ply",
                "--errors ", args.errors, ": expected a file name ending in .ply");
  EvaluateOptions options;
  ResolveOptions(&options, args.common.config_files, args.common.sets);
  HAIRLAB_CHECK(std::filesystem::is_directory(args.truth), "--truth ", args.truth,
                ": not a capture folder");
  EvaluationResult result;
  if (!args.strands.empty()) {
    HAIRLAB_CHECK(std::filesystem::exists(args.strands), "--strands ", args.strands,
                  ": no such file");
    result = EvaluateStrandsFile(args.truth, args.strands, MetresPerUnit(args.units, "--units"),
                                 options, args.errors);
  } else {
    HAIRLAB_CHECK(args.units == "m", "--units applies to --strands only (a reconstruction folder "
                                     "is in metres)");
    result = EvaluateReconstruction(args.truth, args.recon, options, args.errors);
  }
  std::fputs(result.table.c_str(), stdout);
  std::fflush(stdout);
  if (!args.json.empty()) {
    WriteJsonFile(args.json, result.json);
    LogInfo("wrote ", args.json);
  }
  LogInfo("evaluate: ", result.seconds, " s");
}

void SetupEvaluate(CLI::App* app) {
  auto args = std::make_shared<EvaluateArgs>();
  app->add_option("--truth", args->truth, "synthetic capture folder (with truth/)")->required();
  app->add_option("--strands", args->strands, "strand file to score (any readable format)");
  app->add_option("--recon", args->recon, "reconstruction folder to score");
  app->add_option("--units", args->units, "what one unit of --strands is: m, cm or mm")
      ->capture_default_str();
  app->add_option("--json", args->json, "write the evaluation JSON here (atomically)");
  app->add_option("--errors", args->errors,
                  "write each scored point's distance (mm) and angle (deg) to the nearest true "
                  "sample here, a strand PLY (eval/point_errors.h)");
  AddCommonArgs(app, &args->common);
  app->footer(
      "Options (--set key=value): strands.resample_step_mm, strands.consistency_threshold,\n"
      "strands.coverage_distance_mm, null_model.seed, null_model.enabled, sensors, alignment, ...");
  app->callback([args] { RunEvaluate(*args); });
}

}  // namespace
}  // namespace hairlab

HAIRLAB_REGISTER_COMMAND(evaluate, "score strands or a reconstruction against a capture's truth",
                         hairlab::SetupEvaluate);
