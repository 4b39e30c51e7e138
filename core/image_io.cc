#include "core/image_io.h"

#include <algorithm>
#include <cstring>
#include <exception>
#include <set>

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/fs.h"

namespace hairlab {

namespace {

// What a PNG's IHDR says, read without decoding (fast, and gives a precise error).
struct PngHeader {
  int width = 0;
  int height = 0;
  int bit_depth = 0;
  int color_type = 0;  // 0 grey, 2 RGB, 3 palette, 4 grey+alpha, 6 RGBA
};

// A sanity bound on the pixel count a header may claim (a corrupt header must
// not make the decoder allocate gigabytes); 30x the Kinect color image.
constexpr uint64_t kMaxPixels = uint64_t(1) << 26;

uint32_t BigEndian32(const unsigned char* p) {
  return (uint32_t(p[0]) << 24) | (uint32_t(p[1]) << 16) | (uint32_t(p[2]) << 8) | uint32_t(p[3]);
}

const char* ColorTypeName(int color_type) {
  switch (color_type) {
    case 0: return "grey";
    case 2: return "RGB";
    case 3: return "palette";
    case 4: return "grey+alpha";
    case 6: return "RGBA";
    default: return "unknown-color-type";
  }
}

std::string Describe(const PngHeader& h) {
  return StrCat(h.width, "x", h.height, " ", h.bit_depth, "-bit ", ColorTypeName(h.color_type));
}

bool IsPng(const std::string& bytes) {
  static const unsigned char kMagic[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  return bytes.size() >= 8 && std::memcmp(bytes.data(), kMagic, 8) == 0;
}

bool IsJpeg(const std::string& bytes) {
  return bytes.size() >= 3 && static_cast<unsigned char>(bytes[0]) == 0xFF &&
         static_cast<unsigned char>(bytes[1]) == 0xD8 && static_cast<unsigned char>(bytes[2]) == 0xFF;
}

PngHeader ParsePngHeader(const std::string& bytes, const std::filesystem::path& path) {
  HAIRLAB_CHECK(!bytes.empty(), path.string(), ": empty file (expected a PNG image)");
  HAIRLAB_CHECK(IsPng(bytes), path.string(), ": not a PNG file (wrong magic)");
  HAIRLAB_CHECK(bytes.size() >= 33, path.string(), ": truncated PNG (", bytes.size(), " bytes)");
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  HAIRLAB_CHECK(std::memcmp(p + 12, "IHDR", 4) == 0, path.string(),
                ": malformed PNG (first chunk is not IHDR)");
  PngHeader h;
  const uint32_t w = BigEndian32(p + 16), hh = BigEndian32(p + 20);
  HAIRLAB_CHECK(w > 0 && hh > 0 && uint64_t(w) * hh <= kMaxPixels, path.string(),
                ": PNG size ", w, "x", hh, " is out of range");
  h.width = static_cast<int>(w);
  h.height = static_cast<int>(hh);
  h.bit_depth = p[24];
  h.color_type = p[25];
  // A PNG ends with an IEND chunk; without it the file was cut short
  // (decoders may silently return a partly filled image).
  static const unsigned char kIend[12] = {0, 0, 0, 0, 'I', 'E', 'N', 'D', 0xAE, 0x42, 0x60, 0x82};
  HAIRLAB_CHECK(std::memcmp(p + bytes.size() - 12, kIend, 12) == 0, path.string(),
                ": truncated PNG (no IEND chunk at the end; ", bytes.size(), " bytes)");
  return h;
}

void CheckSize(int width, int height, ExpectedSize size, const std::filesystem::path& path,
               const std::string& what, const std::string& got) {
  if (size.width == 0 && size.height == 0) return;
  HAIRLAB_CHECK(width == size.width && height == size.height, path.string(), ": expected ",
                size.width, "x", size.height, " ", what, ", got ", got);
}

cv::Mat Decode(const std::string& bytes, int flags, const std::filesystem::path& path) {
  cv::Mat image;
  try {
    const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8UC1,
                         const_cast<char*>(bytes.data()));
    image = cv::imdecode(buffer, flags);
  } catch (const cv::Exception& e) {
    Fail(path.string(), ": cannot decode image: ", e.what());
  }
  HAIRLAB_CHECK(!image.empty(), path.string(), ": cannot decode image (corrupt or truncated)");
  return image;
}

cv::Mat ReadPngOfKind(const std::filesystem::path& path, ExpectedSize size, int bit_depth,
                      int cv_type) {
  const std::string bytes = ReadFileBytes(path);
  const PngHeader h = ParsePngHeader(bytes, path);
  const std::string what = StrCat(bit_depth, "-bit grey");
  const std::string expected_size =
      size.width ? StrCat(size.width, "x", size.height, " ", what) : what;
  HAIRLAB_CHECK(h.bit_depth == bit_depth && h.color_type == 0, path.string(), ": expected ",
                expected_size, ", got ", Describe(h));
  CheckSize(h.width, h.height, size, path, what, Describe(h));
  cv::Mat image = Decode(bytes, cv::IMREAD_UNCHANGED, path);
  HAIRLAB_CHECK(image.type() == cv_type && image.cols == h.width && image.rows == h.height,
                path.string(), ": decoded image does not match its header");
  return image;
}

std::vector<int> PngParams() {
  // Fixed level and strategy: equal images give equal bytes.
  return {cv::IMWRITE_PNG_COMPRESSION, 3, cv::IMWRITE_PNG_STRATEGY, cv::IMWRITE_PNG_STRATEGY_DEFAULT};
}

void WriteEncoded(const std::filesystem::path& path, const std::string& ext, const cv::Mat& image,
                  const std::vector<int>& params) {
  std::vector<uchar> buffer;
  bool ok = false;
  try {
    ok = cv::imencode(ext, image, buffer, params);
  } catch (const cv::Exception& e) {
    Fail(path.string(), ": cannot encode image: ", e.what());
  }
  HAIRLAB_CHECK(ok, path.string(), ": cannot encode image");
  AtomicWriteFile(path, std::string_view(reinterpret_cast<const char*>(buffer.data()), buffer.size()));
}

// ---- OpenEXR ----

bool IsExr(const std::string& head) {
  return head.size() >= 4 && static_cast<unsigned char>(head[0]) == 0x76 &&
         static_cast<unsigned char>(head[1]) == 0x2f && static_cast<unsigned char>(head[2]) == 0x31 &&
         static_cast<unsigned char>(head[3]) == 0x01;
}

void CheckExrMagic(const std::filesystem::path& path) {
  std::error_code ec;
  const auto file_size = std::filesystem::file_size(path, ec);
  HAIRLAB_CHECK(!ec, path.string(), ": cannot open (", ec ? ec.message() : "", ")");
  HAIRLAB_CHECK(file_size > 0, path.string(), ": empty file (expected an OpenEXR image)");
  FILE* f = std::fopen(path.c_str(), "rb");
  HAIRLAB_CHECK(f != nullptr, path.string(), ": cannot open for reading");
  char head[4] = {0, 0, 0, 0};
  const size_t n = std::fread(head, 1, 4, f);
  std::fclose(f);
  HAIRLAB_CHECK(n == 4 && IsExr(std::string(head, 4)), path.string(),
                ": not an OpenEXR file (wrong magic)");
}

std::vector<std::string> DefaultChannelNames(int n) {
  if (n == 1) return {"Y"};
  HAIRLAB_CHECK(n <= 4, "WriteExr: channel names are required for more than 4 channels, got ", n);
  std::vector<std::string> names = {"R", "G", "B", "A"};
  names.resize(n);
  return names;
}

std::string ListChannels(const Imf::ChannelList& channels) {
  std::string s;
  for (auto it = channels.begin(); it != channels.end(); ++it) {
    s += s.empty() ? it.name() : StrCat(", ", it.name());
  }
  return s.empty() ? "none" : s;
}

const char* PixelTypeName(Imf::PixelType t) {
  switch (t) {
    case Imf::UINT: return "uint32";
    case Imf::HALF: return "half";
    case Imf::FLOAT: return "float32";
    default: return "unknown";
  }
}

void WriteExrChannels(const std::filesystem::path& path, const cv::Mat& image,
                      const std::vector<std::string>& names, Imf::PixelType type) {
  HAIRLAB_CHECK(!image.empty(), path.string(), ": cannot write an empty image");
  const int n = image.channels();
  HAIRLAB_CHECK(static_cast<int>(names.size()) == n, path.string(), ": ", n,
                " channels but ", names.size(), " channel names");
  std::set<std::string> unique(names.begin(), names.end());
  HAIRLAB_CHECK(unique.size() == names.size(), path.string(), ": duplicate channel names");
  const cv::Mat contiguous = image.isContinuous() ? image : image.clone();
  WriteAtomically(path, [&](const std::filesystem::path& tmp) {
    try {
      // The default header carries no time or software attributes, so the
      // bytes depend only on the pixels.
      Imf::Header header(contiguous.cols, contiguous.rows);
      header.compression() = Imf::ZIP_COMPRESSION;
      for (const auto& name : names) header.channels().insert(name, Imf::Channel(type));
      Imf::OutputFile file(tmp.c_str(), header);
      Imf::FrameBuffer fb;
      const size_t xs = 4 * n;
      const size_t ys = contiguous.step[0];
      for (int c = 0; c < n; ++c) {
        fb.insert(names[c], Imf::Slice(type, const_cast<char*>(reinterpret_cast<const char*>(
                                                  contiguous.data)) + 4 * c,
                                       xs, ys));
      }
      file.setFrameBuffer(fb);
      file.writePixels(contiguous.rows);
    } catch (const std::exception& e) {
      Fail(path.string(), ": cannot write OpenEXR: ", e.what());
    }
  });
}

cv::Mat ReadExrChannels(const std::filesystem::path& path, ExpectedSize size,
                        std::vector<std::string> names, Imf::PixelType type) {
  CheckExrMagic(path);
  try {
    Imf::InputFile file(path.c_str());
    const Imf::Header& header = file.header();
    const Imath::Box2i dw = header.dataWindow();
    const int64_t width = int64_t(dw.max.x) - dw.min.x + 1;
    const int64_t height = int64_t(dw.max.y) - dw.min.y + 1;
    HAIRLAB_CHECK(width > 0 && height > 0 && uint64_t(width) * uint64_t(height) <= kMaxPixels,
                  path.string(), ": OpenEXR data window ", width, "x", height, " is out of range");
    const Imf::ChannelList& channels = header.channels();
    if (names.empty()) {
      std::set<std::string> present;
      for (auto it = channels.begin(); it != channels.end(); ++it) present.insert(it.name());
      for (const char* n : {"Y", "R", "G", "B", "A"}) {
        if (present.count(n)) names.push_back(n);
      }
      if (names.size() != present.size()) names.assign(present.begin(), present.end());
      HAIRLAB_CHECK(!names.empty(), path.string(), ": OpenEXR file has no channels");
    }
    const int n = static_cast<int>(names.size());
    HAIRLAB_CHECK(n <= CV_CN_MAX, path.string(), ": too many channels (", n, ")");
    for (const auto& name : names) {
      const Imf::Channel* ch = channels.findChannel(name);
      HAIRLAB_CHECK(ch != nullptr, path.string(), ": no channel '", name,
                    "' (channels: ", ListChannels(channels), ")");
      const bool ok = type == Imf::UINT ? ch->type == Imf::UINT : ch->type != Imf::UINT;
      HAIRLAB_CHECK(ok, path.string(), ": channel '", name, "' is ", PixelTypeName(ch->type),
                    ", expected ", type == Imf::UINT ? "uint32" : "float32 or half");
      HAIRLAB_CHECK(ch->xSampling == 1 && ch->ySampling == 1, path.string(), ": channel '", name,
                    "' is subsampled");
    }
    const std::string got =
        StrCat(width, "x", height, " ", n, "-channel ", type == Imf::UINT ? "uint32" : "float");
    CheckSize(static_cast<int>(width), static_cast<int>(height), size, path,
              type == Imf::UINT ? "uint32" : "float", got);
    cv::Mat image(static_cast<int>(height), static_cast<int>(width),
                  type == Imf::UINT ? CV_32SC(n) : CV_32FC(n));
    Imf::FrameBuffer fb;
    const size_t xs = 4 * n;
    const size_t ys = image.step[0];
    for (int c = 0; c < n; ++c) {
      fb.insert(names[c], Imf::Slice::Make(type, image.data + 4 * c, dw, xs, ys));
    }
    file.setFrameBuffer(fb);
    file.readPixels(dw.min.y, dw.max.y);
    return image;
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    Fail(path.string(), ": cannot read OpenEXR (corrupt or truncated): ", e.what());
  }
}

}  // namespace

cv::Mat ReadPng16(const std::filesystem::path& path, ExpectedSize size) {
  return ReadPngOfKind(path, size, 16, CV_16UC1);
}

cv::Mat ReadMask8(const std::filesystem::path& path, ExpectedSize size) {
  return ReadPngOfKind(path, size, 8, CV_8UC1);
}

cv::Mat ReadColor8(const std::filesystem::path& path, ExpectedSize size) {
  const std::string bytes = ReadFileBytes(path);
  HAIRLAB_CHECK(!bytes.empty(), path.string(), ": empty file (expected a JPEG or PNG image)");
  if (IsPng(bytes)) {
    const PngHeader h = ParsePngHeader(bytes, path);
    HAIRLAB_CHECK(h.bit_depth == 8 || (h.color_type == 3 && h.bit_depth <= 8), path.string(),
                  ": expected 8-bit color or grey, got ", Describe(h));
    CheckSize(h.width, h.height, size, path, "8-bit color", Describe(h));
  } else {
    HAIRLAB_CHECK(IsJpeg(bytes), path.string(), ": not a JPEG or PNG file (wrong magic)");
    // A JPEG ends with the EOI marker; libjpeg pads a cut-off file with grey
    // and only warns, so check it here.
    const size_t tail = std::min<size_t>(bytes.size(), 64);
    bool has_eoi = false;
    for (size_t i = bytes.size() - tail; i + 1 < bytes.size(); ++i) {
      has_eoi = has_eoi || (static_cast<unsigned char>(bytes[i]) == 0xFF &&
                            static_cast<unsigned char>(bytes[i + 1]) == 0xD9);
    }
    HAIRLAB_CHECK(has_eoi, path.string(), ": truncated JPEG (no end-of-image marker)");
  }
  cv::Mat image = Decode(bytes, cv::IMREAD_COLOR, path);
  HAIRLAB_CHECK(image.type() == CV_8UC3, path.string(), ": expected 8-bit color");
  CheckSize(image.cols, image.rows, size, path, "8-bit color",
            StrCat(image.cols, "x", image.rows, " 8-bit color"));
  return image;
}

void WritePng(const std::filesystem::path& path, const cv::Mat& image) {
  HAIRLAB_CHECK(!image.empty(), path.string(), ": cannot write an empty image");
  const int t = image.type();
  HAIRLAB_CHECK(t == CV_8UC1 || t == CV_8UC3 || t == CV_16UC1, path.string(),
                ": PNG takes CV_8UC1, CV_8UC3 or CV_16UC1 images");
  WriteEncoded(path, ".png", image, PngParams());
}

void WriteJpeg(const std::filesystem::path& path, const cv::Mat& image, int quality) {
  HAIRLAB_CHECK(!image.empty(), path.string(), ": cannot write an empty image");
  HAIRLAB_CHECK(image.type() == CV_8UC3, path.string(), ": JPEG takes CV_8UC3 images");
  HAIRLAB_CHECK(quality >= 1 && quality <= 100, path.string(), ": JPEG quality must be in [1, 100], got ",
                quality);
  WriteEncoded(path, ".jpg", image,
               {cv::IMWRITE_JPEG_QUALITY, quality, cv::IMWRITE_JPEG_PROGRESSIVE, 0,
                cv::IMWRITE_JPEG_OPTIMIZE, 0});
}

void WriteExr(const std::filesystem::path& path, const cv::Mat& image,
              const std::vector<std::string>& channel_names) {
  HAIRLAB_CHECK(image.depth() == CV_32F, path.string(), ": WriteExr takes CV_32FC(n) images");
  const std::vector<std::string> names =
      channel_names.empty() ? DefaultChannelNames(image.channels()) : channel_names;
  WriteExrChannels(path, image, names, Imf::FLOAT);
}

cv::Mat ReadExr(const std::filesystem::path& path, ExpectedSize size,
                const std::vector<std::string>& channel_names) {
  return ReadExrChannels(path, size, channel_names, Imf::FLOAT);
}

void WriteExrUint(const std::filesystem::path& path, const cv::Mat& ids) {
  HAIRLAB_CHECK(ids.type() == CV_32SC1, path.string(), ": WriteExrUint takes CV_32SC1 images");
  WriteExrChannels(path, ids, {"id"}, Imf::UINT);
}

cv::Mat ReadExrUint(const std::filesystem::path& path, ExpectedSize size) {
  return ReadExrChannels(path, size, {"id"}, Imf::UINT);
}

}  // namespace hairlab
