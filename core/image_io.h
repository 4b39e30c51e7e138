// Image files: 16-bit PNG (depth in mm, IR amplitude), 8-bit color (JPEG or
// PNG), 8-bit masks, and OpenEXR with float or uint32 channels (truth depth,
// orientation, confidence, strand ids). Readers check the file's bit depth and
// channels and, where given, its size, and throw Error naming the file.
// Writers are atomic. Images are cv::Mat; see camera.h for the pixel convention.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace hairlab {

// A size check: {0, 0} means any size.
struct ExpectedSize {
  int width = 0;
  int height = 0;
};

// CV_16UC1 from a 16-bit single-channel PNG.
cv::Mat ReadPng16(const std::filesystem::path& path, ExpectedSize size = {});
// CV_8UC1 from an 8-bit single-channel PNG (masks).
cv::Mat ReadMask8(const std::filesystem::path& path, ExpectedSize size = {});
// CV_8UC3 BGR from an 8-bit color or grey JPEG/PNG (grey is expanded).
cv::Mat ReadColor8(const std::filesystem::path& path, ExpectedSize size = {});

// PNG of CV_8UC1, CV_8UC3 or CV_16UC1. Deterministic bytes for equal images.
void WritePng(const std::filesystem::path& path, const cv::Mat& image);
// JPEG of CV_8UC3 at `quality` (1..100).
void WriteJpeg(const std::filesystem::path& path, const cv::Mat& image, int quality);

// OpenEXR, uncompressed-lossless (ZIP) float32 channels. `image` is CV_32FC(n),
// n = channel_names.size() (empty names: "Y" for one channel, else "R","G","B","A").
void WriteExr(const std::filesystem::path& path, const cv::Mat& image,
              const std::vector<std::string>& channel_names = {});
// CV_32FC(n) with the channels in the order asked (empty: all, file order "Y" or RGBA).
cv::Mat ReadExr(const std::filesystem::path& path, ExpectedSize size = {},
                const std::vector<std::string>& channel_names = {});
// One uint32 channel "id" (e.g. strand ids, 0xFFFFFFFF = none), stored in a
// CV_32SC1 Mat bit for bit.
void WriteExrUint(const std::filesystem::path& path, const cv::Mat& ids);
cv::Mat ReadExrUint(const std::filesystem::path& path, ExpectedSize size = {});

}  // namespace hairlab
