#include "core/ply.h"

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cstring>
#include <system_error>
#include <utility>

#include "core/error.h"

namespace hairlab {
namespace {

template <class T>
T LoadSwapped(const char* p, bool swap) {
  char tmp[sizeof(T)];
  std::memcpy(tmp, p, sizeof(T));
  if (swap) std::reverse(tmp, tmp + sizeof(T));
  T v;
  std::memcpy(&v, tmp, sizeof(T));
  return v;
}

std::vector<std::string_view> SplitWords(std::string_view line) {
  std::vector<std::string_view> words;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t' && line[j] != '\r') ++j;
    if (j > i) words.push_back(line.substr(i, j - i));
    i = j;
  }
  return words;
}

bool IsSpace(char c) { return std::isspace(static_cast<unsigned char>(c)) != 0; }

}  // namespace

size_t PlyTypeSize(PlyType t) {
  switch (t) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 0;
}

bool IsIntegerPlyType(PlyType t) { return t != PlyType::kFloat32 && t != PlyType::kFloat64; }

bool ParsePlyType(std::string_view name, PlyType* t) {
  static const std::pair<std::string_view, PlyType> kTypes[] = {
      {"char", PlyType::kInt8},      {"int8", PlyType::kInt8},       {"uchar", PlyType::kUint8},
      {"uint8", PlyType::kUint8},    {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUint16},  {"uint16", PlyType::kUint16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},    {"uint", PlyType::kUint32},     {"uint32", PlyType::kUint32},
      {"float", PlyType::kFloat32},  {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64}};
  for (const auto& [n, type] : kTypes) {
    if (name == n) {
      *t = type;
      return true;
    }
  }
  return false;
}

double LoadPlyValue(PlyType t, const char* p, bool swap) {
  switch (t) {
    case PlyType::kInt8:
      return static_cast<int8_t>(*p);
    case PlyType::kUint8:
      return static_cast<uint8_t>(*p);
    case PlyType::kInt16:
      return LoadSwapped<int16_t>(p, swap);
    case PlyType::kUint16:
      return LoadSwapped<uint16_t>(p, swap);
    case PlyType::kInt32:
      return LoadSwapped<int32_t>(p, swap);
    case PlyType::kUint32:
      return LoadSwapped<uint32_t>(p, swap);
    case PlyType::kFloat32:
      return LoadSwapped<float>(p, swap);
    case PlyType::kFloat64:
      return LoadSwapped<double>(p, swap);
  }
  return 0;
}

int PlyElement::Find(std::string_view n) const {
  for (size_t i = 0; i < props.size(); ++i)
    if (props[i].name == n) return static_cast<int>(i);
  return -1;
}

bool PlyHeader::NeedsSwap() const {
  if (format == PlyFormat::kAscii) return false;
  return (format == PlyFormat::kBinaryBe) != (std::endian::native == std::endian::big);
}

