#include "core/capture.h"

#include <array>
#include <cmath>
#include <exception>
#include <map>
#include <set>

#include <opencv2/core.hpp>

#include "core/error.h"
#include "core/fs.h"
#include "core/image_io.h"
#include "core/parallel.h"

namespace fs = std::filesystem;

namespace hairlab {

namespace {

constexpr const char* kFormat = "hairlab.capture";

void CheckKeys(const Json& j, const std::vector<std::string>& keys, const std::string& where) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool known = false;
    for (const auto& k : keys) known = known || it.key() == k;
    if (!known) {
      std::string valid;
      for (const auto& k : keys) valid += valid.empty() ? k : ", " + k;
      Fail(where, ": unknown key '", it.key(), "' (valid: ", valid, ")");
    }
  }
}

// Sensor names are folder names inside the capture.
void CheckSensorName(const std::string& name, const std::string& where) {
  HAIRLAB_CHECK(!name.empty() && name.size() <= 64, where, " must be 1 to 64 characters, got \"",
                name, "\"");
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-';
    HAIRLAB_CHECK(ok, where, " may hold only letters, digits, '_' and '-', got \"", name, "\"");
  }
  HAIRLAB_CHECK(name != "preview" && name != "truth", where, " \"", name,
                "\" is reserved (a capture's preview/ and truth/ folders)");
}

fs::path ColorPath(const fs::path& sensor_dir) {
  const fs::path png = sensor_dir / "color.png";
  const fs::path jpg = sensor_dir / "color.jpg";
  std::error_code ec;
  const bool has_png = fs::exists(png, ec);
  const bool has_jpg = fs::exists(jpg, ec);
  HAIRLAB_CHECK(!(has_png && has_jpg), sensor_dir.string(),
                ": holds both color.png and color.jpg (expected one)");
  HAIRLAB_CHECK(has_png || has_jpg, sensor_dir.string(),
                ": missing color.jpg (or color.png)");
  return has_png ? png : jpg;
}

void CheckPresent(const fs::path& file, const std::string& sensor) {
  std::error_code ec;
  HAIRLAB_CHECK(fs::is_regular_file(file, ec), file.string(), ": missing (capture.json lists sensor '",
                sensor, "')");
}

ExpectedSize SizeOf(const CameraModel& c) { return {c.width, c.height}; }

// True when the three channels of a BGR image are equal (a grey image).
bool IsGrey(const cv::Mat& bgr) {
  for (int y = 0; y < bgr.rows; ++y) {
    const cv::Vec3b* row = bgr.ptr<cv::Vec3b>(y);
    for (int x = 0; x < bgr.cols; ++x) {
      if (row[x][0] != row[x][1] || row[x][0] != row[x][2]) return false;
    }
  }
  return true;
}

}  // namespace

const Sensor& CaptureInfo::GetSensor(const std::string& name) const {
  const int i = SensorIndex(name);
  if (i < 0) {
    std::string have;
    for (const auto& s : sensors) have += have.empty() ? s.name : ", " + s.name;
    Fail("capture ", capture_id, ": no sensor '", name, "' (sensors: ", have, ")");
  }
  return sensors[i];
}

