#include "core/image_io.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/fs.h"
#include "tests/testing.h"

namespace hairlab {
namespace {

namespace fs = std::filesystem;

cv::Mat Ramp16(int w, int h) {
  cv::Mat m(h, w, CV_16UC1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) m.at<uint16_t>(y, x) = static_cast<uint16_t>((x * 131 + y * 977) % 65536);
  return m;
}

cv::Mat Pattern8(int w, int h, int channels) {
  cv::Mat m(h, w, CV_8UC(channels));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < channels; ++c) m.ptr<uint8_t>(y)[x * channels + c] = (x * 3 + y * 5 + c * 70) % 256;
  return m;
}

bool Equal(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  return std::memcmp(a.clone().data, b.clone().data, a.total() * a.elemSize()) == 0;
}

// The error message of `fn`, or "" when it did not throw hairlab::Error.
void Truncate(const fs::path& from, const fs::path& to, double share) {
  const std::string bytes = ReadFileBytes(from);
  AtomicWriteFile(to, std::string_view(bytes).substr(0, static_cast<size_t>(bytes.size() * share)));
}

TEST(ImageIo, Png16RoundTripExactAndDeterministic) {
  testing::ScratchDir dir;
  const cv::Mat depth = Ramp16(512, 424);
  WritePng(dir / "a.png", depth);
  WritePng(dir / "b.png", depth);
  EXPECT_EQ(ReadFileBytes(dir / "a.png"), ReadFileBytes(dir / "b.png"));
  const cv::Mat back = ReadPng16(dir / "a.png", {512, 424});
  EXPECT_TRUE(Equal(back, depth));
  EXPECT_TRUE(Equal(ReadPng16(dir / "a.png"), depth));  // any size
}

TEST(ImageIo, Mask8AndColor) {
  testing::ScratchDir dir;
  const cv::Mat mask = Pattern8(64, 48, 1);
  WritePng(dir / "mask.png", mask);
  EXPECT_TRUE(Equal(ReadMask8(dir / "mask.png", {64, 48}), mask));
  // A grey PNG read as color is expanded to three equal channels.
  const cv::Mat grey_as_color = ReadColor8(dir / "mask.png");
  ASSERT_EQ(grey_as_color.type(), CV_8UC3);
  EXPECT_EQ(grey_as_color.at<cv::Vec3b>(7, 9)[0], mask.at<uint8_t>(7, 9));
  EXPECT_EQ(grey_as_color.at<cv::Vec3b>(7, 9)[2], mask.at<uint8_t>(7, 9));

  const cv::Mat color = Pattern8(64, 48, 3);
  WritePng(dir / "color.png", color);
  EXPECT_TRUE(Equal(ReadColor8(dir / "color.png", {64, 48}), color));

  // JPEG: deterministic bytes at fixed quality, close to the input.
  cv::Mat smooth(48, 64, CV_8UC3, cv::Scalar(40, 120, 200));
  WriteJpeg(dir / "a.jpg", smooth, 90);
  WriteJpeg(dir / "b.jpg", smooth, 90);
  EXPECT_EQ(ReadFileBytes(dir / "a.jpg"), ReadFileBytes(dir / "b.jpg"));
  const cv::Mat jpg = ReadColor8(dir / "a.jpg", {64, 48});
  EXPECT_LE(cv::norm(jpg, smooth, cv::NORM_INF), 3.0);
  EXPECT_THROW(WriteJpeg(dir / "c.jpg", smooth, 0), Error);
  EXPECT_THROW(WritePng(dir / "f.png", cv::Mat(4, 4, CV_32FC1)), Error);
}

TEST(ImageIo, ExrFloatChannels) {
  testing::ScratchDir dir;
  cv::Mat depth(424, 512, CV_32FC1);
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x) depth.at<float>(y, x) = 0.5f + 1e-4f * (x + 7 * y);
  depth.at<float>(3, 4) = std::numeric_limits<float>::quiet_NaN();
  depth.at<float>(5, 6) = 0.0f;
  WriteExr(dir / "d.exr", depth);
  WriteExr(dir / "d2.exr", depth);
  EXPECT_EQ(ReadFileBytes(dir / "d.exr"), ReadFileBytes(dir / "d2.exr"));
  const cv::Mat back = ReadExr(dir / "d.exr", {512, 424});
  ASSERT_EQ(back.type(), CV_32FC1);
  EXPECT_TRUE(std::isnan(back.at<float>(3, 4)));
  EXPECT_EQ(back.at<float>(5, 6), 0.0f);
  EXPECT_EQ(back.at<float>(100, 200), depth.at<float>(100, 200));
  EXPECT_EQ(back.at<float>(423, 511), depth.at<float>(423, 511));