PlyHeader ParsePlyHeader(std::string_view all, const std::string& w) {
  HAIRLAB_CHECK(!all.empty(), w, ": empty file; expected a PLY file starting with \"ply\"");
  HAIRLAB_CHECK(all.starts_with("ply\n") || all.starts_with("ply\r\n"), w,
                ": wrong magic; expected a PLY file starting with the line \"ply\"");
  PlyHeader hdr;
  bool have_format = false;
  size_t pos = all.find('\n') + 1;
  int line_no = 1;
  while (true) {
    const size_t eol = all.find('\n', pos);
    HAIRLAB_CHECK(eol != std::string_view::npos, w,
                  ": truncated PLY header (no \"end_header\" line)");
    const std::string_view line = all.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    const std::vector<std::string_view> words = SplitWords(line);
    if (words.empty()) continue;
    auto bad = [&](std::string_view what) {
      Fail(w, ": PLY header line ", line_no, " \"", line, "\": ", what);
    };
    if (words[0] == "end_header") break;
    if (words[0] == "comment" || words[0] == "obj_info") continue;
    if (words[0] == "format") {
      if (words.size() != 3)
        bad("expected \"format <ascii|binary_little_endian|binary_big_endian> 1.0\"");
      if (words[1] == "ascii")
        hdr.format = PlyFormat::kAscii;
      else if (words[1] == "binary_little_endian")
        hdr.format = PlyFormat::kBinaryLe;
      else if (words[1] == "binary_big_endian")
        hdr.format = PlyFormat::kBinaryBe;
      else
        bad("unknown format (expected ascii, binary_little_endian or binary_big_endian)");
      have_format = true;
    } else if (words[0] == "element") {
      if (words.size() != 3) bad("expected \"element <name> <count>\"");
      PlyElement e;
      e.name = std::string(words[1]);
      auto res = std::from_chars(words[2].data(), words[2].data() + words[2].size(), e.count);
      if (res.ec != std::errc() || res.ptr != words[2].data() + words[2].size() || e.count < 0)
        bad("expected a non-negative element count");
      hdr.elements.push_back(std::move(e));
    } else if (words[0] == "property") {
      if (hdr.elements.empty()) bad("property before any element");
      PlyProperty p;
      if (words.size() == 5 && words[1] == "list") {
        p.is_list = true;
        if (!ParsePlyType(words[2], &p.count_type) || !IsIntegerPlyType(p.count_type))
          bad("expected an integer list count type");
        if (!ParsePlyType(words[3], &p.type)) bad("unknown property type");
        p.name = std::string(words[4]);
      } else if (words.size() == 3) {
        if (!ParsePlyType(words[1], &p.type)) bad("unknown property type");
        p.name = std::string(words[2]);
      } else {
        bad("expected \"property <type> <name>\" or \"property list <type> <type> <name>\"");
      }
      hdr.elements.back().props.push_back(std::move(p));
    } else {
      bad("unknown header keyword");
    }
  }
  HAIRLAB_CHECK(have_format, w, ": PLY header has no \"format\" line");
  hdr.data_start = pos;
  for (PlyElement& e : hdr.elements) {
    size_t off = 0;
    for (PlyProperty& p : e.props) {
      if (p.is_list) e.fixed = false;
      p.offset = off;
      off += PlyTypeSize(p.type);
    }
    e.stride = off;
  }
  return hdr;
}

void CheckPlyCountsFitBody(const PlyHeader& header, uint64_t body_bytes, const std::string& w) {
  for (const PlyElement& e : header.elements) {
    uint64_t min_row = 0;
    for (const PlyProperty& p : e.props)
      min_row += header.format == PlyFormat::kAscii
                     ? 2
                     : PlyTypeSize(p.is_list ? p.count_type : p.type);
    HAIRLAB_CHECK(min_row == 0 || static_cast<uint64_t>(e.count) <= body_bytes / min_row, w,
                  ": truncated file: element ", e.name, " announces ", e.count,
                  " rows, more than the ", body_bytes, " bytes of data can hold");
  }
}

PlyValueReader::PlyValueReader(std::string_view bytes, const PlyHeader& header, std::string where)
    : bytes_(bytes),
      pos_(header.data_start),
      format_(header.format),
      swap_(header.NeedsSwap()),
      where_(std::move(where)) {}

double PlyValueReader::Next(PlyType t, std::string_view what) {
  if (format_ != PlyFormat::kAscii) {
    const size_t size = PlyTypeSize(t);
    if (pos_ > bytes_.size() || size > bytes_.size() - pos_)
      Fail(where_, ": truncated PLY data: expected ", what, " at byte ", pos_,
           " but the file ended");
    const double v = LoadPlyValue(t, bytes_.data() + pos_, swap_);
    pos_ += size;
    return v;
  }
  const char* p = bytes_.data() + pos_;
  const char* end = bytes_.data() + bytes_.size();
  while (p < end && IsSpace(*p)) ++p;
  HAIRLAB_CHECK(p < end, where_, ": truncated PLY data: expected ", what, " but the file ended");
  double v = 0;
  std::from_chars_result res;
  if (t == PlyType::kFloat32) {
    float f = 0;
    res = std::from_chars(p, end, f);
    v = f;
  } else {
    res = std::from_chars(p, end, v);
  }
  if (res.ec == std::errc::result_out_of_range)
    Fail(where_, ": PLY value \"", std::string_view(p, std::min<size_t>(end - p, 20)), "\" for ",
         what, " is out of range; expected a finite number");
  if (res.ec != std::errc() || (res.ptr < end && !IsSpace(*res.ptr))) {
    size_t n = 0;
    while (p + n < end && n < 20 && !IsSpace(p[n])) ++n;
    Fail(where_, ": PLY value \"", std::string_view(p, n), "\" for ", what, " is not a number");
  }
  pos_ = static_cast<size_t>(res.ptr - bytes_.data());
  return v;
}

bool PlyValueReader::AtEnd() {
  if (format_ != PlyFormat::kAscii) return pos_ >= bytes_.size();
  while (pos_ < bytes_.size() && IsSpace(bytes_[pos_])) ++pos_;
  return pos_ >= bytes_.size();
}

}  // namespace hairlab
