// iai_kinect2 recordings to a capture folder.
//
// The mirroring, kept straight: libfreenect2 delivers every Kinect v2 frame
// mirrored (libfreenect2 GitHub thread 172; iai_kinect2's author: "all images are
// mirrored, you can flip them using cv::flip(image, mirrored, 1)"), and
// kinect2_bridge applies exactly that cv::flip(..., 1) to the color, IR and
// depth images before publishing them. The frames that kinect2_calibration
// records, and the calibration it computes from them, are therefore in the
// true (unmirrored) camera frame: x right, y down, z forward, right-handed,
// like every other hairlab camera. The importer keeps images and
// calibration exactly as saved and records "mirrored": false with the
// reasoning in capture.json's source. (The alternative -- treating the saved
// frames as mirrored and flipping them "back" with cx -> width - 1 - cx,
// p2 -> -p2 and the extrinsics conjugated by diag(-1, 1, 1) -- would be as
// self-consistent, but would mirror the scene: curls would change
// handedness.) Image content alone cannot tell a mirror image; the code trail
// above is the evidence. What the data can show is that depth, color and
// calib_pose.yaml agree as saved: the checkerboard's depth points project onto
// its color corners, 30 mm apart and coplanar to 1.4 mm, and stop doing so
// when the depth image alone is flipped (iai_import_test.cc).
//
// calib_pose.yaml: kinect2_calibration calls cv::stereoCalibrate(board,
// pointsIr, pointsColor, ...), whose R, T map camera-1 (IR) points into
// camera 2 (color): p_color = R p_ir + T. So rotation/translation is
// color_from_depth, in metres. kinect2_bridge's depth registration uses it
// the same way (depth point -> rotation * p + translation -> color pixel).
//
// calib_depth.yaml: depthShift (mm) is added to the raw depth by
// kinect2_bridge (depth.convertTo(..., 1, depthShift)); it becomes
// depth_offset_mm unchanged.
#include "core/iai_import.h"

#include <cmath>
#include <cstdio>
#include <set>

#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>

#include "core/error.h"
#include "core/fs.h"
#include "core/image_io.h"

namespace fs = std::filesystem;

