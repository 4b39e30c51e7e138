#include "experiments/command.h"

#include <algorithm>
#include <cstdio>
#include <exception>
#include <string>

#include "core/error.h"
#include "core/log.h"
#include "core/parallel.h"
#include "core/progress.h"

namespace hairlab {

std::vector<CommandSpec>& CommandRegistry() {
  static std::vector<CommandSpec> registry;
  return registry;
}

int RunCommandLine(int argc, char** argv) {
  CLI::App app{
      "hairlab: hair capture with Kinect v2 sensors, as a research harness with synthetic "
      "ground truth (simulate, reconstruct, evaluate, sweep)."};
  app.require_subcommand(1);
  app.set_version_flag("--version", "hairlab 0.1");

  auto& registry = CommandRegistry();
  std::sort(registry.begin(), registry.end(),
            [](const auto& a, const auto& b) { return a.name < b.name; });
  for (const auto& spec : registry) spec.setup(app.add_subcommand(spec.name, spec.summary));

  std::string command = "hairlab";
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const Error& e) {
    // Callbacks run inside parse(); name the subcommand in the message.
    for (auto* sub : app.get_subcommands()) command = "hairlab " + sub->get_name();
    std::fprintf(stderr, "%s: error: %s\n", command.c_str(), e.what());
    return 1;
  } catch (const std::exception& e) {
    for (auto* sub : app.get_subcommands()) command = "hairlab " + sub->get_name();
    std::fprintf(stderr, "%s: internal error: %s\n", command.c_str(), e.what());
    return 1;
  }
  return 0;
}

void AddCommonArgs(CLI::App* app, CommonArgs* args, bool with_options) {
  if (with_options) {
    app->add_option("--config", args->config_files,
                    "JSON file of options (repeatable; later files win)");
    app->add_option("--set", args->sets,
                    "override one option: dotted.key=value (repeatable; after --config)");
  }
  app->add_option("--threads", args->threads, "worker threads (0 = all cores)")
      ->check(CLI::Range(0, 1024));
  app->add_flag("--quiet", args->quiet, "no progress bars, warnings only");
}

void ApplyCommonArgs(const CommonArgs& args) {
  SetThreadCount(args.threads);
  if (args.quiet) {
    SetProgressEnabled(false);
    SetLogLevel(LogLevel::kWarning);
  }
}

}  // namespace hairlab
