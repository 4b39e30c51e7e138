// A Kinect v2 sensor (depth camera, color camera, the rigid color_from_depth
// between them, its calibrated pose and depth offset) and a rig of named
// sensors. The reference sensor's pose defines the world frame (Section 3 of
// the paper: calibration between every pair of sensors, then ICP).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/json_io.h"
#include "core/transform.h"

namespace hairlab {

struct Sensor {
  std::string name;
  CameraModel depth_camera;
  CameraModel color_camera;
  Rigid3 color_from_depth;
  Rigid3 world_from_depth;
  // Corrected depth = raw depth.png value + depth_offset_mm (iai_kinect2's
  // depthShift convention). A sensor that reads 20 mm too far has about -20.
  double depth_offset_mm = 0.0;

  Rigid3 world_from_color() const { return world_from_depth * color_from_depth.Inverse(); }
};

// The pose part of a rig: what truth/rig.json, a reconstruction's rig.json and
// `hairlab calibrate --out` hold.
struct SensorPose {
  Rigid3 world_from_depth;
  double depth_offset_mm = 0.0;
  // Optional: color_from_depth as calibrated (calibrate writes it; others may not).
  bool has_color_from_depth = false;
  Rigid3 color_from_depth;
};

struct RigPoses {
  std::string reference_sensor;
  std::map<std::string, SensorPose> sensors;
};

// JSON: {"format": "hairlab.rig", "version": 1, "reference_sensor": "back",
//        "sensors": {"back": {"world_from_depth": {...}, "depth_offset_mm": -20.1,
//                             ["color_from_depth": {...}]}, ...},
//        ["report": {...free-form, e.g. calibration residuals...}]}
Json RigPosesToJson(const RigPoses& rig);
RigPoses RigPosesFromJson(const Json& j, const std::string& where);
RigPoses ReadRigPoses(const std::filesystem::path& path);
void WriteRigPoses(const std::filesystem::path& path, const RigPoses& rig, const Json& report = Json());

// Replaces each sensor's world_from_depth and depth_offset_mm (and
// color_from_depth when given) with those of `rig`; every sensor of
// `sensors` must be in `rig`, else Error naming `where`.
void ApplyRigPoses(const RigPoses& rig, std::vector<Sensor>* sensors, const std::string& where);

}  // namespace hairlab
