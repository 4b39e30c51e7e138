// hairlab report: a self-contained HTML report (eval/report.h) of a
// reconstruction folder (with its evaluation JSON when given, and its
// per-point errors for the 3D view) or of a sweep:
//   hairlab report --recon REC --evaluation EVAL.json --errors FILE.ply [--out FILE.html]
//   hairlab report --sweep DIR [--out FILE.html]
#include <cstdio>

#include "core/error.h"
#include "core/json_io.h"
#include "eval/report.h"
#include "experiments/command.h"

namespace fs = std::filesystem;

namespace hairlab {
namespace {

struct ReportArgs {
  std::string recon;
  std::string evaluation;
  std::string sweep;
  std::string out;
  std::string errors;
  std::string capture;
  std::string three_dir;
  bool no_3d = false;
};

void RunReport(const ReportArgs& args) {
  if (args.recon.empty() == args.sweep.empty()) Fail("give exactly one of --recon DIR and --sweep DIR");
  if (args.recon.empty() && (!args.errors.empty() || !args.capture.empty() || !args.evaluation.empty()))
    Fail("--evaluation, --errors and --capture go with --recon DIR");
  if (!args.recon.empty()) {
    const fs::path out = args.out.empty() ? fs::path(args.recon) / "report.html" : fs::path(args.out);
    const Json evaluation = args.evaluation.empty() ? Json(nullptr) : ReadJsonFile(args.evaluation);
    ReconstructionReportOptions options;
    options.errors_ply = args.errors;
    options.capture = args.capture;
    if (!args.three_dir.empty()) options.view3d.three_dir = args.three_dir;
    options.view3d.enabled = !args.no_3d;
    WriteReconstructionReport(args.recon, evaluation, out, options);
    std::printf("wrote %s\n", out.c_str());
  } else {
    const fs::path out = args.out.empty() ? fs::path(args.sweep) / "report.html" : fs::path(args.out);
    WriteSweepReport(args.sweep, out);
    std::printf("wrote %s\n", out.c_str());
  }
}

void SetupReport(CLI::App* app) {
  auto args = std::make_shared<ReportArgs>();
  app->add_option("--recon", args->recon, "reconstruction folder")->check(CLI::ExistingDirectory);
  app->add_option("--evaluation", args->evaluation, "its `evaluate --json` output (metrics table)")
      ->check(CLI::ExistingFile);
  app->add_option("--sweep", args->sweep, "sweep folder (rows.jsonl)")->check(CLI::ExistingDirectory);
  app->add_option("--errors", args->errors,
                  "per-point errors of `hairlab evaluate --errors`: the 3D view colours the guides")
      ->check(CLI::ExistingFile);
  app->add_option("--capture", args->capture,
                  "capture folder for the 3D view's true strands and head (default: the "
                  "evaluation's inputs.truth)")
      ->check(CLI::ExistingDirectory);
  app->add_option("--three-dir", args->three_dir,
                  "folder with three.min.js and examples/js/controls/OrbitControls.js (default: "
                  "Debian's /usr/share/javascript/three)");
  app->add_flag("--no-3d", args->no_3d, "leave out the 3D view");
  app->add_option("--out", args->out, "HTML file (default: report.html in the folder)");
  app->callback([args] { RunReport(*args); });
}

}  // namespace

HAIRLAB_REGISTER_COMMAND(report, "write a self-contained HTML report of a reconstruction or a sweep", SetupReport);

}  // namespace hairlab
