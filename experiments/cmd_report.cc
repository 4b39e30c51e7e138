// hairlab report: a self-contained HTML report (eval/report.h) of a
// reconstruction folder (with its evaluation JSON when given) or of a sweep.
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
};

void RunReport(const ReportArgs& args) {
  if (args.recon.empty() == args.sweep.empty()) Fail("give exactly one of --recon DIR and --sweep DIR");
  if (!args.recon.empty()) {
    const fs::path out = args.out.empty() ? fs::path(args.recon) / "report.html" : fs::path(args.out);
    const Json evaluation = args.evaluation.empty() ? Json(nullptr) : ReadJsonFile(args.evaluation);
    WriteReconstructionReport(args.recon, evaluation, out);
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
  app->add_option("--out", args->out, "HTML file (default: report.html in the folder)");
  app->callback([args] { RunReport(*args); });
}

}  // namespace

HAIRLAB_REGISTER_COMMAND(report, "write a self-contained HTML report of a reconstruction or a sweep", SetupReport);

}  // namespace hairlab
