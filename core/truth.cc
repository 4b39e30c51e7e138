#include "core/truth.h"

#include <cstring>
#include <set>

#include "core/error.h"
#include "core/fs.h"
#include "core/hair_io.h"
#include "core/image_io.h"

namespace fs = std::filesystem;

namespace hairlab {

namespace {

constexpr char kVisibilityMagic[8] = {'H', 'L', 'V', 'I', 'S', '0', '0', '1'};
constexpr int kMaxVisibilitySensors = 8;

template <class T>
void Put(std::string* out, T value) {
  // Little-endian on every platform hairlab builds on (x86-64, arm64).
  out->append(reinterpret_cast<const char*>(&value), sizeof(T));
}

template <class T>
T Get(const std::string& bytes, size_t* pos, const fs::path& path, const char* what) {
  HAIRLAB_CHECK(*pos + sizeof(T) <= bytes.size(), path.string(), ": truncated (reading ", what,
                " at byte ", *pos, " of ", bytes.size(), ")");
  T value;
  std::memcpy(&value, bytes.data() + *pos, sizeof(T));
  *pos += sizeof(T);
  return value;
}

void CheckPerStrandArrays(const Json& extra, int64_t strands, const std::string& where) {
  HAIRLAB_CHECK(extra.is_object(), where, ": extra per-strand data must be an object");
  for (auto it = extra.begin(); it != extra.end(); ++it) {
    HAIRLAB_CHECK(it.key() != "format" && it.key() != "version" && it.key() != "wisp_id", where,
                  ": key '", it.key(), "' is reserved");
    HAIRLAB_CHECK(it->is_array() && static_cast<int64_t>(it->size()) == strands, where, ": '",
                  it.key(), "' must be a list with one entry per strand (", strands, "), got ",
                  it->is_array() ? StrCat(it->size(), " entries") : it->type_name());
  }
}

}  // namespace

void WriteTruthStrands(const fs::path& truth_dir, const TruthStrands& truth) {
  WriteTruthStrands(truth_dir, truth.strands, truth.wisp_id, truth.extra);
}

void WriteTruthStrands(const fs::path& truth_dir, const HairModel& strands,
                       const std::vector<int32_t>& wisp_id, const Json& extra) {
  const int64_t n = strands.NumStrands();
  const std::string where = (truth_dir / "strands.json").string();
  HAIRLAB_CHECK(static_cast<int64_t>(wisp_id.size()) == n, where, ": ", wisp_id.size(),
                " wisp ids for ", n, " strands");
  CheckPerStrandArrays(extra, n, where);
  fs::create_directories(truth_dir);
  WriteHair(truth_dir / "strands.hair", strands);
  Json j = Json::object();
  j["format"] = "hairlab.truth_strands";
  j["version"] = 1;
  j["wisp_id"] = wisp_id;
  for (auto it = extra.begin(); it != extra.end(); ++it) j[it.key()] = it.value();
  WriteJsonFile(truth_dir / "strands.json", j);
}

TruthStrands ReadTruthStrands(const fs::path& truth_dir) {
  TruthStrands truth;
  truth.strands = ReadHair(truth_dir / "strands.hair");
  const fs::path jpath = truth_dir / "strands.json";
  const std::string where = jpath.string();
  const Json j = ReadJsonFile(jpath);
  HAIRLAB_CHECK(j.is_object(), where, ": expected a JSON object");
  const std::string format = JsonString(JsonAt(j, "format", where), where + ": format");
  HAIRLAB_CHECK(format == "hairlab.truth_strands", where,
                ": format must be \"hairlab.truth_strands\", got \"", format, "\"");
  const int64_t version = JsonInt(JsonAt(j, "version", where), where + ": version");
  HAIRLAB_CHECK(version == 1, where, ": version must be 1, got ", version);
  const Json& wisp = JsonAt(j, "wisp_id", where);
  const int64_t n = truth.strands.NumStrands();
  HAIRLAB_CHECK(wisp.is_array() && static_cast<int64_t>(wisp.size()) == n, where,
                ": wisp_id must list one id per strand of strands.hair (", n, ")");
  truth.wisp_id.reserve(n);
  for (size_t i = 0; i < wisp.size(); ++i) {
    const int64_t v = JsonInt(wisp[i], StrCat(where, ": wisp_id[", i, "]"));
    HAIRLAB_CHECK(v >= -1 && v <= INT32_MAX, where, ": wisp_id[", i, "] out of range: ", v);
    truth.wisp_id.push_back(static_cast<int32_t>(v));
  }
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (it.key() == "format" || it.key() == "version" || it.key() == "wisp_id") continue;
    truth.extra[it.key()] = it.value();
  }
  CheckPerStrandArrays(truth.extra, n, where);
  return truth;
}