namespace hairlab {

namespace {

// iai_kinect2 calibrates at the Kinect v2's native sizes (kinect2_calibration:
// sizeColor(1920, 1080), sizeIr(512, 424)).
constexpr int kDepthWidth = 512, kDepthHeight = 424;
constexpr int kColorWidth = 1920, kColorHeight = 1080;

cv::FileStorage OpenYaml(const fs::path& path) {
  std::error_code ec;
  HAIRLAB_CHECK(fs::is_regular_file(path, ec), path.string(), ": missing (an iai_kinect2 "
                "recording holds calib_color.yaml, calib_ir.yaml, calib_pose.yaml, calib_depth.yaml)");
  HAIRLAB_CHECK(fs::file_size(path, ec) > 0, path.string(), ": empty file (expected OpenCV FileStorage YAML)");
  cv::FileStorage file;
  try {
    file.open(path.string(), cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    Fail(path.string(), ": not valid OpenCV FileStorage YAML: ", e.what());
  }
  HAIRLAB_CHECK(file.isOpened(), path.string(), ": cannot be read as OpenCV FileStorage YAML");
  return file;
}

cv::Mat ReadMatrix(const cv::FileStorage& file, const char* key, const fs::path& path, int rows,
                   int cols_or_count) {
  cv::Mat m;
  try {
    const cv::FileNode node = file[key];
    HAIRLAB_CHECK(!node.empty() && !node.isNone(), path.string(), ": missing '", key, "'");
    node >> m;
  } catch (const cv::Exception& e) {
    Fail(path.string(), ": '", key, "' is not a matrix: ", e.what());
  }
  HAIRLAB_CHECK(!m.empty(), path.string(), ": '", key, "' is empty or not a matrix");
  cv::Mat d;
  m.convertTo(d, CV_64F);
  if (rows > 0) {
    HAIRLAB_CHECK(d.rows == rows && d.cols == cols_or_count, path.string(), ": '", key,
                  "' must be ", rows, "x", cols_or_count, ", got ", d.rows, "x", d.cols);
  } else {
    HAIRLAB_CHECK(static_cast<int>(d.total()) >= cols_or_count && (d.rows == 1 || d.cols == 1),
                  path.string(), ": '", key, "' must be a vector of at least ", cols_or_count,
                  " values, got ", d.rows, "x", d.cols);
  }
  for (int i = 0; i < static_cast<int>(d.total()); ++i) {
    const double v = d.at<double>(i);
    HAIRLAB_CHECK(std::isfinite(v), path.string(), ": '", key, "' element ", i,
                  " must be finite, got ", v);
  }
  return d;
}

CameraModel ReadIaiCamera(const fs::path& path, int width, int height) {
  cv::FileStorage file = OpenYaml(path);
  const cv::Mat k = ReadMatrix(file, "cameraMatrix", path, 3, 3);
  const cv::Mat dist = ReadMatrix(file, "distortionCoefficients", path, 0, 5);
  // iai_kinect2's optional rational model has 8 coefficients; hairlab's has 5.
  for (int i = 5; i < static_cast<int>(dist.total()); ++i) {
    HAIRLAB_CHECK(dist.at<double>(i) == 0, path.string(), ": distortionCoefficients has ",
                  dist.total(), " values (rational model); hairlab supports k1 k2 p1 p2 k3 only");
  }
  HAIRLAB_CHECK(k.at<double>(0, 1) == 0 && k.at<double>(1, 0) == 0 && k.at<double>(2, 0) == 0 &&
                    k.at<double>(2, 1) == 0 && k.at<double>(2, 2) == 1,
                path.string(), ": cameraMatrix must be [fx 0 cx; 0 fy cy; 0 0 1]");
  CameraModel c;
  c.width = width;
  c.height = height;
  c.fx = k.at<double>(0, 0);
  c.fy = k.at<double>(1, 1);
  c.cx = k.at<double>(0, 2);
  c.cy = k.at<double>(1, 2);
  c.distortion = {dist.at<double>(0), dist.at<double>(1), dist.at<double>(2), dist.at<double>(3),
                  dist.at<double>(4)};
  c.Validate(path.string() + ": camera");
  return c;
}

void CheckSensorName(const std::string& name) {
  HAIRLAB_CHECK(!name.empty(), "iai import: empty sensor name");
  for (char ch : name) {
    HAIRLAB_CHECK((ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ||
                      ch == '_' || ch == '-',
                  "iai import: sensor name '", name,
                  "' may hold only letters, digits, '_' and '-'");
  }
}

// FNV-1a, 64 bit: a stable content hash for capture ids (not security).
struct Fnv1a {
  uint64_t h = 1469598103934665603ull;
  void Add(std::string_view bytes) {
    for (unsigned char c : bytes) {
      h ^= c;
      h *= 1099511628211ull;
    }
    // A separator, so ("ab", "c") and ("a", "bc") differ.
    h ^= 0xFF;
    h *= 1099511628211ull;
  }
  std::string Hex() const {
    char buf[17];
    std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(h));
    return buf;
  }
};

fs::path FramePath(const IaiRecording& r, const char* kind, const char* ext) {
  return r.dir / StrCat(r.frame, "_sync_", kind, ext);
}

}  // namespace

Sensor ReadIaiCalibration(const fs::path& dir, const std::string& sensor_name) {
  Sensor s;
  s.name = sensor_name;
  s.depth_camera = ReadIaiCamera(dir / "calib_ir.yaml", kDepthWidth, kDepthHeight);
  s.color_camera = ReadIaiCamera(dir / "calib_color.yaml", kColorWidth, kColorHeight);
  {
    const fs::path path = dir / "calib_pose.yaml";
    cv::FileStorage file = OpenYaml(path);
    const cv::Mat r = ReadMatrix(file, "rotation", path, 3, 3);
    const cv::Mat t = ReadMatrix(file, "translation", path, 0, 3);
    HAIRLAB_CHECK(t.total() == 3, path.string(), ": 'translation' must hold 3 values");
    Json j = Json::object();
    j["rotation"] = Json::array();
    for (int i = 0; i < 3; ++i) {
      j["rotation"].push_back({r.at<double>(i, 0), r.at<double>(i, 1), r.at<double>(i, 2)});
    }
    j["translation_m"] = {t.at<double>(0), t.at<double>(1), t.at<double>(2)};
    // stereoCalibrate's rotation is orthonormal to ~1e-15; RigidFromJson checks it.
    s.color_from_depth = RigidFromJson(j, path.string() + ": rotation/translation");
    const double baseline = s.color_from_depth.translation.norm();
    HAIRLAB_CHECK(baseline < 0.5, path.string(), ": translation ", baseline,
                  " m is not a Kinect v2 IR-to-color baseline (about 0.052 m; metres expected)");
  }
  {
    const fs::path path = dir / "calib_depth.yaml";
    cv::FileStorage file = OpenYaml(path);
    const cv::FileNode node = file["depthShift"];
    HAIRLAB_CHECK(!node.empty() && (node.isReal() || node.isInt()), path.string(),
                  ": missing or non-numeric 'depthShift'");
    const double shift = static_cast<double>(node);
    HAIRLAB_CHECK(std::isfinite(shift) && std::abs(shift) < 1000, path.string(),
                  ": depthShift must be finite and below 1000 mm, got ", shift);
    s.depth_offset_mm = shift;
  }
  s.world_from_depth = Rigid3::Identity();
  return s;
}

CaptureInfo ImportIai(const IaiImportOptions& options, const fs::path& out) {
  HAIRLAB_CHECK(!options.recordings.empty(), "iai import: no recordings given");
  HAIRLAB_CHECK(options.recordings.size() <= 8, "iai import: at most 8 recordings, got ",
                options.recordings.size());
  CaptureInfo info;
  info.provenance = "real";
  std::set<std::string> names;
  std::vector<SensorFrames> all_frames;
  std::vector<std::string> color_bytes;
  std::vector<std::string> color_ext;
  Fnv1a hash;
  Json recordings = Json::array();
  for (size_t i = 0; i < options.recordings.size(); ++i) {
    IaiRecording r = options.recordings[i];
    if (r.sensor_name.empty()) r.sensor_name = StrCat("kinect", i);
    CheckSensorName(r.sensor_name);
    HAIRLAB_CHECK(names.insert(r.sensor_name).second, "iai import: sensor name '", r.sensor_name,
                  "' given twice");
    HAIRLAB_CHECK(!r.frame.empty() && r.frame.find('/') == std::string::npos,
                  "iai import: bad frame '", r.frame, "' (expected e.g. 0000)");
    std::error_code ec;
    HAIRLAB_CHECK(fs::is_directory(r.dir, ec), r.dir.string(), ": no such recording folder");
    Sensor s = ReadIaiCalibration(r.dir, r.sensor_name);

    SensorFrames frames;
    const fs::path depth_path = FramePath(r, "depth", ".png");
    const fs::path ir_path = FramePath(r, "ir", ".png");
    fs::path color_path = FramePath(r, "color", ".png");
    if (!fs::exists(color_path, ec) && fs::exists(FramePath(r, "color", ".jpg"), ec)) {
      color_path = FramePath(r, "color", ".jpg");
    }
    frames.depth_mm = ReadPng16(depth_path, {s.depth_camera.width, s.depth_camera.height});
    frames.ir = ReadPng16(ir_path, {s.depth_camera.width, s.depth_camera.height});
    frames.color = ReadColor8(color_path, {s.color_camera.width, s.color_camera.height});

    hash.Add(r.sensor_name);
    Json files = Json::array();
    for (const char* name : {"calib_color.yaml", "calib_ir.yaml", "calib_pose.yaml",
                             "calib_depth.yaml"}) {
      hash.Add(ReadFileBytes(r.dir / name));
      files.push_back(name);
    }
    hash.Add(ReadFileBytes(depth_path));
    hash.Add(ReadFileBytes(ir_path));
    std::string cbytes = ReadFileBytes(color_path);
    hash.Add(cbytes);
    for (const auto& p : {depth_path, ir_path, color_path}) files.push_back(p.filename().string());

    Json rec = Json::object();
    rec["sensor"] = r.sensor_name;
    // Only the folder's name: the capture must not depend on where the input lived.
    rec["folder"] = r.dir.filename().empty() ? r.dir.parent_path().filename().string()
                                             : r.dir.filename().string();
    rec["frame"] = r.frame;
    rec["files"] = files;
    rec["depth_shift_mm"] = s.depth_offset_mm;
    recordings.push_back(rec);

    info.sensors.push_back(std::move(s));
    all_frames.push_back(std::move(frames));
    color_ext.push_back(color_path.extension().string());
    color_bytes.push_back(std::move(cbytes));
  }
  info.reference_sensor = info.sensors.front().name;
  info.capture_id = options.capture_id.empty() ? "iai-" + hash.Hex() : options.capture_id;
  info.source = Json::object();
  info.source["importer"] = "iai_kinect2";
  info.source["mirrored"] = false;
  info.source["mirroring_note"] =
      "kinect2_bridge cv::flip()s libfreenect2's mirrored frames before saving, so images and "
      "calibration are kept as saved: the true, right-handed camera frame";
  info.source["color_from_depth"] = "calib_pose.yaml rotation/translation (stereoCalibrate of IR "
                                    "then color: p_color = R p_ir + t)";
  info.source["world_from_depth"] =
      info.sensors.size() > 1 ? "reference: identity; others: identity until calibrated"
                              : "identity (the reference sensor)";
  info.source["recordings"] = recordings;

  CaptureWriter writer(out);
  for (size_t i = 0; i < info.sensors.size(); ++i) {
    const bool png = color_ext[i] == ".png";
    writer.WriteFrames(info.sensors[i].name, all_frames[i], 95, png);
    // The color file's bytes go in unchanged: no recompression of the recording.
    const fs::path sdir = writer.StagingPath() / info.sensors[i].name;
    AtomicWriteFile(sdir / (png ? "color.png" : "color.jpg"), color_bytes[i]);
  }
  writer.Commit(info);
  return info;
}

}  // namespace hairlab
