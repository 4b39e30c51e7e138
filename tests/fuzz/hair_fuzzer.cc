// libFuzzer harness for the strand readers (core/hair_io.h): ReadHair on a
// file whose extension, HAIRLAB_FUZZ_EXTENSION (".hair", ".data", ".ply",
// ".bin", ".tfx"), picks the reader through the same extension registry the
// command line uses. A model that reads must also pass HairModel::Validate,
// survive the statistics `hairlab info` prints, and round-trip through
// the cyHair writer and reader with every point.
#include <cstdlib>
#include <string>

#include "core/error.h"
#include "core/hair.h"
#include "core/hair_io.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace hairlab;
  const auto path = fuzz::WriteInputWithExtension(data, size);
  HairModel hair;
  try {
    hair = ReadHair(path);
  } catch (const Error&) {
    return 0;
  }
  // What the reader returned is a well-formed model: anything else is a
  // reader bug, not bad input.
  try {
    hair.Validate(path.string());
  } catch (const Error&) {
    std::abort();
  }
  const HairStats stats = ComputeHairStats(hair);
  (void)stats;
  if (hair.NumPoints() == 0) return 0;
  const auto out = path.parent_path() / "output.hair";
  try {
    WriteHair(out, hair);
  } catch (const Error&) {
    return 0;  // cyHair refuses strands of more than 65536 points.
  }
  // Written by hairlab, it reads back with every point (empty strands dropped).
  try {
    if (ReadHair(out).NumPoints() != hair.NumPoints()) std::abort();
  } catch (const Error&) {
    std::abort();
  }
  return 0;
}