void WriteVisibility(const fs::path& path, const Visibility& visibility) {
  const size_t s = visibility.sensors.size();
  HAIRLAB_CHECK(s >= 1 && s <= kMaxVisibilitySensors, path.string(), ": 1 to ",
                kMaxVisibilitySensors, " sensors, got ", s);
  std::string out(kVisibilityMagic, sizeof(kVisibilityMagic));
  Put<uint32_t>(&out, static_cast<uint32_t>(s));
  for (const auto& name : visibility.sensors) {
    Put<uint32_t>(&out, static_cast<uint32_t>(name.size()));
    out += name;
  }
  Put<uint64_t>(&out, static_cast<uint64_t>(visibility.mask.size()));
  out.append(reinterpret_cast<const char*>(visibility.mask.data()), visibility.mask.size());
  AtomicWriteFile(path, out);
}

Visibility ReadVisibility(const fs::path& path, int64_t expected_points) {
  const std::string bytes = ReadFileBytes(path);
  HAIRLAB_CHECK(!bytes.empty(), path.string(), ": empty file (expected visibility data)");
  HAIRLAB_CHECK(bytes.size() >= 8 && std::memcmp(bytes.data(), kVisibilityMagic, 8) == 0,
                path.string(), ": not a visibility file (expected magic HLVIS001)");
  size_t pos = 8;
  Visibility v;
  const uint32_t s = Get<uint32_t>(bytes, &pos, path, "the sensor count");
  HAIRLAB_CHECK(s >= 1 && s <= kMaxVisibilitySensors, path.string(), ": sensor count must be 1 to ",
                kMaxVisibilitySensors, ", got ", s);
  for (uint32_t i = 0; i < s; ++i) {
    const uint32_t len = Get<uint32_t>(bytes, &pos, path, "a sensor name length");
    HAIRLAB_CHECK(len >= 1 && len <= 256, path.string(), ": sensor name length ", len,
                  " out of range");
    HAIRLAB_CHECK(pos + len <= bytes.size(), path.string(), ": truncated (sensor name)");
    v.sensors.emplace_back(bytes.data() + pos, len);
    pos += len;
  }
  const uint64_t n = Get<uint64_t>(bytes, &pos, path, "the point count");
  HAIRLAB_CHECK(n == bytes.size() - pos, path.string(), ": header says ", n,
                " points but the file holds ", bytes.size() - pos);
  if (expected_points >= 0) {
    HAIRLAB_CHECK(n == static_cast<uint64_t>(expected_points), path.string(), ": ", n,
                  " points, expected ", expected_points, " (the true strands' point count)");
  }
  v.mask.assign(bytes.begin() + pos, bytes.end());
  const unsigned valid_bits = (1u << s) - 1;
  for (size_t i = 0; i < v.mask.size(); ++i) {
    HAIRLAB_CHECK((v.mask[i] & ~valid_bits) == 0, path.string(), ": point ", i,
                  " has bits set beyond the ", s, " sensors");
  }
  return v;
}

void WriteTruthSensor(const fs::path& truth_dir, const std::string& sensor,
                      const TruthSensorImages& images) {
  const fs::path dir = truth_dir / sensor;
  const std::string where = dir.string();
  HAIRLAB_CHECK(images.depth_m.type() == CV_32FC1, where, ": depth_m must be CV_32FC1");
  HAIRLAB_CHECK(images.hair_mask.type() == CV_8UC1, where, ": hair_mask must be CV_8UC1");
  HAIRLAB_CHECK(images.orientation.type() == CV_32FC1, where, ": orientation must be CV_32FC1");
  HAIRLAB_CHECK(images.strand_id.type() == CV_32SC1, where, ": strand_id must be CV_32SC1");
  HAIRLAB_CHECK(images.hair_mask.size() == images.orientation.size() &&
                    images.hair_mask.size() == images.strand_id.size(),
                where, ": hair_mask, orientation and strand_id must have the color camera's size");
  fs::create_directories(dir);
  WriteExr(dir / "depth.exr", images.depth_m);
  WritePng(dir / "hair_mask.png", images.hair_mask);
  WriteExr(dir / "orientation.exr", images.orientation);
  WriteExrUint(dir / "strand_id.exr", images.strand_id);
}

TruthSensorImages ReadTruthSensor(const fs::path& truth_dir, const Sensor& sensor) {
  const fs::path dir = truth_dir / sensor.name;
  const ExpectedSize depth{sensor.depth_camera.width, sensor.depth_camera.height};
  const ExpectedSize color{sensor.color_camera.width, sensor.color_camera.height};
  TruthSensorImages images;
  images.depth_m = ReadExr(dir / "depth.exr", depth);
  HAIRLAB_CHECK(images.depth_m.channels() == 1, (dir / "depth.exr").string(),
                ": expected one channel, got ", images.depth_m.channels());
  images.hair_mask = ReadMask8(dir / "hair_mask.png", color);
  images.orientation = ReadExr(dir / "orientation.exr", color);
  HAIRLAB_CHECK(images.orientation.channels() == 1, (dir / "orientation.exr").string(),
                ": expected one channel, got ", images.orientation.channels());
  images.strand_id = ReadExrUint(dir / "strand_id.exr", color);
  return images;
}

}  // namespace hairlab
