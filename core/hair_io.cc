#include "core/hair_io.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <string_view>

#include "core/error.h"
#include "core/fs.h"
#include "core/parallel.h"
#include "core/ply.h"

// The binary formats are little-endian; the readers memcpy file bytes straight
// into the point arrays, which is only right on a little-endian host.
static_assert(std::endian::native == std::endian::little, "hairlab assumes a little-endian host");
static_assert(sizeof(Eigen::Vector3f) == 12, "points must be tightly packed float3");

namespace hairlab {
namespace {

// memcpy that accepts n == 0 with a null pointer (an empty model's
// vector::data()), which plain memcpy does not allow (UBSan flags it).
inline void CopyBytes(void* dst, const void* src, size_t n) {
  if (n > 0) std::memcpy(dst, src, n);
}

// ---------------------------------------------------------------- helpers --

// A read-only memory map of a whole file. Reading a 120 MB strand file through
// read() costs a zero-filled anonymous buffer (page faults, memset) plus a
// copy; the map hands the page cache to the parser directly, so the only
// copy is the one into the point array. hairlab replaces files by rename,
// never in place, so a mapped file is not truncated under the reader.
class MappedFile {
 public:
  explicit MappedFile(const std::filesystem::path& path) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
      const int err = errno;
      if (err == ENOENT) Fail(path.string(), ": no such file");
      Fail(path.string(), ": cannot open for reading: ", std::strerror(err));
    }
    struct stat st;
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd);
      Fail(path.string(), ": not a regular file; expected a strand file");
    }
    size_ = static_cast<size_t>(st.st_size);
    if (size_ > 0) {
      void* p = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
      if (p == MAP_FAILED) {
        const int err = errno;
        ::close(fd);
        Fail(path.string(), ": cannot map the file for reading: ", std::strerror(err));
      }
      data_ = static_cast<const char*>(p);
      ::madvise(p, size_, MADV_SEQUENTIAL);
    }
    ::close(fd);
  }
  ~MappedFile() {
    if (data_ != nullptr) ::munmap(const_cast<char*>(data_), size_);
  }
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  std::string_view view() const {
    return data_ ? std::string_view(data_, size_) : std::string_view();
  }

 private:
  const char* data_ = nullptr;
  size_t size_ = 0;
};

// A file's bytes with bounds-checked, alignment-safe loads (memcpy, never a
// reinterpret_cast: the suite runs under UBSan).
class Bytes {
 public:
  Bytes(std::string_view data, std::string where) : data_(data), where_(std::move(where)) {}
  size_t size() const { return data_.size(); }
  const char* ptr(size_t at) const { return data_.data() + at; }
  const std::string& where() const { return where_; }

  // Throws unless [at, at + n) lies in the file; `what...` (streamed into the
  // message) is only formatted on failure, as this runs once per strand.
  template <class... What>
  void Need(uint64_t at, uint64_t n, const What&... what) const {
    if (at > data_.size() || n > data_.size() - at) {
      Fail(where_, ": truncated file: expected ", n, " bytes of ", what..., " at byte ", at,
           ", but the file has ", data_.size(), " bytes");
    }
  }
  template <class T, class... What>
  T Get(uint64_t at, const What&... what) const {
    Need(at, sizeof(T), what...);
    T v;
    CopyBytes(&v, data_.data() + at, sizeof(T));
    return v;
  }
  // Exact-size formats: bytes past the data are an error (a wrong format or a
  // corrupt file, not something to ignore silently).
  void ExpectEnd(uint64_t at, std::string_view format) const {
    if (at != data_.size()) {
      Fail(where_, ": ", data_.size() - at, " unexpected trailing bytes after the ", format,
           " data (expected the file to end at byte ", at, ")");
    }
  }

 private:
  std::string_view data_;
  std::string where_;
};

// Large arrays are filled once, right after allocation. With transparent huge
// pages in "madvise" mode (Debian's default), asking for them cuts the page
// faults of a 120 MB array 512-fold; on a loaded VM those faults were half the
// read time.
void AdviseHugePages(const void* p, size_t bytes) {
#ifdef MADV_HUGEPAGE
  constexpr uintptr_t kHuge = uintptr_t{2} << 20;
  if (bytes < 2 * kHuge) return;
  const uintptr_t begin = (reinterpret_cast<uintptr_t>(p) + kHuge - 1) & ~(kHuge - 1);
  const uintptr_t end = (reinterpret_cast<uintptr_t>(p) + bytes) & ~(kHuge - 1);
  if (end > begin) ::madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#else
  (void)p;
  (void)bytes;
#endif
}

// The bytes of a file to write: an uninitialised block for the binary
// formats (every byte is written; no memset of 120 MB first), or text.
class OutBuffer {
 public:
  explicit OutBuffer(size_t n) : raw_(new char[n]), size_(n) { AdviseHugePages(raw_.get(), n); }
  explicit OutBuffer(std::string text) : text_(std::move(text)) {}
  char* data() { return raw_ ? raw_.get() : text_.data(); }
  std::string_view view() const {
    return raw_ ? std::string_view(raw_.get(), size_) : std::string_view(text_);
  }

 private:
  std::unique_ptr<char[]> raw_;
  size_t size_ = 0;
  std::string text_;
};

template <class T>
void Put(OutBuffer* buf, size_t* pos, const T& v) {
  CopyBytes(buf->data() + *pos, &v, sizeof(T));
  *pos += sizeof(T);
}

// Copies n points into the buffer, scaled by `s` (the memcpy fast path at s == 1).
void PutPoints(OutBuffer* buf, size_t* pos, const Eigen::Vector3f* p, size_t n, float s) {
  if (s == 1.0f) {
    CopyBytes(buf->data() + *pos, p, n * 12);
  } else {
    char* out = buf->data() + *pos;
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector3f q = p[i] * s;
      CopyBytes(out + 12 * i, q.data(), 12);
    }
  }
  *pos += n * 12;
}

void AppendFloat(std::string* out, float v) {
  char tmp[32];
  auto res = std::to_chars(tmp, tmp + sizeof(tmp), v);
  out->append(tmp, res.ptr);
}
void AppendInt(std::string* out, int64_t v) {
  char tmp[24];
  auto res = std::to_chars(tmp, tmp + sizeof(tmp), v);
  out->append(tmp, res.ptr);
}

// "x y z" of a point (the text formats' vertex).
void AppendXyz(std::string* out, const Eigen::Vector3f& p) {
  AppendFloat(out, p.x());
  *out += ' ';
  AppendFloat(out, p.y());
  *out += ' ';
  AppendFloat(out, p.z());
}

void CheckAllFinite(const HairModel& h, const std::string& where) {
  for (size_t k = 0; k < h.points.size(); ++k) {
    if (!h.points[k].allFinite()) {
      auto it = std::upper_bound(h.offsets.begin(), h.offsets.end(), static_cast<int64_t>(k));
      const int64_t strand = (it - h.offsets.begin()) - 1;
      Fail(where, ": point ", k, " (strand ", strand, ") has a non-finite coordinate (",
           h.points[k].x(), ", ", h.points[k].y(), ", ", h.points[k].z(),
           "); expected finite numbers");
    }
  }
}

