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
  std::string capture_cache;
  std::string reuse_captures;
  std::string seeds;  // "1,2": overrides the study's seeds
  std::vector<std::string> configs;  // reconstruct --config files before the study's own
  bool no_summary = false;
  bool captures_only = false;
  bool process_per_command = false;
  CommonArgs common;
};

struct SummaryArgs {
  std::string out;
  std::vector<std::string> metrics;
  bool no_plots = false;
  std::string plot_script;
};

void Summarise(const fs::path& dir, const SummaryArgs& args) {
  SweepSummaryOptions options;
  options.metrics = args.metrics;
  options.plots = !args.no_plots;
  options.plot_script = args.plot_script;
  const fs::path summary = WriteSweepSummary(dir, options);
  std::printf("summary: %s\n", (summary / "summary.md").c_str());
}

std::vector<int64_t> ParseSeeds(const std::string& text) {
  std::vector<int64_t> seeds;
  size_t start = 0;
  while (start <= text.size()) {
    size_t end = text.find(',', start);
    if (end == std::string::npos) end = text.size();
    const std::string item = text.substr(start, end - start);
    try {
      size_t used = 0;
      const long long v = std::stoll(item, &used);
      if (used != item.size() || v < 0) throw std::invalid_argument("");
      seeds.push_back(v);
    } catch (const std::exception&) {
      Fail("--seeds expects non-negative integers separated by commas (e.g. 1,2), got '", text,
           "'");
    }
    start = end + 1;
  }
  return seeds;
}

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
  options.capture_cache = args.capture_cache;
  options.reuse_captures = args.reuse_captures;
  options.captures_only = args.captures_only;
  options.point_workers = !args.process_per_command;
  options.Check();
  Study study = ReadStudy(args.study);
  if (!args.seeds.empty()) study.seeds = ParseSeeds(args.seeds);
  for (const auto& c : args.configs) {
    std::error_code ec;
    HAIRLAB_CHECK(fs::is_regular_file(c, ec), "--config ", c, ": no such file");
    study.command_configs.push_back(fs::absolute(c));
  }
  if (args.list) {
    for (const auto& p : ExpandStudy(study)) {
      Json row;
      row["index"] = p.index;
      row["config_hash"] = p.config_hash;
      row["capture_key"] = p.capture_key;
      row["scene"] = p.scene.filename().string();
      row["seed"] = p.seed;
      row["options"] = p.options;
      row["scene_options"] = p.scene_options;
      std::printf("%s\n", row.dump().c_str());
    }
    return;
  }
  if (args.emit_slurm > 0) {
    std::vector<std::string> extra;
    if (!args.seeds.empty()) extra = {"--seeds", args.seeds};
    for (const auto& c : study.command_configs) {
      extra.push_back("--config");
      extra.push_back(c.string());
    }
    // Threads per point: what the command line asked for (0: each node's cores / jobs).
    options.threads_per_point = args.threads_per_point;
    const fs::path script =
        EmitSlurm(args.study, options, args.emit_slurm, args.sbatch_options, extra);
    std::printf("wrote %s\nsubmit:  sbatch %s\nthen:    %s sweep merge --out %s\n", script.c_str(),
                script.c_str(), options.hairlab_binary.c_str(),
                fs::absolute(options.out_dir).c_str());
    return;
  }
  ProcessPointRunner runner;
  const SweepSummary summary = RunSweep(study, options, &runner);
  if (options.captures_only) {
    std::printf("%s\n", summary.BriefReport().c_str());
    if (summary.captures_failed > 0)
      Fail(summary.captures_failed, " captures failed to simulate; see the warnings above");
    return;
  }
  std::printf("%s\nrows: %s\n", summary.BriefReport().c_str(), RowsPath(options).c_str());
  if (options.shard_count == 1) {
    WriteSweepReport(options.out_dir, options.out_dir / "report.html");
    std::printf("report: %s\n", (options.out_dir / "report.html").c_str());
    if (!args.no_summary) Summarise(options.out_dir, SummaryArgs{});
  }
  if (summary.failed > 0)
    LogWarning(summary.failed, " points failed; their errors are in the rows");
}

