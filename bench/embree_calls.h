// Instrumentation of the Embree calls a benchmark's renders make, without a
// hook in sim/: an executable that links this library is linked with
// `--wrap` for rtcIntersect1, rtcIntersect16, rtcOccluded1 and rtcOccluded16
// (bench/CMakeLists.txt), so every such call in the executable, hairlab_sim's
// included, goes through the wrappers in embree_calls.cc, which record its
// rays or time it when asked and otherwise pass it straight on. The `hairlab`
// executable and the libraries are linked without it and pay nothing.
//
// Recording gives an executable's traversal share without a clock per call:
// record a render's calls, replay exactly those calls (trace = true) and
// replay only the filling of the same ray packets (trace = false); the
// Embree time is the difference. Timing adds the wall time every call spends
// inside Embree (two clock reads per call, which the render then pays).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace hairlab::bench {

// The calls made while a recording was set, with their rays.
struct EmbreeRecording {
  enum Kind : uint8_t { kIntersect1, kIntersect16, kOccluded1, kOccluded16 };
  struct Batch {
    Kind kind;
    uint32_t context_flags;  // RTCIntersectContext::flags (coherent or not)
    uint16_t valid;          // lane mask (bit i: lane i); 1 for the single-ray calls
    const void* scene;       // the RTCScene queried (alive while it is replayed)
    uint32_t first;          // index of the batch's first valid ray below
  };
  std::vector<Batch> batches;
  std::vector<Eigen::Vector3f> org, dir;
  std::vector<float> tnear, tfar;
  int64_t rays() const { return static_cast<int64_t>(org.size()); }
};

// While set (not null), every wrapped call appends its rays to `recording`.
// Not thread-safe: record with one thread only.
void SetEmbreeRecording(EmbreeRecording* recording);

// Issues the recorded calls again (trace = true) or only fills the same ray
// packets (trace = false). Returns a checksum of the results (the sum of the
// hit geometry ids, of the occluded flags) so the work is not optimised away.
int64_t ReplayEmbreeCalls(const EmbreeRecording& recording, bool trace);

// While on, every wrapped call adds the wall time it spends in Embree
// (thread-safe: any number of threads).
void SetEmbreeTiming(bool on);
void ResetEmbreeSeconds();
double EmbreeSeconds();

}  // namespace hairlab::bench
