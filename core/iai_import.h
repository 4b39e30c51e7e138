// Importer for iai_kinect2 recordings (one Kinect v2 per recording folder):
// calib_color.yaml, calib_ir.yaml, calib_pose.yaml, calib_depth.yaml (OpenCV
// FileStorage) and NNNN_sync_{depth,ir,color}.png frames, into a capture folder.
//
// iai_kinect2 flips every image horizontally (cv::flip) before saving, and its
// calibration is of those flipped images. See iai_import.cc for how the
// convention is kept straight. depthShift (mm, added to the raw depth) becomes
// the sensor's depth_offset_mm unchanged: the same sign convention.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/capture.h"

namespace hairlab {

struct IaiRecording {
  std::filesystem::path dir;   // the folder with calib_*.yaml and the frames
  std::string sensor_name;     // name in the capture ("kinect0", "back", ...)
  std::string frame = "0000";  // NNNN of the frames to take
};

struct IaiImportOptions {
  std::vector<IaiRecording> recordings;  // one per sensor; the first is the reference
  std::string capture_id;                // empty: derived from the files' contents
};

// Reads the calibration of one recording as a Sensor (world_from_depth identity).
Sensor ReadIaiCalibration(const std::filesystem::path& dir, const std::string& sensor_name);

// Writes the capture folder `out` (atomically). Returns what was written.
CaptureInfo ImportIai(const IaiImportOptions& options, const std::filesystem::path& out);

}  // namespace hairlab