// Strands a format with "segments = points - 1" cannot hold (no points) are
// left out when writing; returns the indices of the strands kept.
std::vector<int64_t> NonEmptyStrands(const HairModel& h) {
  std::vector<int64_t> keep;
  keep.reserve(static_cast<size_t>(h.NumStrands()));
  for (int64_t i = 0; i < h.NumStrands(); ++i)
    if (h.StrandSize(i) > 0) keep.push_back(i);
  return keep;
}

// Fills `h` from per-strand point counts (offsets and sizes only).
void SetOffsetsFromCounts(HairModel* h, const std::vector<int64_t>& counts) {
  h->offsets.resize(counts.size() + 1);
  h->offsets[0] = 0;
  for (size_t i = 0; i < counts.size(); ++i) h->offsets[i + 1] = h->offsets[i] + counts[i];
  // Eigen's default constructor leaves the floats untouched, so the pages
  // are first touched by the copy that fills them.
  h->points.resize(static_cast<size_t>(h->offsets.back()));
  AdviseHugePages(h->points.data(), h->points.size() * sizeof(Eigen::Vector3f));
}

// ------------------------------------------------------------ cyHair .hair --
// 128-byte header: "HAIR", uint32 strands, uint32 points, uint32 array flags,
// uint32 default segments, float default thickness, float default
// transparency, float3 default color, char[88] info. Then, when flagged:
// uint16 segments[strands], float3 points, float thickness[points], float
// transparency[points], float3 colors[points]. cyHair's thickness is a
// diameter: radius = thickness / 2.

constexpr size_t kHairHeaderSize = 128;
constexpr uint32_t kHairSegments = 1, kHairPoints = 2, kHairThickness = 4, kHairTransparency = 8,
                   kHairColors = 16;

HairModel ReadCyHair(const Bytes& b) {
  const std::string& w = b.where();
  HAIRLAB_CHECK(b.size() > 0, w, ": empty file; expected a cyHair .hair file (128-byte header)");
  HAIRLAB_CHECK(b.size() >= kHairHeaderSize, w, ": file has ", b.size(),
                " bytes; a cyHair .hair file needs at least its 128-byte header");
  HAIRLAB_CHECK(std::memcmp(b.ptr(0), "HAIR", 4) == 0, w,
                ": wrong magic; expected a cyHair .hair file starting with \"HAIR\"");
  const uint64_t strands = b.Get<uint32_t>(4, "strand count");
  const uint64_t npoints = b.Get<uint32_t>(8, "point count");
  const uint32_t flags = b.Get<uint32_t>(12, "array flags");
  const uint64_t default_segments = b.Get<uint32_t>(16, "default segments");
  HAIRLAB_CHECK(flags & kHairPoints, w, ": the header's array flags (", flags,
                ") have no points array (bit 1); expected one");
  HAIRLAB_CHECK(flags < 32, w, ": unknown array flags ", flags, " (expected bits 0-4 only)");
  // Expected size first, so absurd counts fail before anything is allocated.
  uint64_t expected = kHairHeaderSize;
  if (flags & kHairSegments) expected += 2 * strands;
  expected += 12 * npoints;
  if (flags & kHairThickness) expected += 4 * npoints;
  if (flags & kHairTransparency) expected += 4 * npoints;
  if (flags & kHairColors) expected += 12 * npoints;
  HAIRLAB_CHECK(b.size() >= expected, w, ": truncated file: the header announces ", strands,
                " strands and ", npoints, " points (", expected, " bytes), but the file has ",
                b.size(), " bytes");
  b.ExpectEnd(expected, "cyHair");
  // Without a segments array the strand count is bounded by nothing in the
  // file's size but this product, so it is checked before the counts exist.
  HAIRLAB_CHECK((flags & kHairSegments) || strands * (default_segments + 1) == npoints, w,
                ": the header announces ", strands, " strands of ", default_segments + 1,
                " points each (its default segments + 1), which is not its ", npoints, " points");

  HairModel h;
  std::vector<int64_t> counts(strands);
  size_t pos = kHairHeaderSize;
  if (flags & kHairSegments) {
    for (uint64_t i = 0; i < strands; ++i) {
      uint16_t s;
      CopyBytes(&s, b.ptr(pos + 2 * i), 2);
      counts[i] = static_cast<int64_t>(s) + 1;
    }
    pos += 2 * strands;
  } else {
    std::fill(counts.begin(), counts.end(), static_cast<int64_t>(default_segments) + 1);
  }
  int64_t total = 0;
  for (int64_t c : counts) total += c;
  HAIRLAB_CHECK(static_cast<uint64_t>(total) == npoints, w, ": the strands' segments add up to ",
                total, " points, but the header announces ", npoints, " points");
  SetOffsetsFromCounts(&h, counts);
  CopyBytes(static_cast<void*>(h.points.data()), b.ptr(pos), 12 * npoints);
  pos += 12 * npoints;
  if (flags & kHairThickness) {
    h.radius.resize(npoints);
    CopyBytes(h.radius.data(), b.ptr(pos), 4 * npoints);
    for (float& r : h.radius) r *= 0.5f;
    pos += 4 * npoints;
  }
  if (flags & kHairTransparency) pos += 4 * npoints;  // not kept
  if (flags & kHairColors) {
    h.colors.resize(npoints);
    CopyBytes(static_cast<void*>(h.colors.data()), b.ptr(pos), 12 * npoints);
    pos += 12 * npoints;
  }
  return h;
}

