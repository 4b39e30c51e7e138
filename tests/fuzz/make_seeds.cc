// Writes the seed corpora of the harnesses in tests/fuzz/ (scripts/fuzz.sh
// runs it before fuzzing): small valid files of every format, written by
// hairlab's own writers or laid out as the bad-input tests lay them out
// (core/hair_io_test.cc, sim/mesh_test.cc), a few truncations of each, and
// the repository's own scene, study and config files.
//
//   make_seeds SOURCE_DIR OUT_DIR    writes OUT_DIR/<harness>/<seed>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/capture.h"
#include "core/error.h"
#include "core/fs.h"
#include "core/hair.h"
#include "core/hair_io.h"
#include "core/hair_io_testing.h"
#include "core/json_io.h"
#include "core/options.h"
#include "core/sensor.h"
#include "core/transform.h"

namespace hairlab {
namespace {

namespace fs = std::filesystem;

void Put(const fs::path& dir, const std::string& name, const std::string& bytes) {
  fs::create_directories(dir);
  std::ofstream f(dir / name, std::ios::binary);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// A valid file, then its first half and all but its last byte (the
// truncations the bad-input tests make of every binary format).
void PutWithCuts(const fs::path& dir, const std::string& name, const std::string& bytes) {
  Put(dir, name, bytes);
  if (bytes.size() > 2) {
    Put(dir, "half_" + name, bytes.substr(0, bytes.size() / 2));
    Put(dir, "short_" + name, bytes.substr(0, bytes.size() - 1));
  }
}

template <class T>
void Append(std::string* s, const T& v) {
  s->append(reinterpret_cast<const char*>(&v), sizeof(T));
}

HairModel SmallModel(bool attributes, bool empty_strand) {
  HairModel h;
  for (int s = 0; s < 3; ++s) {
    std::vector<Eigen::Vector3f> p;
    std::vector<float> r;
    std::vector<Eigen::Vector3f> c;
    const int n = empty_strand && s == 1 ? 0 : 2 + s;
    for (int k = 0; k < n; ++k) {
      p.emplace_back(0.01f * s + 0.001f * k, 0.02f * std::sin(0.5f * k), -0.003f * k);
      r.push_back(2e-5f);
      c.emplace_back(0.2f, 0.4f + 0.1f * s, 1.0f);
    }
    if (attributes) {
      h.AddStrand(p, r, c);
    } else {
      h.AddStrand(p);
    }
  }
  return h;
}

std::string Written(const fs::path& scratch, const std::string& ext, const HairModel& h,
                    bool ascii = false) {
  const fs::path p = scratch / ("model" + ext);
  HairWriteOptions opt;
  opt.ply_ascii = ascii;
  WriteHair(p, h, opt);
  return ReadFileBytes(p);
}

// CT2Hair .bin: int32 strand count, then per strand an int32 point count and
// 7 floats a point.
std::string Ct2Hair() {
  std::string bin;
  Append(&bin, int32_t{2});
  for (int s = 0; s < 2; ++s) {
    Append(&bin, int32_t{3});
    for (int k = 0; k < 21; ++k) Append(&bin, 0.1f * k);
  }
  return bin;
}

void HairSeeds(const fs::path& out, const fs::path& scratch) {
  for (const std::string ext : {".hair", ".data", ".ply"}) {
    const fs::path dir = out / ("hair" + ext.substr(1));
    PutWithCuts(dir, "attributes" + ext, Written(scratch, ext, SmallModel(true, false)));
    PutWithCuts(dir, "plain" + ext, Written(scratch, ext, SmallModel(false, true)));
  }
  const fs::path ply = out / "hairply";
  PutWithCuts(ply, "ascii.ply", Written(scratch, ".ply", SmallModel(true, false), true));
  // Another element before the strands, big-endian.
  Put(ply, "big_endian.ply",
      std::string("ply\nformat binary_big_endian 1.0\nelement camera 1\nproperty int id\n"
                  "element vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
                  "element strand 1\nproperty int nsegs\nend_header\n") +
          std::string("\0\0\0\x07", 4) + std::string(24, '\0') + std::string("\0\0\0\x01", 4));
  PutWithCuts(out / "hairbin", "two.bin", Ct2Hair());
  PutWithCuts(out / "hairtfx", "v3.tfx", MakeTfx(3, 2, 4));
  PutWithCuts(out / "hairtfx", "v4.tfx", MakeTfx(4, 3, 2));
}

void MeshSeeds(const fs::path& out) {
  const fs::path obj = out / "meshobj";
  Put(obj, "tetra.obj",
      "# tetrahedron\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
      "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
  Put(obj, "forms.obj",
      "o quad\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\n"
      "g g1\nusemtl m\ns off\nf 1/1/1 2/2/1 3/3/1 4/1/1\nf -4//1 -2//1 -1//1\nf 1/1 2/2 3/3\n");
  Put(obj, "bad_index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
  const fs::path ply = out / "meshply";
  const std::string head =
      "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 2\nproperty list uchar int vertex_indices\nend_header\n";
  Put(ply, "ascii.ply",
      "ply\nformat ascii 1.0\ncomment quad\n" + head +
          "0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n");
  std::string le = "ply\nformat binary_little_endian 1.0\n" + head;
  const float v[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  for (const auto& p : v)
    for (float c : p) Append(&le, c);
  for (const int32_t f : {0, 1, 2, 0, 2, 3}) {
    if (f == 0) Append(&le, uint8_t{3});
    Append(&le, f);
  }
  PutWithCuts(ply, "binary.ply", le);
  Put(ply, "quad_index.ply",
      "ply\nformat ascii 1.0\nelement vertex 4\nproperty double x\nproperty double y\n"
      "property double z\nproperty uchar red\nelement face 1\n"
      "property list uchar uint vertex_index\nend_header\n"
      "0 0 0 1\n1 0 0 2\n1 1 0 3\n0 1 0 4\n4 0 1 2 3\n");
}

void JsonSeeds(const fs::path& source, const fs::path& out) {
  for (const auto& e : fs::directory_iterator(source / "scenes")) {
    if (e.path().extension() != ".json") continue;
    Put(out / "scene", e.path().filename().string(), ReadFileBytes(e.path()));
    Put(out / "options", "scene_" + e.path().filename().string(), ReadFileBytes(e.path()));
  }
  for (const fs::path sub : {"experiments/studies", "experiments/splits"}) {
    if (!fs::is_directory(source / sub)) continue;
    for (const auto& e : fs::directory_iterator(source / sub))
      if (e.path().extension() == ".json")
        Put(out / "study", e.path().filename().string(), ReadFileBytes(e.path()));
  }
  if (fs::is_directory(source / "configs"))
    for (const auto& e : fs::directory_iterator(source / "configs"))
      if (e.path().extension() == ".json")
        Put(out / "options", "config_" + e.path().filename().string(), ReadFileBytes(e.path()));
  // Reconstruct options: each study's fixed sets and the first value of each
  // of its axes, as --set lines (the reconstruct tree's defaults are not
  // written here, so that the seed writer needs no recon build).
  std::string sets;
  for (const auto& e : fs::directory_iterator(source / "experiments" / "studies")) {
    if (e.path().extension() != ".json") continue;
    const Json study = ReadJsonFile(e.path());
    if (study.contains("set"))
      for (const auto& s : study["set"]) sets += s.get<std::string>() + "\n";
    if (study.contains("axes"))
      for (auto it = study["axes"].begin(); it != study["axes"].end(); ++it)
        if (it.key().rfind("scene.", 0) != 0 && it.key().find('+') == std::string::npos &&
            it.value().is_array() && !it.value().empty())
          sets += it.key() + "=" + it.value()[0].dump() + "\n";
  }
  Put(out / "options", "study_sets.json", "{}\n--\n" + sets);
  Put(out / "options", "nested.json",
      "{\"orientation\": {\"num_orientations\": 36, \"continuous\": true},\n"
      " \"connect3d\": {\"a\": 5, \"b\": 40.0, \"g\": 0.5, \"cone_angle_deg\": 30},\n"
      " \"mask\": {\"use_capture_mask\": false}}\n--\nconnect3d.a=7\n");
  Put(out / "options", "evaluate.json",
      "{\"strands\": {\"resample_step_mm\": 1.0, \"consistency_threshold\": \"3mm_30deg\"},\n"
      " \"null_model\": {\"enabled\": true, \"gravity\": [0, -1, 0]}, \"wisp_cell_mm\": 10}\n"
      "--\nnull_model.enabled=false\n");
  Put(out / "options", "sets_only.json", "{}\n--\nrig.sensor_count=2\nseed=7\n");

  // capture.json and rig.json of a three-sensor rig laid out as the default
  // scene's (Kinect v2 factory cameras, back / left / right at 0.8 m), in the
  // form simulate writes them.
  CaptureInfo info;
  info.capture_id = "sim-0123456789abcdef";
  info.provenance = "synthetic";
  info.reference_sensor = "back";
  RigPoses rig;
  rig.reference_sensor = "back";
  const struct {
    const char* name;
    Eigen::Vector3d eye;
  } placements[] = {{"back", {0.0, 0.0, -0.8}}, {"left", {0.8, 0.0, -0.05}}, {"right", {-0.8, 0.0, -0.05}}};
  for (const auto& p : placements) {
    Sensor s;
    s.name = p.name;
    s.depth_camera = CameraModel::KinectV2Depth();
    s.color_camera = CameraModel::KinectV2Color();
    s.color_from_depth = Rigid3::FromAxisAngle(Eigen::Vector3d(0, 0.01, 0), {-0.052, -0.0005, 0.0009});
    s.world_from_depth =
        Rigid3::CameraLookAt(p.eye, Eigen::Vector3d(0, -0.05, 0), Eigen::Vector3d(0, 1, 0)).Inverse();
    s.depth_offset_mm = -20.1;
    info.sensors.push_back(s);
    SensorPose pose;
    pose.world_from_depth = s.world_from_depth;
    pose.depth_offset_mm = s.depth_offset_mm;
    pose.has_color_from_depth = rig.sensors.empty();
    pose.color_from_depth = s.color_from_depth;
    rig.sensors[s.name] = pose;
  }
  info.source = Json::object();
  info.source["scene"] = "default";
  info.source["seed"] = 1;
  Put(out / "capture", "capture.json", CaptureInfoToJson(info).dump(2));
  Put(out / "capture", "rig.json", RigPosesToJson(rig).dump(2));
}

}  // namespace
}  // namespace hairlab

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: make_seeds SOURCE_DIR OUT_DIR\n");
    return 2;
  }
  try {
    const std::filesystem::path out = argv[2];
    const std::filesystem::path scratch = out / ".scratch";
    std::filesystem::create_directories(scratch);
    hairlab::HairSeeds(out, scratch);
    hairlab::MeshSeeds(out);
    hairlab::JsonSeeds(argv[1], out);
    std::filesystem::remove_all(scratch);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make_seeds: %s\n", e.what());
    return 1;
  }
  return 0;
}