void SetupSweep(CLI::App* app) {
  auto args = std::make_shared<SweepArgs>();
  app->add_option("--study", args->study, "study file (JSON; see eval/study.h)")
      ->check(CLI::ExistingFile);
  app->add_option("--out", args->out, "sweep folder: rows.jsonl, rows.csv, captures/, points/");
  app->add_option("--jobs", args->jobs, "points run at once (processes)")
      ->check(CLI::Range(1, 256));
  app->add_option("--shard", args->shard, "run shard I of N (I/N; rows go to OUT/shards/)");
  app->add_option("--threads-per-point", args->threads_per_point,
                  "threads each point uses (0: cores / jobs)");
  app->add_flag("--retry-failed", args->retry_failed, "re-run points recorded as failed");
  app->add_flag("--keep-outputs", args->keep_outputs, "keep each point's reconstruction folder");
  app->add_option("--emit-slurm", args->emit_slurm,
                  "write OUT/slurm/sweep.sbatch, a job array of N shards, instead of running");
  app->add_option("--sbatch-options", args->sbatch_options, "extra #SBATCH line for --emit-slurm");
  app->add_flag("--list", args->list, "print the study's points (JSON lines) and stop");
  app->add_option("--capture-cache", args->capture_cache,
                  "folder of simulated captures shared between sweeps (default: OUT/captures)");
  app->add_option("--reuse-captures", args->reuse_captures,
                  "read-only folder of existing captures (DIR/<scene stem>/), used when scene and "
                  "seed match")
      ->check(CLI::ExistingDirectory);
  app->add_option("--seeds", args->seeds, "run these seeds instead of the study's (e.g. 1,2)");
  app->add_option("--config", args->configs,
                  "reconstruct config file for every point (repeatable; e.g. configs/paper.json), "
                  "applied before the study's own settings: its base_config, 'config' axis, "
                  "'set' and axes override it; part of each point's config hash")
      ->check(CLI::ExistingFile);
  app->add_flag("--no-summary", args->no_summary, "do not write OUT/summary/ after the run");
  app->add_flag("--process-per-command", args->process_per_command,
                "run each point's reconstruct and evaluate as processes of their own, instead of "
                "in one `hairlab sweep-worker` per job that loads each capture's truth once");
  app->add_flag("--captures-only", args->captures_only,
                "simulate the captures the points need (into the capture cache), then stop");
  AddCommonArgs(app, &args->common, /*with_options=*/false);
  app->callback([app, args] {
    if (!app->get_subcommands().empty()) return;  // `sweep merge` / `sweep summary`
    if (args->study.empty() || args->out.empty()) Fail("--study and --out are required");
    RunSweepCommand(*args);
  });

  auto add_summary_args = [](CLI::App* sub, SummaryArgs* s) {
    sub->add_option("--out", s->out, "the sweep folder")->required()->check(CLI::ExistingDirectory);
    sub->add_option("--metric", s->metrics,
                    "metrics to summarise (repeatable; default: the key F1/error metrics)");
    sub->add_flag("--no-plots", s->no_plots, "skip the PNG plots");
    sub->add_option("--plot-script", s->plot_script, "scripts/plot_sweep.py to use")
        ->check(CLI::ExistingFile);
  };
  auto merge_args = std::make_shared<SummaryArgs>();
  CLI::App* merge = app->add_subcommand("merge",
                                        "combine the shards of a sweep folder into rows.jsonl/csv, "
                                        "then write its report and summary");
  add_summary_args(merge, merge_args.get());
  merge->callback([merge_args] {
    const int64_t rows = MergeSweep(merge_args->out);
    WriteSweepReport(merge_args->out, fs::path(merge_args->out) / "report.html");
    std::printf("merged %lld rows into %s\n", static_cast<long long>(rows),
                (fs::path(merge_args->out) / "rows.jsonl").c_str());
    Summarise(merge_args->out, *merge_args);
  });
  auto summary_args = std::make_shared<SummaryArgs>();
  CLI::App* summary = app->add_subcommand(
      "summary",
      "OUT/summary/: best points per metric, each parameter's effect (Markdown, CSV), PNG plots");
  add_summary_args(summary, summary_args.get());
  summary->callback([summary_args] { Summarise(summary_args->out, *summary_args); });
}

}  // namespace

HAIRLAB_REGISTER_COMMAND(sweep, "run a parameter sweep over scenes x seeds x options (resumable)",
                         SetupSweep);

}  // namespace hairlab