OutBuffer WriteCyHair(const HairModel& h, float s, const std::string& where) {
  const std::vector<int64_t> keep = NonEmptyStrands(h);
  int64_t npoints = 0;
  for (int64_t i : keep) {
    HAIRLAB_CHECK(h.StrandSize(i) <= 65536, where, ": strand ", i, " has ", h.StrandSize(i),
                  " points; cyHair holds at most 65536 points a strand");
    npoints += h.StrandSize(i);
  }
  HAIRLAB_CHECK(keep.size() <= 0xffffffffu && npoints <= 0xffffffffll, where,
                ": too many strands or points for cyHair's 32-bit counts");
  uint32_t flags = kHairSegments | kHairPoints;
  if (h.HasRadius()) flags |= kHairThickness;
  if (h.HasColors()) flags |= kHairColors;
  size_t total = kHairHeaderSize + 2 * keep.size() + 12 * npoints;
  if (h.HasRadius()) total += 4 * npoints;
  if (h.HasColors()) total += 12 * npoints;
  OutBuffer buf(total);
  std::memset(buf.data(), 0, kHairHeaderSize);
  size_t pos = 0;
  CopyBytes(buf.data(), "HAIR", 4);
  pos = 4;
  Put(&buf, &pos, static_cast<uint32_t>(keep.size()));
  Put(&buf, &pos, static_cast<uint32_t>(npoints));
  Put(&buf, &pos, flags);
  Put(&buf, &pos, uint32_t{0});  // default segments (unused: segments array present)
  Put(&buf, &pos, 1.0f);         // default thickness
  Put(&buf, &pos, 0.0f);         // default transparency
  Put(&buf, &pos, Eigen::Vector3f(1, 1, 1));
  static constexpr char kInfo[] = "hairlab";
  CopyBytes(buf.data() + pos, kInfo, sizeof(kInfo));
  pos = kHairHeaderSize;
  for (int64_t i : keep) Put(&buf, &pos, static_cast<uint16_t>(h.StrandSize(i) - 1));
  const bool dense = static_cast<int64_t>(keep.size()) == h.NumStrands();
  auto each_kept = [&](auto&& fn) {  // fn(first point, count)
    if (dense) {
      fn(int64_t{0}, h.NumPoints());
    } else {
      for (int64_t i : keep) fn(h.offsets[i], h.StrandSize(i));
    }
  };
  each_kept([&](int64_t o, int64_t n) { PutPoints(&buf, &pos, h.points.data() + o, n, s); });
  if (h.HasRadius()) {
    const float ds = 2.0f * std::abs(s);
    each_kept([&](int64_t o, int64_t n) {
      for (int64_t k = o; k < o + n; ++k) Put(&buf, &pos, h.radius[k] * ds);
    });
  }
  if (h.HasColors()) {
    each_kept([&](int64_t o, int64_t n) {
      CopyBytes(buf.data() + pos, h.colors.data() + o, 12 * n);
      pos += 12 * n;
    });
  }
  return buf;
}

// -------------------------------------- USC-HairSalon .data, CT2Hair .bin --
// int32 strand count; per strand int32 n, then n points of `floats_per_point`
// float32 (3 for .data: xyz; 7 for .bin: xyz plus 4 values not kept).

HairModel ReadCountedStrands(const Bytes& b, int floats_per_point, const char* format) {
  const std::string& w = b.where();
  HAIRLAB_CHECK(b.size() > 0, w, ": empty file; expected a ", format,
                " file (int32 strand count, then per strand int32 n and n points)");
  const int32_t strands = b.Get<int32_t>(0, "the strand count");
  HAIRLAB_CHECK(strands >= 0, w, ": negative strand count ", strands);
  // Every strand needs at least its 4-byte count.
  HAIRLAB_CHECK(static_cast<uint64_t>(strands) * 4 <= b.size() - 4, w, ": the header announces ",
                strands, " strands, more than the ", b.size(), "-byte file can hold");
  const uint64_t stride = 4ull * floats_per_point;
  std::vector<int64_t> counts(static_cast<size_t>(strands));
  std::vector<uint64_t> starts(static_cast<size_t>(strands));
  uint64_t pos = 4;
  for (int32_t i = 0; i < strands; ++i) {
    const int32_t n = b.Get<int32_t>(pos, "the point count of strand ", i);
    HAIRLAB_CHECK(n >= 0, w, ": strand ", i, " has a negative point count ", n);
    pos += 4;
    b.Need(pos, static_cast<uint64_t>(n) * stride, "the ", n, " points of strand ", i);
    counts[i] = n;
    starts[i] = pos;
    pos += static_cast<uint64_t>(n) * stride;
  }
  b.ExpectEnd(pos, format);
  HairModel h;
  SetOffsetsFromCounts(&h, counts);
  if (floats_per_point == 3) {
    for (int32_t i = 0; i < strands; ++i)
      CopyBytes(static_cast<void*>(h.points.data() + h.offsets[i]), b.ptr(starts[i]),
                  12 * counts[i]);
  } else {
    for (int32_t i = 0; i < strands; ++i) {
      const char* src = b.ptr(starts[i]);
      Eigen::Vector3f* dst = h.points.data() + h.offsets[i];
      for (int64_t k = 0; k < counts[i]; ++k)
        CopyBytes(static_cast<void*>(dst + k), src + k * stride, 12);
    }
  }
  return h;
}

OutBuffer WriteUscData(const HairModel& h, float s, const std::string& where) {
  HAIRLAB_CHECK(h.NumStrands() <= std::numeric_limits<int32_t>::max(), where,
                ": too many strands for the .data format's int32 count");
  OutBuffer buf(4 + 4 * h.NumStrands() + 12 * h.NumPoints());
  size_t pos = 0;
  Put(&buf, &pos, static_cast<int32_t>(h.NumStrands()));
  for (int64_t i = 0; i < h.NumStrands(); ++i) {
    const int64_t n = h.StrandSize(i);
    HAIRLAB_CHECK(n <= std::numeric_limits<int32_t>::max(), where, ": strand ", i,
                  " has too many points for .data's int32 count");
    Put(&buf, &pos, static_cast<int32_t>(n));
    PutPoints(&buf, &pos, h.points.data() + h.offsets[i], n, s);
  }
  return buf;
}

// ------------------------------------------------------------ TressFX .tfx --
// All strands have the same number of points. v3: a 296-byte header (float
// version, uint32 strands, uint32 points a strand, uint32 follow ratio, bool32
// both ends immovable, uint32 reserved[31], uint32 vertices offset at byte 144,
// ...), float3 positions. v4: a 160-byte header (float version, uint32
// strands, uint32 points a strand, uint32 offsets of positions, strand UVs,
// vertex UVs, strand thickness, vertex colors, uint32 reserved[32]), float4
// positions (w is the inverse mass, not kept) and optional float4 colors.

