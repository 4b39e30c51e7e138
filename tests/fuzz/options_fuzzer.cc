// libFuzzer harness for the options loaders (core/options.h) on two option
// trees the commands resolve: `evaluate` (eval/evaluate.h) and the
// simulator's scene (sim/scene.h), which between them hold every field type
// the loader knows (bool, integers, floating point, strings, lists of
// scalars and of structs, fixed-size arrays, nested sections). The
// reconstruct tree goes through the same loader; it is left out so that the
// fuzz build needs no recon (the largest library to instrument).
//
// Input: a --config JSON file, then optionally a line "--" and one --set
// assignment ("dotted.key=value") per line. Each tree resolves them as the
// commands do (ResolveOptions: config, sets, Check). Options that resolve
// must write back (the config.json a reconstruction folder keeps) and load
// again from that JSON to the same values and pass Check: every resolved
// config is re-runnable with --config.
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "core/error.h"
#include "core/options.h"
#include "eval/evaluate.h"
#include "sim/scene.h"
#include "tests/fuzz/fuzz_input.h"

namespace {

using namespace hairlab;

template <class T>
void Resolve(const std::string& config, const std::vector<std::string>& sets) {
  T options;
  try {
    ResolveOptions(&options, {config}, sets);
  } catch (const Error&) {
    return;
  }
  const Json written = OptionsToJson(options);
  T reread;
  try {
    OptionsFromJson(written, &reread, "config.json (written back)");
    CheckOptions(reread);
  } catch (const Error&) {
    std::abort();
  }
  if (OptionsToJson(reread) != written) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text = fuzz::AsText(data, size);
  const size_t cut = text.find("\n--\n");
  const std::string_view config = text.substr(0, cut);
  std::vector<std::string> sets;
  if (cut != std::string_view::npos) {
    std::string_view rest = text.substr(cut + 4);
    while (!rest.empty()) {
      const size_t eol = rest.find('\n');
      sets.emplace_back(rest.substr(0, eol));
      rest = eol == std::string_view::npos ? std::string_view() : rest.substr(eol + 1);
    }
  }
  const auto path = fuzz::WriteInput(reinterpret_cast<const uint8_t*>(config.data()),
                                     config.size(), "config.json");
  Resolve<EvaluateOptions>(path.string(), sets);
  Resolve<SceneOptions>(path.string(), sets);
  return 0;
}
