// Ground truth of a synthetic capture, in <capture>/truth/ (docs/formats.md
// "Interfaces"). Only sim writes it and only eval reads it: recon never
// includes this header.
//
//   strands.hair               true strands, world frame, metres (cyHair)
//   strands.json               {"format": "hairlab.truth_strands", "version": 1,
//                               "wisp_id": [per strand], ...more per-strand arrays}
//   rig.json                   true world_from_depth and depth offset (core/sensor.h)
//   visibility.bin             per true strand point, the sensors that see it:
//                                "HLVIS001", uint32 sensor count S, S names (uint32
//                                length + bytes), uint64 point count N, then N bytes:
//                                bit s set = sensor s sees the point (S <= 8).
//                                Points in strands.hair order. Little-endian.
//   head.obj                   the head mesh as rendered (procedural or a placed mesh
//                                file), world frame, metres; Wavefront v / f records
//   <sensor>/depth.exr         noise-free planar depth, metres, depth camera size (0 = none)
//   <sensor>/hair_mask.png     8-bit, 255 = hair, color camera size
//   <sensor>/orientation.exr   true 2D orientation per color pixel, radians in [0, pi), NaN off hair
//   <sensor>/strand_id.exr     uint32 id (strand index in strands.hair) per color pixel, 0xFFFFFFFF none
//
// A point is visible from a sensor when the first surface along the color
// camera's ray through it lies within 2 mm of it.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/hair.h"
#include "core/json_io.h"
#include "core/sensor.h"

namespace hairlab {

inline constexpr uint32_t kNoStrand = 0xFFFFFFFFu;

struct TruthStrands {
  HairModel strands;                 // world frame, metres
  std::vector<int32_t> wisp_id;      // one per strand
  Json extra = Json::object();       // further per-strand arrays, written as-is
};

struct Visibility {
  std::vector<std::string> sensors;  // bit order
  std::vector<uint8_t> mask;         // one per true strand point
  bool Sees(int64_t point, int sensor) const { return (mask[point] >> sensor) & 1; }
};

struct TruthSensorImages {
  cv::Mat depth_m;      // CV_32FC1, depth camera size
  cv::Mat hair_mask;    // CV_8UC1, color camera size
  cv::Mat orientation;  // CV_32FC1, color camera size
  cv::Mat strand_id;    // CV_32SC1 holding uint32 bits, color camera size
};

void WriteTruthStrands(const std::filesystem::path& truth_dir, const TruthStrands& truth);
// The same from the parts (no TruthStrands copy of a large model).
void WriteTruthStrands(const std::filesystem::path& truth_dir, const HairModel& strands,
                       const std::vector<int32_t>& wisp_id, const Json& extra = Json::object());
TruthStrands ReadTruthStrands(const std::filesystem::path& truth_dir);

void WriteVisibility(const std::filesystem::path& path, const Visibility& visibility);
// `expected_points` < 0: any count.
Visibility ReadVisibility(const std::filesystem::path& path, int64_t expected_points = -1);

void WriteTruthSensor(const std::filesystem::path& truth_dir, const std::string& sensor,
                      const TruthSensorImages& images);
TruthSensorImages ReadTruthSensor(const std::filesystem::path& truth_dir, const Sensor& sensor);

}  // namespace hairlab