HairModel ReadTressFx(const Bytes& b) {
  const std::string& w = b.where();
  HAIRLAB_CHECK(b.size() > 0, w, ": empty file; expected an AMD TressFX .tfx file");
  const float version = b.Get<float>(0, "the TressFX version");
  HAIRLAB_CHECK(std::isfinite(version) && version >= 3.0f && version < 5.0f, w,
                ": wrong magic: expected a TressFX version 3 or 4 float at byte 0, got ", version);
  const bool v4 = version >= 4.0f;
  const uint64_t header = v4 ? 160 : 296;
  HAIRLAB_CHECK(b.size() >= header, w, ": file has ", b.size(), " bytes; a TressFX v", v4 ? 4 : 3,
                " file needs its ", header, "-byte header");
  const uint64_t strands = b.Get<uint32_t>(4, "strand count");
  const uint64_t per_strand = b.Get<uint32_t>(8, "points per strand");
  const uint64_t offset = b.Get<uint32_t>(v4 ? 12 : 144, "the vertex position offset");
  const uint64_t stride = v4 ? 16 : 12;
  HAIRLAB_CHECK(strands == 0 || per_strand >= 1, w, ": zero points per strand");
  HAIRLAB_CHECK(offset >= header, w, ": vertex positions at byte ", offset,
                " overlap the header (expected an offset of at least ", header, ")");
  const uint64_t npoints = strands * per_strand;  // both < 2^32: no overflow
  HAIRLAB_CHECK(npoints <= b.size() / stride, w, ": truncated file: the header announces ", strands,
                " strands of ", per_strand, " points, more than the ", b.size(),
                "-byte file can hold");
  b.Need(offset, npoints * stride, "vertex positions");
  HairModel h;
  std::vector<int64_t> counts(strands, static_cast<int64_t>(per_strand));
  SetOffsetsFromCounts(&h, counts);
  const char* src = b.ptr(offset);
  if (stride == 12) {
    CopyBytes(static_cast<void*>(h.points.data()), src, 12 * npoints);
  } else {
    for (uint64_t k = 0; k < npoints; ++k)
      CopyBytes(static_cast<void*>(h.points.data() + k), src + k * stride, 12);
  }
  if (v4) {
    const uint64_t color_offset = b.Get<uint32_t>(28, "the vertex color offset");
    if (color_offset != 0) {
      HAIRLAB_CHECK(color_offset >= header, w, ": vertex colors at byte ", color_offset,
                    " overlap the header");
      b.Need(color_offset, npoints * 16, "vertex colors");
      h.colors.resize(npoints);
      const char* c = b.ptr(color_offset);
      for (uint64_t k = 0; k < npoints; ++k)
        CopyBytes(static_cast<void*>(h.colors.data() + k), c + k * 16, 12);
    }
  }
  return h;
}

// ------------------------------------------------------ TressFX text v2 --
// AMD TressFX's text format (version 2.0): `key value` header lines
// (`version 2.0`, `scale s`, `rotation rx ry rz`, `translation tx ty tz`,
// `numStrands n`, `maxNumVerticesInStrand k`, and keys hairlab does not use,
// such as `numFollowHairsPerGuideHair` or `is sorted 1`), then per strand a
// line `strand i numVerts k [texcoord u v]` and k lines `x y z`. The point
// count may differ between strands. The file's scale and translation are
// applied (p' = scale * p + translation); a non-zero rotation is refused, as
// TressFX's text loaders disagree on its unit and order. A complete file ends
// with a newline, so any truncation, even inside the last number, is an error.

// True when the bytes start (after blanks) with the word "version": the text
// format. Binary .tfx files start with a little-endian float version.
bool LooksLikeTressFxText(const Bytes& b) {
  size_t i = 0;
  if (b.size() >= 3 && std::memcmp(b.ptr(0), "\xEF\xBB\xBF", 3) == 0) i = 3;  // UTF-8 BOM
  while (i < b.size() && (*b.ptr(i) == ' ' || *b.ptr(i) == '\t' || *b.ptr(i) == '\r' ||
                          *b.ptr(i) == '\n'))
    ++i;
  constexpr std::string_view kWord = "version";
  return b.size() - i > kWord.size() && std::string_view(b.ptr(i), kWord.size()) == kWord &&
         (*b.ptr(i + kWord.size()) == ' ' || *b.ptr(i + kWord.size()) == '\t');
}

// Lines of a text file with their 1-based numbers; tokens split on blanks.
class TextLines {
 public:
  TextLines(std::string_view text, const std::string& where) : text_(text), where_(where) {}
  // The next non-blank line's tokens; false at the end of the file.
  bool Next(std::vector<std::string_view>* tok) {
    while (pos_ < text_.size()) {
      size_t end = text_.find('\n', pos_);
      if (end == std::string_view::npos &&
          text_.find_first_not_of(" \t\r", pos_) == std::string_view::npos)
        return false;  // blanks after the last newline
      HAIRLAB_CHECK(end != std::string_view::npos, where_, ":", line_ + 1,
                    ": truncated file: the last line has no newline (a complete TressFX text "
                    "file ends with one)");
      const std::string_view line = text_.substr(pos_, end - pos_);
      pos_ = end + 1;
      ++line_;
      tok->clear();
      size_t i = 0;
      while (i < line.size()) {
        while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
        size_t j = i;
        while (j < line.size() && line[j] != ' ' && line[j] != '\t' && line[j] != '\r') ++j;
        if (j > i) tok->push_back(line.substr(i, j - i));
        i = j;
      }
      if (!tok->empty()) return true;
    }
    return false;
  }
  int64_t line() const { return line_; }

 private:
  std::string_view text_;
  const std::string& where_;
  size_t pos_ = 0;
  int64_t line_ = 0;
};

template <class T>
bool ParseNumber(std::string_view s, T* out) {
  const char* begin = s.data();
  const char* end = s.data() + s.size();
  if (begin != end && *begin == '+') ++begin;
  const auto res = std::from_chars(begin, end, *out);
  return res.ec == std::errc() && res.ptr == end;
}

