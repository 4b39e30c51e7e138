// The capture folder (docs/formats.md), written by `simulate` and
// `import`, read by `reconstruct`, `evaluate` and `calibrate`:
//
//   capture.json          CaptureInfo below (format "hairlab.capture", version 1)
//   <sensor>/depth.png    512x424 uint16 mm, planar Z, 0 = invalid, before depth_offset_mm
//   <sensor>/ir.png       uint16 amplitude
//   <sensor>/color.jpg    1920x1080 8-bit (or color.png)
//   <sensor>/mask.png     optional hair mask (255 = hair)
//   preview/<sensor>.png  for people; nothing reads it
//   truth/                synthetic only (core/truth.h); recon never reads it
//
// Reading validates: format and version, every sensor's files present, image
// sizes equal to the calibrated cameras', bit depths, finite calibration.
// Errors name the file and the field. A capture holds no timings or logs, so
// two captures of the same scene and seed compare byte for byte.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/json_io.h"
#include "core/sensor.h"

namespace hairlab {

inline constexpr int kCaptureFormatVersion = 1;

struct CaptureInfo {
  int format_version = kCaptureFormatVersion;
  std::string capture_id;        // identifies the capture, not the folder
  std::string provenance;        // "synthetic" or "real"
  std::string reference_sensor;  // its world_from_depth defines the world frame
  std::vector<Sensor> sensors;   // calibration as recorded (not truth)
  Json source = Json::object();  // free-form: scene and seed, or importer and files

  const Sensor& GetSensor(const std::string& name) const;  // Error if absent
  int SensorIndex(const std::string& name) const;          // -1 if absent
};

struct SensorFrames {
  cv::Mat depth_mm;  // CV_16UC1, depth camera size
  cv::Mat ir;        // CV_16UC1, depth camera size
  cv::Mat color;     // CV_8UC3 BGR, color camera size
  cv::Mat mask;      // CV_8UC1 color camera size, or empty when the capture has none
};

Json CaptureInfoToJson(const CaptureInfo& info);
CaptureInfo CaptureInfoFromJson(const Json& j, const std::string& where);

// Reads and validates capture.json (and that every sensor folder has its files).
CaptureInfo ReadCaptureInfo(const std::filesystem::path& dir);
SensorFrames ReadSensorFrames(const std::filesystem::path& dir, const Sensor& sensor);
bool HasTruth(const std::filesystem::path& dir);

// Facts about a depth image (for `hairlab info` and checks): the share of
// valid (non-zero) pixels and the median of the valid values, raw mm (before
// depth_offset_mm; 0 when no pixel is valid).
struct DepthStats {
  int64_t valid = 0;
  int64_t total = 0;
  double valid_share = 0;
  double median_mm = 0;
};
DepthStats ComputeDepthStats(const cv::Mat& depth_mm);

// Writes a capture into a staging folder and moves it into place on Commit()
// (a capture is complete under its name or absent).
class CaptureWriter {
 public:
  explicit CaptureWriter(const std::filesystem::path& dir);
  ~CaptureWriter();

  // Where truth/ goes (core/truth.h writes into it).
  std::filesystem::path TruthDir() const;
  std::filesystem::path StagingPath() const;

  void WriteFrames(const std::string& sensor, const SensorFrames& frames, int jpeg_quality = 90,
                   bool color_as_png = false);
  void WritePreview(const std::string& sensor, const cv::Mat& preview_bgr);
  // Writes capture.json and moves the folder into place.
  void Commit(const CaptureInfo& info);

 private:
  struct Impl;
  Impl* impl_;
};

}  // namespace hairlab
