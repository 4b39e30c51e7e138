// Strand file formats, through one registry chosen by the file's extension.
//
//   .hair  cyHair binary                    read, write
//   .data  USC-HairSalon                    read, write
//   .ply   PLY strands, ASCII or binary,    read, write (binary by default)
//          `element strand (nsegs)` plus `element vertex`, vertex colors kept
//   .bin   CT2Hair (7 floats a point)       read
//   .tfx   AMD TressFX v3 and v4 (binary)   read
//          AMD TressFX text v2              read, write (told apart by content)
//   .obj   polylines ("l" records)          write
//   .usda  USD BasisCurves (linear)         write
//
// The formats carry no units: `metres_per_unit` says what one file unit is
// (0.001 for a file in millimetres, as from `--units mm`). A model read is in
// metres; a model written is scaled to the file's unit.
//
// Every reader validates what it reads (magic, counts against file size, finite
// coordinates) and throws Error naming the file and what was expected.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/hair.h"

namespace hairlab {

struct HairFormatInfo {
  std::string extension;  // with the dot, lower case: ".hair"
  std::string description;
  bool can_read = false;
  bool can_write = false;
};
const std::vector<HairFormatInfo>& HairFormats();

struct HairWriteOptions {
  double metres_per_unit = 1.0;
  bool ply_ascii = false;  // PLY: ASCII instead of binary little-endian
};

HairModel ReadHair(const std::filesystem::path& path, double metres_per_unit = 1.0);
// Writes atomically (temporary name, then rename).
void WriteHair(const std::filesystem::path& path, const HairModel& hair,
               const HairWriteOptions& options = {});

}  // namespace hairlab