HairModel ReadTressFxText(const Bytes& b) {
  const std::string& w = b.where();
  TextLines lines(std::string_view(b.ptr(0), b.size()), w);
  std::vector<std::string_view> tok;
  auto at = [&] { return StrCat(w, ":", lines.line(), ": "); };
  auto number = [&](std::string_view s, const char* what) {
    float v = 0;
    HAIRLAB_CHECK(ParseNumber(s, &v), at(), "expected a number for ", what, ", got '", s, "'");
    HAIRLAB_CHECK(std::isfinite(v), at(), what, " is not finite ('", s, "')");
    return v;
  };
  auto count = [&](std::string_view s, const char* what, int64_t max) {
    int64_t v = -1;
    HAIRLAB_CHECK(ParseNumber(s, &v) && v >= 0 && v <= max, at(), "expected a count from 0 to ",
                  max, " for ", what, ", got '", s, "'");
    return v;
  };
  // Header.
  bool have_version = false, have_strands = false, in_strands = false;
  int64_t num_strands = 0, max_verts = -1;
  float scale = 1.0f;
  Eigen::Vector3f translation = Eigen::Vector3f::Zero();
  while (lines.Next(&tok)) {
    const std::string_view key = tok[0];
    if (key == "strand") {
      in_strands = true;
      break;
    }
    if (!have_version) {
      HAIRLAB_CHECK(key == "version" && tok.size() == 2, at(),
                    "expected the TressFX text header to start with 'version 2.0'");
      const float v = number(tok[1], "the version");
      HAIRLAB_CHECK(v >= 2.0f && v < 3.0f, at(), "TressFX text version ", tok[1],
                    " is not supported (expected 2.x)");
      have_version = true;
      continue;
    }
    if (key == "numStrands") {
      HAIRLAB_CHECK(tok.size() == 2, at(), "expected 'numStrands N'");
      num_strands = count(tok[1], "numStrands", 100'000'000);
      have_strands = true;
    } else if (key == "maxNumVerticesInStrand") {
      HAIRLAB_CHECK(tok.size() == 2, at(), "expected 'maxNumVerticesInStrand K'");
      max_verts = count(tok[1], "maxNumVerticesInStrand", 1'000'000);
    } else if (key == "scale") {
      HAIRLAB_CHECK(tok.size() == 2, at(), "expected 'scale s'");
      scale = number(tok[1], "the scale");
      HAIRLAB_CHECK(scale > 0, at(), "the scale must be positive, got ", scale);
    } else if (key == "translation") {
      HAIRLAB_CHECK(tok.size() == 4, at(), "expected 'translation x y z'");
      for (int k = 0; k < 3; ++k) translation[k] = number(tok[1 + k], "the translation");
    } else if (key == "rotation") {
      HAIRLAB_CHECK(tok.size() == 4, at(), "expected 'rotation x y z'");
      for (int k = 0; k < 3; ++k)
        HAIRLAB_CHECK(number(tok[1 + k], "the rotation") == 0.0f, at(),
                      "a non-zero rotation is not supported (expected 'rotation 0 0 0'; place "
                      "the strands with the scene's strand_rotation_deg instead)");
    }
    // Other keys (bothEndsImmovable, numFollowHairsPerGuideHair,
    // maxRadiusAroundGuideHair, is sorted, ...) describe TressFX's own
    // simulation and follow hairs; the strands do not depend on them.
  }
  HAIRLAB_CHECK(have_version, w, ": empty file; expected a TressFX text file ('version 2.0', ...)");
  HAIRLAB_CHECK(have_strands, w, ": the header has no 'numStrands N' line");
  HAIRLAB_CHECK(in_strands || num_strands == 0, w, ":", lines.line(),
                ": truncated file: the header announces ", num_strands,
                " strands, but no 'strand' line follows");
  // Strands.
  HairModel h;
  std::vector<int64_t> counts;
  counts.reserve(static_cast<size_t>(std::min<int64_t>(num_strands, 1 << 20)));
  for (int64_t i = 0; in_strands; ++i) {
    HAIRLAB_CHECK(tok[0] == "strand" && tok.size() >= 4 && tok[2] == "numVerts", at(),
                  "expected 'strand ", i, " numVerts K ...'");
    HAIRLAB_CHECK(i < num_strands, at(), "more strands than the header's numStrands ",
                  num_strands);
    const int64_t index = count(tok[1], "the strand index", num_strands);
    HAIRLAB_CHECK(index == i, at(), "strand ", index, " out of order (expected strand ", i, ")");
    const int64_t verts = count(tok[3], "numVerts", max_verts >= 0 ? max_verts : 1'000'000);
    if (tok.size() > 4) {
      HAIRLAB_CHECK(tok[4] == "texcoord" && tok.size() == 7, at(),
                    "expected 'texcoord u v' after numVerts");
      number(tok[5], "texcoord u");
      number(tok[6], "texcoord v");
    }
    for (int64_t k = 0; k < verts; ++k) {
      HAIRLAB_CHECK(lines.Next(&tok), w, ":", lines.line(), ": truncated file: strand ", i,
                    " announces ", verts, " vertices, but the file ends after ", k);
      HAIRLAB_CHECK(tok.size() == 3, at(), "expected a vertex 'x y z' of strand ", i, " (", k + 1,
                    " of ", verts, "), got ", tok.size(), " values");
      Eigen::Vector3f p;
      for (int c = 0; c < 3; ++c) p[c] = number(tok[c], "a vertex coordinate");
      h.points.push_back(scale * p + translation);
    }
    counts.push_back(verts);
    in_strands = lines.Next(&tok);
  }
  HAIRLAB_CHECK(static_cast<int64_t>(counts.size()) == num_strands, w, ":", lines.line(),
                ": truncated file: the header announces ", num_strands, " strands, but the file "
                "holds ", counts.size());
  h.offsets.resize(counts.size() + 1);
  h.offsets[0] = 0;
  for (size_t i = 0; i < counts.size(); ++i) h.offsets[i + 1] = h.offsets[i] + counts[i];
  return h;
}

std::string WriteTressFxText(const HairModel& h, float s) {
  int64_t max_verts = 0;
  for (int64_t i = 0; i < h.NumStrands(); ++i) max_verts = std::max(max_verts, h.StrandSize(i));
  std::string buf = StrCat("version 2.0\nscale 1.0\nrotation 0 0 0\ntranslation 0 0 0\n",
                           "bothEndsImmovable 0\nmaxNumVerticesInStrand ", max_verts,
                           "\nnumFollowHairsPerGuideHair 0\nmaxRadiusAroundGuideHair 0\n",
                           "numStrands ", h.NumStrands(), "\nis sorted 1\n");
  buf.reserve(buf.size() + h.NumPoints() * 36 + h.NumStrands() * 48);
  for (int64_t i = 0; i < h.NumStrands(); ++i) {
    buf += "strand ";
    AppendInt(&buf, i);
    buf += " numVerts ";
    AppendInt(&buf, h.StrandSize(i));
    buf += " texcoord 0 0\n";
    for (int64_t k = h.offsets[i]; k < h.offsets[i + 1]; ++k) {
      AppendXyz(&buf, h.points[k] * s);
      buf += '\n';
    }
  }
  return buf;
}

// ------------------------------------------------------------------- PLY --

// What the strand reader wants from the elements, gathered row by row.
struct PlyTargets {
  const PlyElement* vertex = nullptr;
  const PlyElement* strand = nullptr;
  int x = -1, y = -1, z = -1, r = -1, g = -1, bl = -1, radius = -1;
  int count = -1;
  int count_extra = 0;  // points = value + count_extra (1 for nsegs)
};

float ColorValue(PlyType t, double v) {
  // Integer channels are 0..255 (uchar) or the type's full range; floats as is.
  switch (t) {
    case PlyType::kUint8:
      return static_cast<float>(v / 255.0);
    case PlyType::kUint16:
      return static_cast<float>(v / 65535.0);
    default:
      return static_cast<float>(v);
  }
}

// Collects per-row values into the model (shared by the ASCII and binary paths).
class PlySink {
 public:
  PlySink(const PlyTargets& t, HairModel* h, std::vector<int64_t>* counts)
      : t_(t), h_(h), counts_(counts) {}
  // vals: one value per scalar property of the row (lists contribute nothing).
  void Vertex(int64_t i, const double* vals) {
    h_->points[i] = Eigen::Vector3f(static_cast<float>(vals[t_.x]), static_cast<float>(vals[t_.y]),
                                    static_cast<float>(vals[t_.z]));
    if (t_.r >= 0) {
      const auto& p = t_.vertex->props;
      h_->colors[i] = Eigen::Vector3f(ColorValue(p[t_.r].type, vals[t_.r]),
                                      ColorValue(p[t_.g].type, vals[t_.g]),
                                      ColorValue(p[t_.bl].type, vals[t_.bl]));
    }
    if (t_.radius >= 0) h_->radius[i] = static_cast<float>(vals[t_.radius]);
  }
  void Strand(int64_t i, const double* vals, const std::string& where) {
    const double v = vals[t_.count];
    HAIRLAB_CHECK(v >= 0 && v < 1e12, where, ": strand ", i, " has an invalid count ", v);
    (*counts_)[i] = static_cast<int64_t>(v) + t_.count_extra;
  }

