// `hairlab import iai --recording DIR[:SENSOR[:FRAME]] ... --out CAPTURE [--capture-id ID]`:
// iai_kinect2 recordings into a capture folder (core/iai_import.h). Several
// recordings form one multi-sensor capture; the first is the reference sensor.
#include <memory>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/iai_import.h"
#include "core/log.h"
#include "experiments/command.h"

namespace hairlab {
namespace {

struct ImportIaiArgs {
  std::vector<std::string> recordings;
  std::string out;
  std::string capture_id;
  CommonArgs common;
};

IaiRecording ParseRecording(const std::string& spec) {
  // DIR[:SENSOR[:FRAME]]
  IaiRecording r;
  const size_t a = spec.find(':');
  r.dir = spec.substr(0, a);
  if (a != std::string::npos) {
    const size_t b = spec.find(':', a + 1);
    r.sensor_name = spec.substr(a + 1, b == std::string::npos ? std::string::npos : b - a - 1);
    if (b != std::string::npos) r.frame = spec.substr(b + 1);
  }
  HAIRLAB_CHECK(!r.dir.empty(), "--recording '", spec, "': expected DIR[:SENSOR[:FRAME]]");
  HAIRLAB_CHECK(!r.frame.empty(), "--recording '", spec, "': empty FRAME");
  return r;
}

void RunImportIai(const ImportIaiArgs& args) {
  ApplyCommonArgs(args.common);
  IaiImportOptions options;
  for (const auto& spec : args.recordings) options.recordings.push_back(ParseRecording(spec));
  options.capture_id = args.capture_id;
  const CaptureInfo info = ImportIai(options, args.out);
  std::string sensors;
  for (const auto& s : info.sensors) sensors += (sensors.empty() ? "" : ", ") + s.name;
  LogInfo("imported ", info.sensors.size(), " sensor(s) (", sensors, ") into ", args.out,
          " (capture_id ", info.capture_id, ")");
}

void SetupImport(CLI::App* app) {
  app->require_subcommand(1);
  CLI::App* iai = app->add_subcommand(
      "iai", "an iai_kinect2 recording (calib_*.yaml + NNNN_sync_{depth,ir,color}.png)");
  auto args = std::make_shared<ImportIaiArgs>();
  iai->add_option("--recording", args->recordings,
                  "DIR[:SENSOR[:FRAME]]: a recording folder, the sensor's name in the capture "
                  "(default kinect<i>) and the frame (default 0000); repeat for more sensors, "
                  "the first is the reference")
      ->required();
  iai->add_option("--out", args->out, "the capture folder to write")->required();
  iai->add_option("--capture-id", args->capture_id,
                  "capture id (default: derived from a hash of the input files)");
  AddCommonArgs(iai, &args->common, /*with_options=*/false);
  iai->callback([args] { RunImportIai(*args); });
}

}  // namespace
}  // namespace hairlab

HAIRLAB_REGISTER_COMMAND(import, "turn a real recording into a capture folder",
                         hairlab::SetupImport);
