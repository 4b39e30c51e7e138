// hairlab regress: runs a stored baseline's capture end to end and reports any
// metric that moved beyond its tolerance, old and new values side by side.
#include <unistd.h>

#include <cstdio>

#include "core/error.h"
#include "eval/regress.h"
#include "eval/sweep.h"
#include "experiments/command.h"

namespace fs = std::filesystem;

namespace hairlab {
namespace {

struct RegressArgs {
  std::vector<std::string> baselines;
  std::string work;
  bool update = false;
  CommonArgs common;
};

void RunRegress(const RegressArgs& args) {
  ApplyCommonArgs(args.common);
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (ec) Fail("cannot find the hairlab executable: ", ec.message());
  int moved = 0;
  for (const auto& file : args.baselines) {
    const Baseline baseline = ReadBaseline(file);
    SweepOptions options;
    options.out_dir = fs::path(args.work) / fs::path(file).stem();
    options.hairlab_binary = self;
    options.threads_per_point =
        args.common.threads > 0 ? args.common.threads : static_cast<int>(std::max(1L, sysconf(_SC_NPROCESSORS_ONLN)));
    options.retry_failed = true;
    // Always a fresh run: a baseline compares today's code, not a cached row.
    fs::remove(options.out_dir / "rows.jsonl", ec);
    ProcessPointRunner runner;
    RunSweep(baseline.study, options, &runner);
    const auto rows = ReadRows(RowsPath(options));
    if (rows.empty()) Fail(file, ": the run wrote no row");
    const Json& row = rows.back();
    if (row.value("status", "") != "ok") Fail(file, ": the run failed: ", row.value("error", std::string("?")));
    const auto lines = CompareToBaseline(baseline, row);
    std::printf("== %s\n%s", file.c_str(), FormatRegression(lines).c_str());
    for (const auto& l : lines) moved += l.moved;
    if (args.update) {
      UpdateBaseline(baseline, row);
      std::printf("updated %s\n", file.c_str());
    }
  }
  if (moved > 0 && !args.update) Fail(moved, " metric(s) moved beyond their tolerance (see the table)");
}

void SetupRegress(CLI::App* app) {
  auto args = std::make_shared<RegressArgs>();
  app->add_option("--baseline", args->baselines, "baseline file(s), results/baselines/*.json")
      ->required()
      ->check(CLI::ExistingFile);
  app->add_option("--work", args->work, "scratch folder for the runs")->required();
  app->add_flag("--update", args->update, "store the new values as the baseline (tolerances kept)");
  AddCommonArgs(app, &args->common, /*with_options=*/false);
  app->callback([args] { RunRegress(*args); });
}

}  // namespace

HAIRLAB_REGISTER_COMMAND(regress, "run stored regression baselines and report metrics that moved", SetupRegress);

}  // namespace hairlab