 private:
  const PlyTargets& t_;
  HairModel* h_;
  std::vector<int64_t>* counts_;
};

PlyTargets FindPlyTargets(const PlyHeader& hdr, const std::string& w) {
  PlyTargets t;
  for (const PlyElement& e : hdr.elements) {
    if (e.name == "vertex") t.vertex = &e;
    if (e.name == "strand" || e.name == "strands" || e.name == "curve") t.strand = &e;
  }
  HAIRLAB_CHECK(t.vertex, w, ": PLY file has no \"element vertex\"");
  HAIRLAB_CHECK(t.strand, w,
                ": PLY file has no \"element strand\" (expected the strand convention: "
                "element strand N with property nsegs, the segments of each strand)");
  const PlyElement& v = *t.vertex;
  t.x = v.Find("x");
  t.y = v.Find("y");
  t.z = v.Find("z");
  HAIRLAB_CHECK(t.x >= 0 && t.y >= 0 && t.z >= 0, w,
                ": PLY element vertex needs properties x, y and z");
  t.r = v.Find("red");
  t.g = v.Find("green");
  t.bl = v.Find("blue");
  if (t.r < 0 || t.g < 0 || t.bl < 0) t.r = t.g = t.bl = -1;
  t.radius = v.Find("radius");
  for (int idx : {t.x, t.y, t.z, t.r, t.g, t.bl, t.radius}) {
    HAIRLAB_CHECK(idx < 0 || !v.props[idx].is_list, w, ": PLY vertex property \"",
                  v.props[idx].name, "\" is a list; expected a scalar");
  }
  const PlyElement& s = *t.strand;
  if ((t.count = s.Find("nsegs")) >= 0) {
    t.count_extra = 1;
  } else if ((t.count = s.Find("nverts")) >= 0) {
    t.count_extra = 0;
  } else {
    Fail(w, ": PLY element ", s.name, " needs an integer property nsegs (segments a strand)");
  }
  HAIRLAB_CHECK(!s.props[t.count].is_list && IsIntegerPlyType(s.props[t.count].type), w,
                ": PLY strand property ", s.props[t.count].name, " must be an integer scalar");
  return t;
}

HairModel ReadPly(const Bytes& b) {
  const std::string& w = b.where();
  const PlyHeader hdr = ParsePlyHeader(std::string_view(b.ptr(0), b.size()), w);
  const PlyTargets t = FindPlyTargets(hdr, w);
  CheckPlyCountsFitBody(hdr, b.size() - hdr.data_start, w);  // before allocating by the counts
  HairModel h;
  const int64_t nv = t.vertex->count;
  h.points.resize(static_cast<size_t>(nv));
  AdviseHugePages(h.points.data(), h.points.size() * sizeof(Eigen::Vector3f));
  if (t.r >= 0) h.colors.resize(static_cast<size_t>(nv));
  if (t.radius >= 0) h.radius.resize(static_cast<size_t>(nv));
  std::vector<int64_t> counts(static_cast<size_t>(t.strand->count));
  PlySink sink(t, &h, &counts);
  std::vector<double> vals;

  if (hdr.format == PlyFormat::kAscii) {
    PlyValueReader tok(std::string_view(b.ptr(0), b.size()), hdr, w);
    for (const PlyElement& e : hdr.elements) {
      vals.assign(e.props.size(), 0.0);
      const bool is_vertex = &e == t.vertex, is_strand = &e == t.strand;
      if (e.props.empty()) continue;  // rows without properties hold no text
      for (int64_t i = 0; i < e.count; ++i) {
        for (size_t k = 0; k < e.props.size(); ++k) {
          const PlyProperty& p = e.props[k];
          if (p.is_list) {
            const double n = tok.Next(p.count_type, "a list count");
            HAIRLAB_CHECK(n >= 0 && n < 1e9, w, ": PLY list ", p.name, " has an invalid count ", n);
            for (int64_t j = 0; j < static_cast<int64_t>(n); ++j) tok.Next(p.type, "a list item");
          } else {
            vals[k] = tok.Next(p.type, p.name);
          }
        }
        if (is_vertex) sink.Vertex(i, vals.data());
        if (is_strand) sink.Strand(i, vals.data(), w);
      }
    }
    HAIRLAB_CHECK(tok.AtEnd(), w, ": unexpected data after the last PLY element");
  } else {
    const bool swap = hdr.NeedsSwap();
    uint64_t pos = hdr.data_start;
    for (const PlyElement& e : hdr.elements) {
      const bool is_vertex = &e == t.vertex, is_strand = &e == t.strand;
      if (e.fixed) {
        b.Need(pos, static_cast<uint64_t>(e.count) * e.stride, "PLY element ", e.name);
        const char* base = b.ptr(pos);
        const auto& pr = e.props;
        const bool fast_xyz = is_vertex && !swap && pr[t.x].type == PlyType::kFloat32 &&
                              pr[t.y].type == PlyType::kFloat32 &&
                              pr[t.z].type == PlyType::kFloat32 &&
                              pr[t.y].offset == pr[t.x].offset + 4 &&
                              pr[t.z].offset == pr[t.x].offset + 8 && t.r < 0 && t.radius < 0;
        if (fast_xyz) {
          if (e.stride == 12) {
            CopyBytes(static_cast<void*>(h.points.data()), base, 12 * e.count);
          } else {
            for (int64_t i = 0; i < e.count; ++i)
              CopyBytes(static_cast<void*>(h.points.data() + i),
                          base + i * e.stride + pr[t.x].offset, 12);
          }
        } else if (is_vertex || is_strand) {
          vals.assign(pr.size(), 0.0);
          for (int64_t i = 0; i < e.count; ++i) {
            const char* row = base + i * e.stride;
            for (size_t k = 0; k < pr.size(); ++k)
              vals[k] = LoadPlyValue(pr[k].type, row + pr[k].offset, swap);
            if (is_vertex)
              sink.Vertex(i, vals.data());
            else
              sink.Strand(i, vals.data(), w);
          }
        }
        pos += static_cast<uint64_t>(e.count) * e.stride;
      } else {
        vals.assign(e.props.size(), 0.0);
        for (int64_t i = 0; i < e.count; ++i) {
          for (size_t k = 0; k < e.props.size(); ++k) {
            const PlyProperty& p = e.props[k];
            if (p.is_list) {
              b.Need(pos, PlyTypeSize(p.count_type), "a list count of ", e.name);
              const double n = LoadPlyValue(p.count_type, b.ptr(pos), swap);
              HAIRLAB_CHECK(n >= 0, w, ": PLY list ", p.name, " has a negative count");
              pos += PlyTypeSize(p.count_type);
              const uint64_t bytes = static_cast<uint64_t>(n) * PlyTypeSize(p.type);
              b.Need(pos, bytes, "list ", p.name, " of ", e.name);
              pos += bytes;
            } else {
              b.Need(pos, PlyTypeSize(p.type), "property ", p.name, " of ", e.name);
              vals[k] = LoadPlyValue(p.type, b.ptr(pos), swap);
              pos += PlyTypeSize(p.type);
            }
          }
          if (is_vertex) sink.Vertex(i, vals.data());
          if (is_strand) sink.Strand(i, vals.data(), w);
        }
      }
    }
    b.ExpectEnd(pos, "PLY");
  }
  int64_t total = 0;
  for (int64_t c : counts) total += c;
  HAIRLAB_CHECK(total == nv, w, ": the PLY strands hold ", total,
                " points, but element vertex has ", nv);
  h.offsets.resize(counts.size() + 1);
  h.offsets[0] = 0;
  for (size_t i = 0; i < counts.size(); ++i) h.offsets[i + 1] = h.offsets[i] + counts[i];
  return h;
}

