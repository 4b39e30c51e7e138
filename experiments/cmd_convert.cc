// `hairlab convert IN OUT [--in-units U] [--out-units U] [--ply-ascii]`: a
// strand file from one format into another, each chosen by its extension
// (core/hair_io.h). The formats carry no units, so the caller says what one
// unit of each file is (m, cm or mm; metres by default).
#include <cctype>
#include <filesystem>
#include <memory>
#include <string>

#include "core/error.h"
#include "core/hair.h"
#include "core/hair_io.h"
#include "core/log.h"
#include "core/units.h"
#include "experiments/command.h"

namespace hairlab {
namespace {

struct ConvertArgs {
  std::string in;
  std::string out;
  std::string in_units = "m";
  std::string out_units = "m";
  bool ply_ascii = false;
  CommonArgs common;
};

void RunConvert(const ConvertArgs& args) {
  ApplyCommonArgs(args.common);
  const double in_mpu = MetresPerUnit(args.in_units, "--in-units");
  HairWriteOptions options;
  options.metres_per_unit = MetresPerUnit(args.out_units, "--out-units");
  options.ply_ascii = args.ply_ascii;
  // Refuse an unwritable OUT before reading IN (a large IN takes a while).
  std::string ext = std::filesystem::path(args.out).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  bool writable = false;
  for (const HairFormatInfo& f : HairFormats()) writable |= f.can_write && f.extension == ext;
  if (!writable) WriteHair(args.out, HairModel(), options);  // throws the registry's error
  const HairModel hair = ReadHair(args.in, in_mpu);
  WriteHair(args.out, hair, options);
  LogInfo("converted ", hair.NumStrands(), " strands, ", hair.NumPoints(), " points: ", args.in,
          " (", args.in_units, ") -> ", args.out, " (", args.out_units, ")");
}

std::string FormatHelp() {
  std::string s = "Formats (by extension):";
  for (const HairFormatInfo& f : HairFormats()) {
    s += StrCat("\n  ", f.extension, "  ", f.description, " (",
                f.can_read && f.can_write ? "read, write"
                : f.can_read              ? "read"
                                          : "write",
                ")");
  }
  return s;
}

void SetupConvert(CLI::App* app) {
  auto args = std::make_shared<ConvertArgs>();
  app->add_option("in", args->in, "strand file to read")->required();
  app->add_option("out", args->out, "strand file to write (written atomically)")->required();
  app->add_option("--in-units", args->in_units, "what one unit of IN is: m, cm or mm")
      ->capture_default_str();
  app->add_option("--out-units", args->out_units, "what one unit of OUT is: m, cm or mm")
      ->capture_default_str();
  app->add_flag("--ply-ascii", args->ply_ascii,
                "write PLY as ASCII (default binary little-endian)");
  AddCommonArgs(app, &args->common, /*with_options=*/false);
  app->footer(FormatHelp());
  app->callback([args] { RunConvert(*args); });
}

}  // namespace
}  // namespace hairlab

HAIRLAB_REGISTER_COMMAND(convert, "convert a strand file between formats and units",
                         hairlab::SetupConvert);
