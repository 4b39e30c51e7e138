// `hairlab calibrate --board 5x7x0.030 --captures DIR/00 DIR/01 ... --out RIG.json`:
// rig calibration from captures of a checkerboard (calib/rig_calibration.h).
// Writes a rig in the schema of core/sensor.h (world_from_depth,
// depth_offset_mm, color_from_depth per sensor) with a "report" of the
// residuals, and prints the reprojection errors per sensor and view.
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/json_io.h"
#include "core/log.h"
#include "core/options.h"
#include "core/sensor.h"
#include "experiments/command.h"
#include "calib/rig_calibration.h"

namespace hairlab {
namespace {

struct CalibrateArgs {
  std::string board = "5x7x0.030";
  std::vector<std::string> captures;
  std::string out;
  bool print_options = false;
  CommonArgs common;
};

void RunCalibrate(const CalibrateArgs& args) {
  ApplyCommonArgs(args.common);
  CalibrationOptions options;
  ResolveOptions(&options, args.common.config_files, args.common.sets);
  if (args.print_options) {
    std::cout << OptionsToJson(options).dump(2) << "\n";
    return;
  }
  const BoardSpec board = ParseBoardSpec(args.board);
  HAIRLAB_CHECK(!args.captures.empty(), "--captures: give at least one capture folder");
  HAIRLAB_CHECK(!args.out.empty(), "--out: give the rig file to write");
  std::vector<std::filesystem::path> dirs;
  for (const auto& c : args.captures) {
    HAIRLAB_CHECK(std::filesystem::is_directory(c), "--captures: ", c, " is not a folder");
    dirs.emplace_back(c);
  }
  const std::filesystem::path out(args.out);
  const auto parent = out.has_parent_path() ? out.parent_path() : std::filesystem::path(".");
  HAIRLAB_CHECK(std::filesystem::is_directory(parent), "--out: the folder ", parent.string(),
                " does not exist");
  const CalibrationResult result = CalibrateRigFromCaptures(dirs, board, options);
  Json report = result.summary.ToJson();
  report["board"] = board.Name();
  report["options"] = OptionsToJson(options);
  WriteRigPoses(out, result.rig, report);
  std::cout << result.summary.FullReport();
  LogInfo("wrote ", out.string());
}

void SetupCalibrate(CLI::App* app) {
  auto args = std::make_shared<CalibrateArgs>();
  app->add_option("--board", args->board,
                  "inner corners per row x per column x square metres (iai_kinect2 names)")
      ->capture_default_str();
  app->add_option("--captures", args->captures, "capture folders, one board pose each")
      ->expected(1, -1);
  app->add_option("--out", args->out, "rig file to write (JSON, atomically)");
  app->add_flag("--print-options", args->print_options, "print the resolved options and exit");
  AddCommonArgs(app, &args->common);
  app->callback([args] { RunCalibrate(*args); });
}

}  // namespace

HAIRLAB_REGISTER_COMMAND(calibrate,
                         "rig calibration from captures of a checkerboard (writes a rig.json)",
                         SetupCalibrate);

}  // namespace hairlab