uint8_t ColorByte(float c) {
  return static_cast<uint8_t>(std::lround(std::clamp(c, 0.0f, 1.0f) * 255.0f));
}

OutBuffer WritePly(const HairModel& h, float s, double metres_per_unit, bool ascii,
                   const std::string& where) {
  const std::vector<int64_t> keep = NonEmptyStrands(h);
  int64_t npoints = 0, max_segments = 0;
  for (int64_t i : keep) {
    npoints += h.StrandSize(i);
    max_segments = std::max(max_segments, h.StrandSize(i) - 1);
  }
  HAIRLAB_CHECK(max_segments <= std::numeric_limits<int32_t>::max(), where,
                ": a strand is too long for PLY");
  const bool wide = max_segments > 65535;
  std::string header = "ply\n";
  header += ascii ? "format ascii 1.0\n" : "format binary_little_endian 1.0\n";
  header += StrCat("comment hairlab strands; one unit is ", metres_per_unit, " m\n");
  header += StrCat("element vertex ", npoints, "\n");
  header += "property float x\nproperty float y\nproperty float z\n";
  if (h.HasRadius()) header += "property float radius\n";
  if (h.HasColors()) header += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  header += StrCat("element strand ", keep.size(), "\n");
  header += wide ? "property uint nsegs\n" : "property ushort nsegs\n";
  header += "end_header\n";
  const float rs = std::abs(s);
  if (ascii) {
    std::string buf = std::move(header);
    buf.reserve(buf.size() + npoints * 40 + keep.size() * 4);
    for (int64_t i : keep) {
      for (int64_t k = h.offsets[i]; k < h.offsets[i + 1]; ++k) {
        AppendXyz(&buf, h.points[k] * s);
        if (h.HasRadius()) {
          buf += ' ';
          AppendFloat(&buf, h.radius[k] * rs);
        }
        if (h.HasColors()) {
          for (int c = 0; c < 3; ++c) {
            buf += ' ';
            AppendInt(&buf, ColorByte(h.colors[k][c]));
          }
        }
        buf += '\n';
      }
    }
    for (int64_t i : keep) {
      AppendInt(&buf, h.StrandSize(i) - 1);
      buf += '\n';
    }
    return OutBuffer(std::move(buf));
  }
  const size_t vsize = 12 + (h.HasRadius() ? 4 : 0) + (h.HasColors() ? 3 : 0);
  const size_t ssize = wide ? 4 : 2;
  OutBuffer buf(header.size() + vsize * npoints + ssize * keep.size());
  CopyBytes(buf.data(), header.data(), header.size());
  size_t pos = header.size();
  if (vsize == 12 && static_cast<int64_t>(keep.size()) == h.NumStrands()) {
    PutPoints(&buf, &pos, h.points.data(), h.NumPoints(), s);
  } else {
    for (int64_t i : keep) {
      for (int64_t k = h.offsets[i]; k < h.offsets[i + 1]; ++k) {
        PutPoints(&buf, &pos, &h.points[k], 1, s);
        if (h.HasRadius()) Put(&buf, &pos, h.radius[k] * rs);
        if (h.HasColors())
          for (int c = 0; c < 3; ++c) Put(&buf, &pos, ColorByte(h.colors[k][c]));
      }
    }
  }
  for (int64_t i : keep) {
    if (wide)
      Put(&buf, &pos, static_cast<uint32_t>(h.StrandSize(i) - 1));
    else
      Put(&buf, &pos, static_cast<uint16_t>(h.StrandSize(i) - 1));
  }
  return buf;
}

// ------------------------------------------------------------ OBJ, USDA --

std::string WriteObj(const HairModel& h, float s, double metres_per_unit) {
  std::string buf = StrCat("# hairlab strands: ", h.NumStrands(), " strands, ", h.NumPoints(),
                           " points; one unit is ", metres_per_unit, " m\n");
  buf.reserve(buf.size() + h.NumPoints() * (h.HasColors() ? 64 : 40) + h.NumPoints() * 8);
  for (int64_t k = 0; k < h.NumPoints(); ++k) {
    const Eigen::Vector3f p = h.points[k] * s;
    buf += "v ";
    AppendFloat(&buf, p.x());
    buf += ' ';
    AppendFloat(&buf, p.y());
    buf += ' ';
    AppendFloat(&buf, p.z());
    if (h.HasColors()) {  // the common "v x y z r g b" extension
      for (int c = 0; c < 3; ++c) {
        buf += ' ';
        AppendFloat(&buf, h.colors[k][c]);
      }
    }
    buf += '\n';
  }
  // A polyline needs two points; single-point strands keep their vertex only.
  for (int64_t i = 0; i < h.NumStrands(); ++i) {
    if (h.StrandSize(i) < 2) continue;
    buf += 'l';
    for (int64_t k = h.offsets[i]; k < h.offsets[i + 1]; ++k) {
      buf += ' ';
      AppendInt(&buf, k + 1);
    }
    buf += '\n';
  }
  return buf;
}

