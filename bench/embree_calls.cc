#include "bench/embree_calls.h"

#include <atomic>
#include <chrono>

#include <embree3/rtcore.h>

namespace hairlab::bench {
namespace {

EmbreeRecording* g_recording = nullptr;
std::atomic<bool> g_timing{false};
std::atomic<int64_t> g_embree_ns{0};

void Append(EmbreeRecording::Kind kind, const RTCIntersectContext* context, uint16_t valid,
            RTCScene scene) {
  g_recording->batches.push_back({kind, context->flags, valid, scene,
                                  static_cast<uint32_t>(g_recording->org.size())});
}

void AppendRay(float ox, float oy, float oz, float dx, float dy, float dz, float tnear,
               float tfar) {
  g_recording->org.emplace_back(ox, oy, oz);
  g_recording->dir.emplace_back(dx, dy, dz);
  g_recording->tnear.push_back(tnear);
  g_recording->tfar.push_back(tfar);
}

uint16_t ValidMask(const int* valid) {
  uint16_t mask = 0;
  for (int i = 0; i < 16; ++i)
    if (valid[i] != 0) mask |= static_cast<uint16_t>(1u << i);
  return mask;
}

void Record1(EmbreeRecording::Kind kind, const RTCIntersectContext* context, RTCScene scene,
             const RTCRay& r) {
  Append(kind, context, 1, scene);
  AppendRay(r.org_x, r.org_y, r.org_z, r.dir_x, r.dir_y, r.dir_z, r.tnear, r.tfar);
}

void Record16(EmbreeRecording::Kind kind, const int* valid, const RTCIntersectContext* context,
              RTCScene scene, const RTCRay16& r) {
  const uint16_t mask = ValidMask(valid);
  Append(kind, context, mask, scene);
  for (int i = 0; i < 16; ++i)
    if (mask & (1u << i))
      AppendRay(r.org_x[i], r.org_y[i], r.org_z[i], r.dir_x[i], r.dir_y[i], r.dir_z[i],
                r.tnear[i], r.tfar[i]);
}

// Runs an Embree call, adding its wall time while timing is on.
template <class Fn>
void Timed(Fn&& fn) {
  if (!g_timing.load(std::memory_order_relaxed)) {
    fn();
    return;
  }
  const auto t0 = std::chrono::steady_clock::now();
  fn();
  g_embree_ns.fetch_add(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0)
          .count(),
      std::memory_order_relaxed);
}

}  // namespace
}  // namespace hairlab::bench

// The linker's --wrap turns every call of rtcX in the executable into a call
// of __wrap_rtcX, and __real_rtcX into Embree's own.
extern "C" {
void __real_rtcIntersect1(RTCScene scene, RTCIntersectContext* context, RTCRayHit* rayhit);
void __real_rtcIntersect16(const int* valid, RTCScene scene, RTCIntersectContext* context,
                           RTCRayHit16* rayhit);
void __real_rtcOccluded1(RTCScene scene, RTCIntersectContext* context, RTCRay* ray);
void __real_rtcOccluded16(const int* valid, RTCScene scene, RTCIntersectContext* context,
                          RTCRay16* ray);

void __wrap_rtcIntersect1(RTCScene scene, RTCIntersectContext* context, RTCRayHit* rayhit) {
  using namespace hairlab::bench;
  if (g_recording) Record1(EmbreeRecording::kIntersect1, context, scene, rayhit->ray);
  Timed([&] { __real_rtcIntersect1(scene, context, rayhit); });
}
void __wrap_rtcIntersect16(const int* valid, RTCScene scene, RTCIntersectContext* context,
                           RTCRayHit16* rayhit) {
  using namespace hairlab::bench;
  if (g_recording) Record16(EmbreeRecording::kIntersect16, valid, context, scene, rayhit->ray);
  Timed([&] { __real_rtcIntersect16(valid, scene, context, rayhit); });
}
void __wrap_rtcOccluded1(RTCScene scene, RTCIntersectContext* context, RTCRay* ray) {
  using namespace hairlab::bench;
  if (g_recording) Record1(EmbreeRecording::kOccluded1, context, scene, *ray);
  Timed([&] { __real_rtcOccluded1(scene, context, ray); });
}
void __wrap_rtcOccluded16(const int* valid, RTCScene scene, RTCIntersectContext* context,
                          RTCRay16* ray) {
  using namespace hairlab::bench;
  if (g_recording) Record16(EmbreeRecording::kOccluded16, valid, context, scene, *ray);
  Timed([&] { __real_rtcOccluded16(valid, scene, context, ray); });
}
}