  // Several named channels, read back in any order asked.
  cv::Mat two(10, 12, CV_32FC2);
  for (int y = 0; y < 10; ++y)
    for (int x = 0; x < 12; ++x) two.at<cv::Vec2f>(y, x) = {float(x), float(100 + y)};
  WriteExr(dir / "two.exr", two, {"theta", "conf"});
  const cv::Mat swapped = ReadExr(dir / "two.exr", {12, 10}, {"conf", "theta"});
  ASSERT_EQ(swapped.type(), CV_32FC2);
  EXPECT_EQ(swapped.at<cv::Vec2f>(3, 5)[0], 103.0f);
  EXPECT_EQ(swapped.at<cv::Vec2f>(3, 5)[1], 5.0f);
  const cv::Mat conf = ReadExr(dir / "two.exr", {}, {"conf"});
  EXPECT_EQ(conf.at<float>(9, 11), 109.0f);
  // RGB default names, file order R G B.
  cv::Mat rgb(4, 4, CV_32FC3, cv::Scalar(1, 2, 3));
  WriteExr(dir / "rgb.exr", rgb);
  const cv::Mat rgb_back = ReadExr(dir / "rgb.exr");
  ASSERT_EQ(rgb_back.channels(), 3);
  EXPECT_EQ(rgb_back.at<cv::Vec3f>(1, 1), cv::Vec3f(1, 2, 3));
  EXPECT_NE(testing::ErrorOf([&] { ReadExr(dir / "two.exr", {}, {"missing"}); }).find("no channel 'missing'"),
            std::string::npos);
}

TEST(ImageIo, ExrUintBitForBit) {
  testing::ScratchDir dir;
  cv::Mat ids(1080 / 8, 1920 / 8, CV_32SC1);
  for (int y = 0; y < ids.rows; ++y)
    for (int x = 0; x < ids.cols; ++x) ids.at<int32_t>(y, x) = (x + y) % 3 == 0 ? -1 : x * 1000 + y;
  WriteExrUint(dir / "id.exr", ids);
  const cv::Mat back = ReadExrUint(dir / "id.exr", {ids.cols, ids.rows});
  EXPECT_TRUE(Equal(back, ids));
  EXPECT_EQ(static_cast<uint32_t>(back.at<int32_t>(0, 0)), 0xFFFFFFFFu);
  // A float file is not an id file, and the other way round.
  WriteExr(dir / "f.exr", cv::Mat(4, 4, CV_32FC1, cv::Scalar(1)), {"id"});
  EXPECT_NE(testing::ErrorOf([&] { ReadExrUint(dir / "f.exr"); }).find("expected uint32"), std::string::npos);
  EXPECT_NE(testing::ErrorOf([&] { ReadExr(dir / "id.exr"); }).find("expected float32"), std::string::npos);
}