std::string WriteUsda(const HairModel& h, float s, double metres_per_unit) {
  std::vector<int64_t> keep;
  int64_t npoints = 0;
  for (int64_t i = 0; i < h.NumStrands(); ++i) {
    if (h.StrandSize(i) >= 2) {  // linear curves need two vertices
      keep.push_back(i);
      npoints += h.StrandSize(i);
    }
  }
  Eigen::AlignedBox3f box;
  float max_r = 0;
  for (int64_t i : keep) {
    for (int64_t k = h.offsets[i]; k < h.offsets[i + 1]; ++k) {
      box.extend(h.points[k] * s);
      if (h.HasRadius()) max_r = std::max(max_r, h.radius[k] * std::abs(s));
    }
  }
  if (box.isEmpty()) box = Eigen::AlignedBox3f(Eigen::Vector3f::Zero(), Eigen::Vector3f::Zero());
  std::string buf;
  buf.reserve(512 + npoints * (40 + (h.HasRadius() ? 12 : 0) + (h.HasColors() ? 40 : 0)));
  auto vec3_to = [](std::string* out, const Eigen::Vector3f& v) {
    *out += '(';
    AppendFloat(out, v.x());
    *out += ", ";
    AppendFloat(out, v.y());
    *out += ", ";
    AppendFloat(out, v.z());
    *out += ')';
  };
  buf += "#usda 1.0\n(\n    defaultPrim = \"hair\"\n    metersPerUnit = ";
  buf += StrCat(metres_per_unit);
  buf += "\n    upAxis = \"Y\"\n    doc = \"hairlab strands\"\n)\n\n";
  buf += "def BasisCurves \"hair\"\n{\n";
  buf += "    uniform token type = \"linear\"\n";
  buf += "    uniform token wrap = \"nonperiodic\"\n";
  buf += "    float3[] extent = [";
  vec3_to(&buf, box.min() - Eigen::Vector3f::Constant(max_r));
  buf += ", ";
  vec3_to(&buf, box.max() + Eigen::Vector3f::Constant(max_r));
  buf += "]\n";
  buf += "    int[] curveVertexCounts = [";
  for (size_t j = 0; j < keep.size(); ++j) {
    if (j) buf += ", ";
    AppendInt(&buf, h.StrandSize(keep[j]));
  }
  buf += "]\n";
  // The per-point arrays are most of the text (100 MB for a 1.3M-point
  // model): formatted in chunks of strands side by side, each chunk into its
  // own string, then appended in order (the same text as one pass).
  auto each_point = [&](auto&& fn) {
    constexpr int64_t kChunk = 512;  // strands
    const int64_t chunks = (static_cast<int64_t>(keep.size()) + kChunk - 1) / kChunk;
    std::vector<std::string> parts(chunks);
    ParallelFor(0, chunks, [&](int64_t c) {
      std::string& part = parts[c];
      const size_t b = static_cast<size_t>(c * kChunk);
      const size_t e = std::min(keep.size(), b + kChunk);
      part.reserve((h.offsets[keep[e - 1] + 1] - h.offsets[keep[b]]) * 40);
      for (size_t j = b; j < e; ++j) {
        for (int64_t k = h.offsets[keep[j]]; k < h.offsets[keep[j] + 1]; ++k) {
          if (j > 0 || k > h.offsets[keep[j]]) part += ", ";
          fn(&part, k);
        }
      }
    });
    for (const std::string& part : parts) buf += part;
  };
  buf += "    point3f[] points = [";
  each_point([&](std::string* out, int64_t k) { vec3_to(out, h.points[k] * s); });
  buf += "]\n";
  if (h.HasRadius()) {
    buf += "    float[] widths = [";
    each_point([&](std::string* out, int64_t k) {
      AppendFloat(out, 2.0f * h.radius[k] * std::abs(s));
    });
    buf += "] (\n        interpolation = \"vertex\"\n    )\n";
  }
  if (h.HasColors()) {
    buf += "    color3f[] primvars:displayColor = [";
    each_point([&](std::string* out, int64_t k) { vec3_to(out, h.colors[k]); });
    buf += "] (\n        interpolation = \"vertex\"\n    )\n";
  }
  buf += "}\n";
  return buf;
}

// --------------------------------------------------------------- registry --

std::string LowerExtension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

std::string FormatList(bool for_write) {
  std::string s;
  for (const HairFormatInfo& f : HairFormats()) {
    if (for_write ? !f.can_write : !f.can_read) continue;
    if (!s.empty()) s += ", ";
    s += f.extension;
  }
  return s;
}

const HairFormatInfo* FindFormat(const std::string& ext) {
  for (const HairFormatInfo& f : HairFormats())
    if (f.extension == ext) return &f;
  return nullptr;
}

void CheckUnit(double metres_per_unit, const std::string& where) {
  HAIRLAB_CHECK(std::isfinite(metres_per_unit) && metres_per_unit > 0, where,
                ": metres per unit must be a positive number, got ", metres_per_unit);
}

}  // namespace

const std::vector<HairFormatInfo>& HairFormats() {
  static const std::vector<HairFormatInfo> kFormats = {
      {".hair", "cyHair binary", true, true},
      {".data", "USC-HairSalon", true, true},
      {".ply", "PLY strands (element strand, nsegs), ASCII or binary", true, true},
      {".bin", "CT2Hair (7 floats a point)", true, false},
      {".tfx", "AMD TressFX v3 and v4 (binary), text v2 (read and written)", true, true},
      {".obj", "OBJ polylines", false, true},
      {".usda", "USD BasisCurves (linear)", false, true},
  };
  return kFormats;
}

HairModel ReadHair(const std::filesystem::path& path, double metres_per_unit) {
  const std::string where = path.string();
  CheckUnit(metres_per_unit, where);
  const std::string ext = LowerExtension(path);
  const HairFormatInfo* f = FindFormat(ext);
  HAIRLAB_CHECK(f && f->can_read, where, ": cannot read strand files with extension '", ext,
                "' (expected one of ", FormatList(false), ")");
  const MappedFile file(path);
  const Bytes b(file.view(), where);
  HairModel h;
  if (ext == ".hair")
    h = ReadCyHair(b);
  else if (ext == ".data")
    h = ReadCountedStrands(b, 3, "USC-HairSalon .data");
  else if (ext == ".bin")
    h = ReadCountedStrands(b, 7, "CT2Hair .bin");
  else if (ext == ".tfx")
    h = LooksLikeTressFxText(b) ? ReadTressFxText(b) : ReadTressFx(b);
  else if (ext == ".ply")
    h = ReadPly(b);
  CheckAllFinite(h, where);
  if (metres_per_unit != 1.0) h.Scale(metres_per_unit);
  h.Validate(where);
  return h;
}

void WriteHair(const std::filesystem::path& path, const HairModel& hair,
               const HairWriteOptions& options) {
  const std::string where = path.string();
  CheckUnit(options.metres_per_unit, where);
  const std::string ext = LowerExtension(path);
  const HairFormatInfo* f = FindFormat(ext);
  HAIRLAB_CHECK(f && f->can_write, where, ": cannot write strand files with extension '", ext,
                "' (expected one of ", FormatList(true), ")");
  hair.Validate(where);
  const float s = static_cast<float>(1.0 / options.metres_per_unit);
  OutBuffer bytes = ext == ".hair"   ? WriteCyHair(hair, s, where)
                    : ext == ".data" ? WriteUscData(hair, s, where)
                    : ext == ".ply"
                        ? WritePly(hair, s, options.metres_per_unit, options.ply_ascii, where)
                    : ext == ".tfx" ? OutBuffer(WriteTressFxText(hair, s))
                    : ext == ".obj" ? OutBuffer(WriteObj(hair, s, options.metres_per_unit))
                                    : OutBuffer(WriteUsda(hair, s, options.metres_per_unit));
  AtomicWriteFile(path, bytes.view());
}

}  // namespace hairlab
