// The `hairlab` command layer: one executable, subcommands in a table
// (COLMAP's and pbrt imgtool's way). Each subcommand lives in
// experiments/cmd_<name>.cc, declares its options with CLI11, checks its paths
// and calls library functions; no algorithm code here.
//
// A command registers itself:
//
//   static void SetupInfo(CLI::App* app) {
//     auto* args = std::make_shared<InfoArgs>();
//     app->add_option("path", args->path)->required();
//     app->callback([args] { RunInfo(*args); });
//   }
//   HAIRLAB_REGISTER_COMMAND(info, "facts about a strand file or a capture", SetupInfo);
//
// A callback reports failure by throwing hairlab::Error; main() prints
// "hairlab <command>: error: <message>" on one line and exits 1 (usage errors exit 2).
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace hairlab {

struct CommandSpec {
  std::string name;
  std::string summary;
  std::function<void(CLI::App*)> setup;
};

std::vector<CommandSpec>& CommandRegistry();

// Parses argv (argv[0] the program) against every registered subcommand and
// runs the one named: what main() does, and what a sweep's point worker
// (cmd_sweep_worker.cc) does for each command it is sent. Returns the exit
// code: 0, 1 after printing "hairlab <command>: error: <message>", 2 for a
// usage error.
int RunCommandLine(int argc, char** argv);

struct CommandRegistrar {
  CommandRegistrar(const char* name, const char* summary, std::function<void(CLI::App*)> setup) {
    CommandRegistry().push_back({name, summary, std::move(setup)});
  }
};

// Options every pipeline-running command shares: --config FILE (repeatable),
// --set dotted.key=value (repeatable), --threads N, --quiet.
struct CommonArgs {
  std::vector<std::string> config_files;
  std::vector<std::string> sets;
  int threads = 0;  // 0 = all cores
  bool quiet = false;
};
void AddCommonArgs(CLI::App* app, CommonArgs* args, bool with_options = true);
// Applies --threads and --quiet; call first in a callback.
void ApplyCommonArgs(const CommonArgs& args);

}  // namespace hairlab

#define HAIRLAB_REGISTER_COMMAND(name, summary, setup) \
  static ::hairlab::CommandRegistrar hairlab_command_##name(#name, summary, setup)