// Bad inputs: every one an Error naming the file, none a crash.
TEST(ImageIo, BadInputCorpus) {
  testing::ScratchDir dir;
  WritePng(dir / "depth.png", Ramp16(512, 424));
  WritePng(dir / "small8.png", Pattern8(640, 480, 1));
  WritePng(dir / "rgb.png", Pattern8(512, 424, 3));
  WriteJpeg(dir / "c.jpg", Pattern8(64, 48, 3), 90);
  WriteExr(dir / "d.exr", cv::Mat(424, 512, CV_32FC1, cv::Scalar(1.0)));
  AtomicWriteFile(dir / "empty.png", "");
  AtomicWriteFile(dir / "empty.exr", "");
  AtomicWriteFile(dir / "text.png", "this is not an image at all");
  AtomicWriteFile(dir / "text.exr", "this is not an image at all");
  Truncate(dir / "depth.png", dir / "trunc.png", 0.5);
  AtomicWriteFile(dir / "trunc_header.png", ReadFileBytes(dir / "depth.png").substr(0, 20));
  Truncate(dir / "c.jpg", dir / "trunc.jpg", 0.6);
  {
    // A header claiming 100000 x 100000 pixels (the decoder must not try).
    std::string huge = ReadFileBytes(dir / "depth.png");
    const unsigned char size[8] = {0, 1, 0x86, 0xA0, 0, 1, 0x86, 0xA0};
    huge.replace(16, 8, reinterpret_cast<const char*>(size), 8);
    AtomicWriteFile(dir / "huge.png", huge);
  }
  Truncate(dir / "d.exr", dir / "trunc.exr", 0.5);
  Truncate(dir / "d.exr", dir / "trunc_header.exr", 0.01);

  struct Case {
    std::string file;
    std::function<void(const fs::path&)> read;
    std::string needle;
  };
  const std::vector<Case> cases = {
      {"missing.png", [](const fs::path& p) { ReadPng16(p); }, "no such file"},
      {"empty.png", [](const fs::path& p) { ReadPng16(p); }, "empty file"},
      {"text.png", [](const fs::path& p) { ReadPng16(p); }, "not a PNG"},
      {"trunc.png", [](const fs::path& p) { ReadPng16(p); }, "truncated"},
      {"trunc_header.png", [](const fs::path& p) { ReadPng16(p); }, "truncated"},
      {"huge.png", [](const fs::path& p) { ReadPng16(p); }, "PNG size 100000x100000 is out of range"},
      {"small8.png", [](const fs::path& p) { ReadPng16(p, {512, 424}); },
       "expected 512x424 16-bit grey, got 640x480 8-bit grey"},
      {"depth.png", [](const fs::path& p) { ReadPng16(p, {640, 480}); },
       "expected 640x480 16-bit grey, got 512x424 16-bit grey"},
      {"rgb.png", [](const fs::path& p) { ReadPng16(p); }, "got 512x424 8-bit RGB"},
      {"depth.png", [](const fs::path& p) { ReadMask8(p); }, "expected 8-bit grey, got 512x424 16-bit"},
      {"depth.png", [](const fs::path& p) { ReadColor8(p); }, "expected 8-bit color"},
      {"small8.png", [](const fs::path& p) { ReadColor8(p, {1920, 1080}); }, "expected 1920x1080"},
      {"trunc.jpg", [](const fs::path& p) { ReadColor8(p); }, "truncated JPEG"},
      {"text.png", [](const fs::path& p) { ReadColor8(p); }, "not a JPEG or PNG"},
      {"empty.exr", [](const fs::path& p) { ReadExr(p); }, "empty file"},
      {"text.exr", [](const fs::path& p) { ReadExr(p); }, "not an OpenEXR file"},
      {"trunc.exr", [](const fs::path& p) { ReadExr(p); }, "OpenEXR"},
      {"trunc_header.exr", [](const fs::path& p) { ReadExr(p); }, "OpenEXR"},
      {"d.exr", [](const fs::path& p) { ReadExr(p, {1920, 1080}); }, "expected 1920x1080 float"},
      {"depth.png", [](const fs::path& p) { ReadExr(p); }, "not an OpenEXR file"},
  };
  for (const Case& c : cases) {
    const fs::path path = dir / c.file;
    const std::string message = testing::ErrorOf([&] { c.read(path); });
    EXPECT_NE(message.find(path.string()), std::string::npos) << c.file << ": " << message;
    EXPECT_NE(message.find(c.needle), std::string::npos) << c.file << ": " << message;
  }
}

}  // namespace
}  // namespace hairlab
