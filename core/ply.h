// The PLY format's header and values, shared by the strand reader
// (core/hair_io.h: the `element strand` convention) and the head-mesh reader
// (sim/mesh.h: vertices and faces). One parser, so both give the same errors
// for the same broken file: each names the file, the header line and what
// was expected.
//
// What it covers: ascii, binary_little_endian and binary_big_endian; the
// eight scalar types under both their names ("uchar" and "uint8", ...);
// list properties; comment and obj_info lines. What a reader does with the
// elements is its own business.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace hairlab {

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };
enum class PlyFormat { kAscii, kBinaryLe, kBinaryBe };

size_t PlyTypeSize(PlyType t);
bool IsIntegerPlyType(PlyType t);
// "uchar" or "uint8" -> kUint8, ...; false for an unknown name.
bool ParsePlyType(std::string_view name, PlyType* t);
// The value of type t stored at p, byte-swapped when swap (file and host
// endianness differ).
double LoadPlyValue(PlyType t, const char* p, bool swap);

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;  // a list's item type
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;
  size_t offset = 0;  // bytes into a fixed-size binary row
};

struct PlyElement {
  std::string name;
  int64_t count = 0;
  std::vector<PlyProperty> props;
  bool fixed = true;  // no list properties: binary rows of `stride` bytes
  size_t stride = 0;
  // Index of the property called n, or -1.
  int Find(std::string_view n) const;
};

struct PlyHeader {
  PlyFormat format = PlyFormat::kAscii;
  std::vector<PlyElement> elements;
  size_t data_start = 0;  // byte offset of the body
  // True when the binary body's byte order differs from this machine's.
  bool NeedsSwap() const;
};

// Parses the header of a whole PLY file held in `bytes`; `where` (the file's
// name) starts every error. Throws hairlab::Error for a wrong magic, a
// truncated header, unknown keywords or types, or a missing format line.
PlyHeader ParsePlyHeader(std::string_view bytes, const std::string& where);

// Throws, naming the file, when an element announces more rows than the
// body (`body_bytes`: from data_start to the end of the file) can hold at
// the fewest bytes a row takes (binary: the sizes of its scalars and list
// counts; ASCII: a digit and a separator per property). A reader calls it
// before it allocates by the counts.
void CheckPlyCountsFitBody(const PlyHeader& header, uint64_t body_bytes, const std::string& where);

// Reads a PLY body value by value, in file order, in any of the three
// formats: the simple path for readers that do not need the strand reader's
// fixed-row fast path. Throws, naming the file, when the data ends early or
// an ASCII token is not a number.
class PlyValueReader {
 public:
  PlyValueReader(std::string_view bytes, const PlyHeader& header, std::string where);
  // The next value, read as type t. ASCII float properties parse as float, so
  // a shortest float text reads back bit-exact (no double rounding).
  double Next(PlyType t, std::string_view what);
  // True when only white space is left (ASCII) or no byte is left (binary).
  bool AtEnd();

 private:
  std::string_view bytes_;
  size_t pos_;
  PlyFormat format_;
  bool swap_;
  std::string where_;
};

}  // namespace hairlab