namespace hairlab::bench {
namespace {

// One ray of a recording into a single-ray Embree struct.
void FillRay1(const EmbreeRecording& rec, uint32_t i, RTCRay* ray) {
  ray->org_x = rec.org[i].x();
  ray->org_y = rec.org[i].y();
  ray->org_z = rec.org[i].z();
  ray->dir_x = rec.dir[i].x();
  ray->dir_y = rec.dir[i].y();
  ray->dir_z = rec.dir[i].z();
  ray->tnear = rec.tnear[i];
  ray->tfar = rec.tfar[i];
  ray->time = 0;
  ray->mask = ~0u;
  ray->id = 0;
  ray->flags = 0;
}

// A batch's rays into a 16-ray packet; invalid lanes repeat the first valid
// ray (as the renders fill them) and are masked off.
void FillRay16(const EmbreeRecording& rec, const EmbreeRecording::Batch& b, RTCRay16* ray,
               int* valid) {
  uint32_t next = b.first;
  for (int i = 0; i < 16; ++i) {
    const bool on = (b.valid >> i) & 1u;
    valid[i] = on ? -1 : 0;
    const uint32_t j = on ? next++ : b.first;
    ray->org_x[i] = rec.org[j].x();
    ray->org_y[i] = rec.org[j].y();
    ray->org_z[i] = rec.org[j].z();
    ray->dir_x[i] = rec.dir[j].x();
    ray->dir_y[i] = rec.dir[j].y();
    ray->dir_z[i] = rec.dir[j].z();
    ray->tnear[i] = rec.tnear[j];
    ray->tfar[i] = rec.tfar[j];
    ray->time[i] = 0;
    ray->mask[i] = ~0u;
    ray->id[i] = i;
    ray->flags[i] = 0;
  }
}

}  // namespace

void SetEmbreeRecording(EmbreeRecording* recording) { g_recording = recording; }

int64_t ReplayEmbreeCalls(const EmbreeRecording& rec, bool trace) {
  int64_t check = 0;
  alignas(64) RTCRayHit16 rh;
  alignas(64) RTCRay16 ray16;
  alignas(64) int valid[16];
  for (const EmbreeRecording::Batch& b : rec.batches) {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = static_cast<RTCIntersectContextFlags>(b.context_flags);
    RTCScene scene = static_cast<RTCScene>(const_cast<void*>(b.scene));
    switch (b.kind) {
      case EmbreeRecording::kIntersect1: {
        RTCRayHit h;
        FillRay1(rec, b.first, &h.ray);
        h.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        h.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
        if (trace) __real_rtcIntersect1(scene, &context, &h);
        check += h.hit.geomID;
        break;
      }
      case EmbreeRecording::kIntersect16:
        FillRay16(rec, b, &rh.ray, valid);
        for (int i = 0; i < 16; ++i) {
          rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
          rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
        }
        if (trace) __real_rtcIntersect16(valid, scene, &context, &rh);
        for (int i = 0; i < 16; ++i)
          if (valid[i]) check += rh.hit.geomID[i];
        break;
      case EmbreeRecording::kOccluded1: {
        RTCRay r;
        FillRay1(rec, b.first, &r);
        if (trace) __real_rtcOccluded1(scene, &context, &r);
        check += r.tfar < 0;
        break;
      }
      case EmbreeRecording::kOccluded16:
        FillRay16(rec, b, &ray16, valid);
        if (trace) __real_rtcOccluded16(valid, scene, &context, &ray16);
        for (int i = 0; i < 16; ++i)
          if (valid[i]) check += ray16.tfar[i] < 0;
        break;
    }
  }
  return check;
}

void SetEmbreeTiming(bool on) { g_timing = on; }
void ResetEmbreeSeconds() { g_embree_ns = 0; }
double EmbreeSeconds() { return g_embree_ns.load() * 1e-9; }

}  // namespace hairlab::bench
