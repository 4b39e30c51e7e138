// hairlab sweep: parameter sweeps over scenes x seeds x options (eval/sweep.h).
#include <unistd.h>

#include <cstdio>

#include "core/error.h"
#include "core/log.h"
#include "eval/report.h"
#include "eval/sweep.h"
#include "experiments/command.h"

namespace fs = std::filesystem;

namespace hairlab {
namespace {

fs::path SelfExecutable() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (ec) Fail("cannot find the hairlab executable (/proc/self/exe): ", ec.message());
  return self;
}

struct SweepArgs {
  std::string study;
  std::string out;
  int jobs = 1;
  std::string shard = "0/1";
  int threads_per_point = 0;
  bool retry_failed = false;
  bool keep_outputs = false;
  int emit_slurm = 0;
  std::string sbatch_options;
  bool list = false;
  CommonArgs common;
};

void ParseShard(const std::string& text, int* index, int* count) {
  const size_t slash = text.find('/');
  try {
    if (slash == std::string::npos) throw std::invalid_argument("");
    size_t used = 0;
    *index = std::stoi(text.substr(0, slash), &used);
    if (used != slash) throw std::invalid_argument("");
    *count = std::stoi(text.substr(slash + 1), &used);
    if (used != text.size() - slash - 1) throw std::invalid_argument("");
  } catch (const std::exception&) {
    Fail("--shard expects I/N (e.g. 0/4), got '", text, "'");
  }
}

void RunSweepCommand(const SweepArgs& args) {
  ApplyCommonArgs(args.common);
  SweepOptions options;
  options.out_dir = args.out;
  options.jobs = args.jobs;
  ParseShard(args.shard, &options.shard_index, &options.shard_count);
  options.threads_per_point = args.threads_per_point;
  if (options.threads_per_point == 0) {
    const long cores = std::max(1L, sysconf(_SC_NPROCESSORS_ONLN));
    options.threads_per_point = std::max(1, static_cast<int>(cores) / std::max(1, args.jobs));
  }
  options.retry_failed = args.retry_failed;
  options.keep_outputs = args.keep_outputs;
  options.hairlab_binary = SelfExecutable();
  options.Check();
  const Study study = ReadStudy(args.study);
  if (args.list) {
    for (const auto& p : ExpandStudy(study)) {
      Json row;
      row["index"] = p.index;
      row["config_hash"] = p.config_hash;
      row["scene"] = p.scene.filename().string();
      row["seed"] = p.seed;
      row["options"] = p.options;
      row["scene_options"] = p.scene_options;
      std::printf("%s\n", row.dump().c_str());
    }
    return;
  }
  if (args.emit_slurm > 0) {
    const fs::path script = EmitSlurm(args.study, options, args.emit_slurm, args.sbatch_options);
    std::printf("wrote %s\nsubmit:  sbatch %s\nthen:    %s sweep merge --out %s\n", script.c_str(),
                script.c_str(), options.hairlab_binary.c_str(), fs::absolute(options.out_dir).c_str());
    return;
  }
  ProcessPointRunner runner;
  const SweepSummary summary = RunSweep(study, options, &runner);
  std::printf("%s\nrows: %s\n", summary.BriefReport().c_str(), RowsPath(options).c_str());
  if (options.shard_count == 1) {
    WriteSweepReport(options.out_dir, options.out_dir / "report.html");
    std::printf("report: %s\n", (options.out_dir / "report.html").c_str());
  }
  if (summary.failed > 0) LogWarning(summary.failed, " points failed; their errors are in the rows");
}

void SetupSweep(CLI::App* app) {
  auto args = std::make_shared<SweepArgs>();
  app->add_option("--study", args->study, "study file (JSON; see eval/study.h)")->check(CLI::ExistingFile);
  app->add_option("--out", args->out, "sweep folder: rows.jsonl, rows.csv, captures/, points/");
  app->add_option("--jobs", args->jobs, "points run at once (processes)")->check(CLI::Range(1, 256));
  app->add_option("--shard", args->shard, "run shard I of N (I/N; rows go to OUT/shards/)");
  app->add_option("--threads-per-point", args->threads_per_point, "threads each point uses (0: cores / jobs)");
  app->add_flag("--retry-failed", args->retry_failed, "re-run points recorded as failed");
  app->add_flag("--keep-outputs", args->keep_outputs, "keep each point's reconstruction folder");
  app->add_option("--emit-slurm", args->emit_slurm,
                  "write OUT/slurm/sweep.sbatch, a job array of N shards, instead of running");
  app->add_option("--sbatch-options", args->sbatch_options, "extra #SBATCH line for --emit-slurm");
  app->add_flag("--list", args->list, "print the study's points (JSON lines) and stop");
  AddCommonArgs(app, &args->common, /*with_options=*/false);
  app->callback([app, args] {
    if (!app->get_subcommands().empty()) return;  // `sweep merge`
    if (args->study.empty() || args->out.empty()) Fail("--study and --out are required");
    RunSweepCommand(*args);
  });

  auto merge_out = std::make_shared<std::string>();
  CLI::App* merge = app->add_subcommand("merge", "combine the shards of a sweep folder into rows.jsonl/csv");
  merge->add_option("--out", *merge_out, "the sweep folder")->required()->check(CLI::ExistingDirectory);
  merge->callback([merge_out] {
    const int64_t rows = MergeSweep(*merge_out);
    WriteSweepReport(*merge_out, fs::path(*merge_out) / "report.html");
    std::printf("merged %lld rows into %s\n", static_cast<long long>(rows),
                (fs::path(*merge_out) / "rows.jsonl").c_str());
  });
}

}  // namespace

HAIRLAB_REGISTER_COMMAND(sweep, "run a parameter sweep over scenes x seeds x options (resumable)", SetupSweep);

}  // namespace hairlab
