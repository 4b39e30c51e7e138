#include "experiments/command.h"

#include "core/log.h"
#include "core/parallel.h"
#include "core/progress.h"

namespace hairlab {

std::vector<CommandSpec>& CommandRegistry() {
  static std::vector<CommandSpec> registry;
  return registry;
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