int CaptureInfo::SensorIndex(const std::string& name) const {
  for (size_t i = 0; i < sensors.size(); ++i) {
    if (sensors[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

Json CaptureInfoToJson(const CaptureInfo& info) {
  Json j = Json::object();
  j["format"] = kFormat;
  j["version"] = info.format_version;
  j["capture_id"] = info.capture_id;
  j["provenance"] = info.provenance;
  j["units"] = {{"length", "m"}, {"depth", "mm"}};
  j["reference_sensor"] = info.reference_sensor;
  Json sensors = Json::array();
  for (const Sensor& s : info.sensors) {
    Json js = Json::object();
    js["name"] = s.name;
    js["depth_camera"] = CameraToJson(s.depth_camera);
    js["color_camera"] = CameraToJson(s.color_camera);
    js["color_from_depth"] = RigidToJson(s.color_from_depth);
    js["world_from_depth"] = RigidToJson(s.world_from_depth);
    js["depth_offset_mm"] = s.depth_offset_mm;
    sensors.push_back(js);
  }
  j["sensors"] = sensors;
  j["source"] = info.source.is_null() ? Json::object() : info.source;
  return j;
}

CaptureInfo CaptureInfoFromJson(const Json& j, const std::string& where) {
  HAIRLAB_CHECK(j.is_object(), where, ": expected a JSON object");
  CheckKeys(j,
            {"format", "version", "capture_id", "provenance", "units", "reference_sensor",
             "sensors", "source"},
            where);
  CaptureInfo info;
  const std::string format = JsonString(JsonAt(j, "format", where), where + ": format");
  HAIRLAB_CHECK(format == kFormat, where, ": format must be \"", kFormat, "\", got \"", format,
                "\"");
  const int64_t version = JsonInt(JsonAt(j, "version", where), where + ": version");
  HAIRLAB_CHECK(version == kCaptureFormatVersion, where, ": version ", version,
                " is not supported (this hairlab reads version ", kCaptureFormatVersion, ")");
  info.format_version = static_cast<int>(version);
  info.capture_id = JsonString(JsonAt(j, "capture_id", where), where + ": capture_id");
  HAIRLAB_CHECK(!info.capture_id.empty(), where, ": capture_id must not be empty");
  info.provenance = JsonString(JsonAt(j, "provenance", where), where + ": provenance");
  HAIRLAB_CHECK(info.provenance == "synthetic" || info.provenance == "real", where,
                ": provenance must be \"synthetic\" or \"real\", got \"", info.provenance, "\"");
  const Json& units = JsonAt(j, "units", where);
  HAIRLAB_CHECK(units.is_object(), where, ": units must be an object");
  CheckKeys(units, {"length", "depth"}, where + ": units");
  const std::string length = JsonString(JsonAt(units, "length", where + ": units"),
                                        where + ": units.length");
  const std::string depth = JsonString(JsonAt(units, "depth", where + ": units"),
                                       where + ": units.depth");
  HAIRLAB_CHECK(length == "m", where, ": units.length must be \"m\", got \"", length, "\"");
  HAIRLAB_CHECK(depth == "mm", where, ": units.depth must be \"mm\", got \"", depth, "\"");
  info.reference_sensor =
      JsonString(JsonAt(j, "reference_sensor", where), where + ": reference_sensor");

  const Json& sensors = JsonAt(j, "sensors", where);
  HAIRLAB_CHECK(sensors.is_array() && !sensors.empty(), where,
                ": sensors must be a non-empty list");
  HAIRLAB_CHECK(sensors.size() <= 8, where, ": at most 8 sensors, got ", sensors.size());
  std::set<std::string> names;
  for (size_t i = 0; i < sensors.size(); ++i) {
    const std::string sw = StrCat(where, ": sensors[", i, "]");
    const Json& js = sensors[i];
    HAIRLAB_CHECK(js.is_object(), sw, " must be an object");
    CheckKeys(js,
              {"name", "depth_camera", "color_camera", "color_from_depth", "world_from_depth",
               "depth_offset_mm"},
              sw);
    Sensor s;
    s.name = JsonString(JsonAt(js, "name", sw), sw + ".name");
    CheckSensorName(s.name, sw + ".name");
    HAIRLAB_CHECK(names.insert(s.name).second, sw, ".name \"", s.name, "\" is used twice");
    s.depth_camera = CameraFromJson(JsonAt(js, "depth_camera", sw), sw + ".depth_camera");
    s.color_camera = CameraFromJson(JsonAt(js, "color_camera", sw), sw + ".color_camera");
    s.color_from_depth =
        RigidFromJson(JsonAt(js, "color_from_depth", sw), sw + ".color_from_depth");
    s.world_from_depth =
        RigidFromJson(JsonAt(js, "world_from_depth", sw), sw + ".world_from_depth");
    const Json& off = JsonAt(js, "depth_offset_mm", sw);
    HAIRLAB_CHECK(off.is_number(), sw, ".depth_offset_mm must be a finite number, got ", off.dump());
    s.depth_offset_mm = off.get<double>();
    HAIRLAB_CHECK(std::isfinite(s.depth_offset_mm) && std::abs(s.depth_offset_mm) < 1000, sw,
                  ".depth_offset_mm must be finite and below 1000 mm in magnitude, got ",
                  s.depth_offset_mm);
    info.sensors.push_back(std::move(s));
  }
  HAIRLAB_CHECK(info.SensorIndex(info.reference_sensor) >= 0, where, ": reference_sensor \"",
                info.reference_sensor, "\" is not among the sensors");
  if (j.contains("source")) {
    HAIRLAB_CHECK(j["source"].is_object(), where, ": source must be an object");
    info.source = j["source"];
  }
  return info;
}

CaptureInfo ReadCaptureInfo(const fs::path& dir) {
  std::error_code ec;
  HAIRLAB_CHECK(fs::is_directory(dir, ec), dir.string(), ": no such capture folder");
  const fs::path json_path = dir / "capture.json";
  HAIRLAB_CHECK(fs::is_regular_file(json_path, ec), json_path.string(),
                ": missing (not a capture folder?)");
  CaptureInfo info = CaptureInfoFromJson(ReadJsonFile(json_path), json_path.string());
  for (const Sensor& s : info.sensors) {
    const fs::path sdir = dir / s.name;
    HAIRLAB_CHECK(fs::is_directory(sdir, ec), sdir.string(),
                  ": missing sensor folder (capture.json lists sensor '", s.name, "')");
    CheckPresent(sdir / "depth.png", s.name);
    CheckPresent(sdir / "ir.png", s.name);
    ColorPath(sdir);
  }
  return info;
}

SensorFrames ReadSensorFrames(const fs::path& dir, const Sensor& sensor) {
  const fs::path sdir = dir / sensor.name;
  SensorFrames frames;
  const fs::path color_path = ColorPath(sdir);
  const fs::path mask_path = sdir / "mask.png";
  std::error_code ec;
  const bool has_mask = fs::exists(mask_path, ec);
  // The four decodes are independent: run them side by side (reading sits on
  // every reconstruct). Exceptions are carried out of the workers.
  std::exception_ptr errors[4];
  ParallelFor(0, has_mask ? 4 : 3, [&](int64_t i) {
    try {
      switch (i) {
        case 0: frames.depth_mm = ReadPng16(sdir / "depth.png", SizeOf(sensor.depth_camera)); break;
        case 1: frames.ir = ReadPng16(sdir / "ir.png", SizeOf(sensor.depth_camera)); break;
        case 2: frames.color = ReadColor8(color_path, SizeOf(sensor.color_camera)); break;
        case 3: frames.mask = ReadMask8(mask_path, SizeOf(sensor.color_camera)); break;
      }
    } catch (...) {
      errors[i] = std::current_exception();
    }
  });
  for (const auto& e : errors) {
    if (e) std::rethrow_exception(e);
  }
  return frames;
}

bool HasTruth(const fs::path& dir) {
  std::error_code ec;
  return fs::is_directory(dir / "truth", ec);
}

DepthStats ComputeDepthStats(const cv::Mat& depth_mm) {
  HAIRLAB_CHECK(depth_mm.type() == CV_16UC1, "ComputeDepthStats: expected a CV_16UC1 image");
  DepthStats st;
  st.total = static_cast<int64_t>(depth_mm.total());
  // A histogram gives the exact median of 16-bit values in one pass.
  std::vector<int64_t> histogram(65536, 0);
  for (int y = 0; y < depth_mm.rows; ++y) {
    const uint16_t* row = depth_mm.ptr<uint16_t>(y);
    for (int x = 0; x < depth_mm.cols; ++x) ++histogram[row[x]];
  }
  st.valid = st.total - histogram[0];
  st.valid_share = st.total > 0 ? static_cast<double>(st.valid) / st.total : 0.0;
  if (st.valid == 0) return st;
  // Median of an even count: the mean of the two middle values.
  const int64_t lo_rank = (st.valid - 1) / 2, hi_rank = st.valid / 2;
  int64_t seen = 0;
  double lo = -1, hi = -1;
  for (int v = 1; v < 65536 && hi < 0; ++v) {
    if (histogram[v] == 0) continue;
    if (lo < 0 && seen + histogram[v] > lo_rank) lo = v;
    if (seen + histogram[v] > hi_rank) hi = v;
    seen += histogram[v];
  }
  st.median_mm = 0.5 * (lo + hi);
  return st;
}

struct CaptureWriter::Impl {
  explicit Impl(const fs::path& dir) : staging(dir) {}
  StagingDir staging;
  // Sizes written per sensor: depth (w, h) and color (w, h), checked at Commit.
  std::map<std::string, std::array<int, 4>> written;
};

CaptureWriter::CaptureWriter(const fs::path& dir) : impl_(new Impl(dir)) {}

CaptureWriter::~CaptureWriter() { delete impl_; }

fs::path CaptureWriter::TruthDir() const { return impl_->staging.path() / "truth"; }

fs::path CaptureWriter::StagingPath() const { return impl_->staging.path(); }

void CaptureWriter::WriteFrames(const std::string& sensor, const SensorFrames& frames,
                                int jpeg_quality, bool color_as_png) {
  const std::string where = StrCat(impl_->staging.target().string(), "/", sensor);
  CheckSensorName(sensor, StrCat(where, ": sensor name"));
  HAIRLAB_CHECK(frames.depth_mm.type() == CV_16UC1, where, ": depth_mm must be CV_16UC1");
  HAIRLAB_CHECK(frames.ir.type() == CV_16UC1, where, ": ir must be CV_16UC1");
  HAIRLAB_CHECK(frames.ir.size() == frames.depth_mm.size(), where,
                ": ir and depth must have the same size");
  HAIRLAB_CHECK(frames.color.type() == CV_8UC3, where, ": color must be CV_8UC3 BGR");
  HAIRLAB_CHECK(frames.mask.empty() || (frames.mask.type() == CV_8UC1 &&
                                        frames.mask.size() == frames.color.size()),
                where, ": mask must be CV_8UC1 of the color size");
  const fs::path sdir = impl_->staging.path() / sensor;
  fs::create_directories(sdir);
  WritePng(sdir / "depth.png", frames.depth_mm);
  WritePng(sdir / "ir.png", frames.ir);
  if (color_as_png) {
    // A grey recording stays a grey PNG (ReadColor8 expands it): a third of the bytes.
    if (IsGrey(frames.color)) {
      cv::Mat grey;
      cv::extractChannel(frames.color, grey, 0);
      WritePng(sdir / "color.png", grey);
    } else {
      WritePng(sdir / "color.png", frames.color);
    }
  } else {
    WriteJpeg(sdir / "color.jpg", frames.color, jpeg_quality);
  }
  if (!frames.mask.empty()) WritePng(sdir / "mask.png", frames.mask);
  impl_->written[sensor] = {frames.depth_mm.cols, frames.depth_mm.rows, frames.color.cols,
                            frames.color.rows};
}

void CaptureWriter::WritePreview(const std::string& sensor, const cv::Mat& preview_bgr) {
  WritePng(impl_->staging.path() / "preview" / (sensor + ".png"), preview_bgr);
}

void CaptureWriter::Commit(const CaptureInfo& info) {
  const std::string where = impl_->staging.target().string();
  // Round-trip through JSON so what is committed is exactly what a reader accepts.
  const Json j = CaptureInfoToJson(info);
  CaptureInfoFromJson(j, where + "/capture.json");
  for (const Sensor& s : info.sensors) {
    auto it = impl_->written.find(s.name);
    HAIRLAB_CHECK(it != impl_->written.end(), where, ": sensor '", s.name,
                  "' is in capture.json but its frames were not written");
    const auto& w = it->second;
    HAIRLAB_CHECK(w[0] == s.depth_camera.width && w[1] == s.depth_camera.height, where, "/",
                  s.name, ": depth frames are ", w[0], "x", w[1], " but the depth camera is ",
                  s.depth_camera.width, "x", s.depth_camera.height);
    HAIRLAB_CHECK(w[2] == s.color_camera.width && w[3] == s.color_camera.height, where, "/",
                  s.name, ": color frame is ", w[2], "x", w[3], " but the color camera is ",
                  s.color_camera.width, "x", s.color_camera.height);
  }
  for (const auto& [name, size] : impl_->written) {
    HAIRLAB_CHECK(info.SensorIndex(name) >= 0, where, ": frames of sensor '", name,
                  "' were written but capture.json does not list it");
  }
  WriteJsonFile(impl_->staging.path() / "capture.json", j);
  impl_->staging.Commit();
}

}  // namespace hairlab
