// A Kinect v2 sensor for the tests that build frames by hand: the depth and
// colour cameras' nominal intrinsics, the colour camera 52 mm to the side (the
// device's baseline), no depth offset, at `world_from_depth`.
#pragma once

#include <string>

#include "core/sensor.h"

namespace hairlab {

inline Sensor KinectV2TestSensor(const std::string& name = "test",
                                 const Rigid3& world_from_depth = Rigid3::Identity()) {
  Sensor s;
  s.name = name;
  s.depth_camera = CameraModel::KinectV2Depth();
  s.color_camera = CameraModel::KinectV2Color();
  s.color_from_depth.translation = Eigen::Vector3d(-0.052, 0, 0);
  s.world_from_depth = world_from_depth;
  return s;
}

}  // namespace hairlab
