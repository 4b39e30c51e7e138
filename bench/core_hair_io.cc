// Strand file throughput: read and write a 100k-strand x 100-point model (10M
// points, 120 MB of xyz) in each binary format; bytes/s are the file's bytes.
// CT2Hair .bin and TressFX .tfx (v3 float3, v4 float4) are read-only formats,
// so their files are written here by hand.
//
//   bench_core_hair_io --benchmark_min_time=0.2
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>

#include "bench/common.h"
#include "core/fs.h"
#include "core/hair.h"
#include "core/hair_io.h"

namespace hairlab {
namespace {

namespace fs = std::filesystem;

constexpr int kStrands = 100000;
constexpr int kPointsPerStrand = 100;

const HairModel& Model() {
  static const HairModel model = [] {
    HairModel h;
    h.Reserve(kStrands, int64_t{kStrands} * kPointsPerStrand);
    std::vector<Eigen::Vector3f> pts(kPointsPerStrand);
    for (int s = 0; s < kStrands; ++s) {
      const float a = 0.0001f * s;
      for (int k = 0; k < kPointsPerStrand; ++k)
        pts[k] = Eigen::Vector3f(0.1f * std::cos(a) + 0.001f * k, 0.1f * std::sin(a), -0.002f * k);
      h.AddStrand(pts);
    }
    return h;
  }();
  return model;
}

template <class T>
void Put(std::string* buf, size_t* pos, const T& v) {
  std::memcpy(buf->data() + *pos, &v, sizeof(T));
  *pos += sizeof(T);
}

// CT2Hair .bin: int32 strands; per strand int32 n, n x (xyz + 4 floats).
std::string MakeBin(const HairModel& h) {
  std::string buf(4 + 4 * h.NumStrands() + 28 * h.NumPoints(), '\0');
  size_t pos = 0;
  Put(&buf, &pos, static_cast<int32_t>(h.NumStrands()));
  for (int64_t i = 0; i < h.NumStrands(); ++i) {
    Put(&buf, &pos, static_cast<int32_t>(h.StrandSize(i)));
    for (const Eigen::Vector3f& p : h.Strand(i)) {
      Put(&buf, &pos, p);
      pos += 16;
    }
  }
  return buf;
}

// TressFX: v3 header 296 bytes (positions offset at byte 144), float3; v4
// header 160 bytes (positions offset at byte 12), float4.
std::string MakeTfx(const HairModel& h, int version) {
  const uint32_t header = version == 3 ? 296 : 160;
  const size_t stride = version == 3 ? 12 : 16;
  std::string buf(header + stride * h.NumPoints(), '\0');
  size_t pos = 0;
  Put(&buf, &pos, static_cast<float>(version));
  Put(&buf, &pos, static_cast<uint32_t>(h.NumStrands()));
  Put(&buf, &pos, static_cast<uint32_t>(kPointsPerStrand));
  std::memcpy(buf.data() + (version == 3 ? 144 : 12), &header, 4);
  pos = header;
  for (const Eigen::Vector3f& p : h.points) {
    Put(&buf, &pos, p);
    if (version == 4) Put(&buf, &pos, 1.0f);
  }
  return buf;
}

// The file to read for `name`, written once.
fs::path FileFor(const std::string& name) {
  const fs::path path = BenchScratchDir() / name;
  if (!fs::exists(path)) {
    if (name == "model.bin") {
      AtomicWriteFile(path, MakeBin(Model()));
    } else if (name == "model_v3.tfx") {
      AtomicWriteFile(path, MakeTfx(Model(), 3));
    } else if (name == "model_v4.tfx") {
      AtomicWriteFile(path, MakeTfx(Model(), 4));
    } else {
      WriteHair(path, Model());
    }
  }
  return path;
}

void BM_Read(benchmark::State& state, const std::string& name) {
  const fs::path path = FileFor(name);
  const int64_t bytes = static_cast<int64_t>(fs::file_size(path));
  for (auto _ : state) {
    HairModel h = ReadHair(path);
    benchmark::DoNotOptimize(h.points.data());
    if (h.NumPoints() != Model().NumPoints()) state.SkipWithError("wrong point count");
  }
  state.SetBytesProcessed(state.iterations() * bytes);
  state.counters["points"] = static_cast<double>(Model().NumPoints());
}

void BM_Write(benchmark::State& state, const std::string& name) {
  const HairModel& h = Model();
  const fs::path path = BenchScratchDir() / ("w_" + name);
  for (auto _ : state) WriteHair(path, h);
  state.SetBytesProcessed(state.iterations() * static_cast<int64_t>(fs::file_size(path)));
  fs::remove(path);
}

BENCHMARK_CAPTURE(BM_Read, hair, std::string("model.hair"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Read, data, std::string("model.data"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Read, ply_binary, std::string("model.ply"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Read, bin, std::string("model.bin"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Read, tfx_v3, std::string("model_v3.tfx"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Read, tfx_v4, std::string("model_v4.tfx"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Write, hair, std::string("model.hair"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Write, data, std::string("model.data"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Write, ply_binary, std::string("model.ply"))->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace hairlab
