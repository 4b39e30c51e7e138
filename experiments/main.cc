// hairlab: one executable, subcommands registered by experiments/cmd_*.cc.
#include <algorithm>
#include <cstdio>
#include <exception>
#include <string>

#include "core/error.h"
#include "experiments/command.h"

int main(int argc, char** argv) {
  CLI::App app{
      "hairlab: hair capture with Kinect v2 sensors, as a research harness with synthetic "
      "ground truth (simulate, reconstruct, evaluate, sweep)."};
  app.require_subcommand(1);
  app.set_version_flag("--version", "hairlab 0.1");

  auto& registry = hairlab::CommandRegistry();
  std::sort(registry.begin(), registry.end(),
            [](const auto& a, const auto& b) { return a.name < b.name; });
  for (const auto& spec : registry) spec.setup(app.add_subcommand(spec.name, spec.summary));

  std::string command = "hairlab";
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const hairlab::Error& e) {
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
