#include "core/sensor.h"

#include <cmath>

#include "core/error.h"

namespace hairlab {

Json RigPosesToJson(const RigPoses& rig) {
  Json j = Json::object();
  j["format"] = "hairlab.rig";
  j["version"] = 1;
  j["reference_sensor"] = rig.reference_sensor;
  Json sensors = Json::object();
  for (const auto& [name, pose] : rig.sensors) {
    Json s = Json::object();
    s["world_from_depth"] = RigidToJson(pose.world_from_depth);
    s["depth_offset_mm"] = pose.depth_offset_mm;
    if (pose.has_color_from_depth) s["color_from_depth"] = RigidToJson(pose.color_from_depth);
    sensors[name] = s;
  }
  j["sensors"] = sensors;
  return j;
}

RigPoses RigPosesFromJson(const Json& j, const std::string& where) {
  HAIRLAB_CHECK(j.is_object(), where, ": a rig must be a JSON object");
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    HAIRLAB_CHECK(k == "format" || k == "version" || k == "reference_sensor" || k == "sensors" ||
                      k == "report",
                  where, ": unknown key '", k,
                  "' (valid: format, version, reference_sensor, sensors, report)");
  }
  const std::string format = JsonString(JsonAt(j, "format", where), where + ": format");
  HAIRLAB_CHECK(format == "hairlab.rig", where, ": format must be \"hairlab.rig\", got \"",
                format, "\"");
  const int64_t version = JsonInt(JsonAt(j, "version", where), where + ": version");
  HAIRLAB_CHECK(version == 1, where, ": version must be 1, got ", version);
  RigPoses rig;
  rig.reference_sensor =
      JsonString(JsonAt(j, "reference_sensor", where), where + ": reference_sensor");
  const Json& sensors = JsonAt(j, "sensors", where);
  HAIRLAB_CHECK(sensors.is_object() && !sensors.empty(), where,
                ": sensors must be a non-empty object of name -> pose");
  for (auto it = sensors.begin(); it != sensors.end(); ++it) {
    const std::string swhere = StrCat(where, ": sensors.", it.key());
    const Json& s = it.value();
    HAIRLAB_CHECK(s.is_object(), swhere, " must be an object");
    for (auto f = s.begin(); f != s.end(); ++f) {
      HAIRLAB_CHECK(f.key() == "world_from_depth" || f.key() == "depth_offset_mm" ||
                        f.key() == "color_from_depth",
                    swhere, ": unknown key '", f.key(),
                    "' (valid: world_from_depth, depth_offset_mm, color_from_depth)");
    }
    SensorPose pose;
    pose.world_from_depth =
        RigidFromJson(JsonAt(s, "world_from_depth", swhere), swhere + ".world_from_depth");
    pose.depth_offset_mm =
        JsonNumber(JsonAt(s, "depth_offset_mm", swhere), swhere + ".depth_offset_mm");
    HAIRLAB_CHECK(std::isfinite(pose.depth_offset_mm) && std::abs(pose.depth_offset_mm) < 1000,
                  swhere, ".depth_offset_mm must be finite and below 1000 mm in magnitude, got ",
                  pose.depth_offset_mm);
    if (s.contains("color_from_depth")) {
      pose.has_color_from_depth = true;
      pose.color_from_depth = RigidFromJson(s["color_from_depth"], swhere + ".color_from_depth");
    }
    rig.sensors[it.key()] = pose;
  }
  HAIRLAB_CHECK(rig.sensors.count(rig.reference_sensor), where, ": reference_sensor '",
                rig.reference_sensor, "' is not among the sensors");
  return rig;
}

RigPoses ReadRigPoses(const std::filesystem::path& path) {
  return RigPosesFromJson(ReadJsonFile(path), path.string());
}

void WriteRigPoses(const std::filesystem::path& path, const RigPoses& rig, const Json& report) {
  Json j = RigPosesToJson(rig);
  if (!report.is_null()) j["report"] = report;
  WriteJsonFile(path, j);
}

void ApplyRigPoses(const RigPoses& rig, std::vector<Sensor>* sensors, const std::string& where) {
  for (Sensor& s : *sensors) {
    auto it = rig.sensors.find(s.name);
    if (it == rig.sensors.end()) {
      std::string have;
      for (const auto& [name, pose] : rig.sensors) have += have.empty() ? name : ", " + name;
      Fail(where, ": the rig has no pose for sensor '", s.name, "' (it has: ", have, ")");
    }
    s.world_from_depth = it->second.world_from_depth;
    s.depth_offset_mm = it->second.depth_offset_mm;
    if (it->second.has_color_from_depth) s.color_from_depth = it->second.color_from_depth;
  }
}

}  // namespace hairlab
