#include "sim/color_render.h"

#include <sys/mman.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <memory>
#include <new>
#include <optional>
#include <type_traits>

#include "core/error.h"
#include "core/parallel.h"
#include "core/rng.h"
#include "core/truth.h"
#include "sim/fast_math.h"

namespace hairlab {
namespace {

constexpr uint64_t kColorStream = 2;
constexpr uint64_t kRefineStream = 3;
constexpr uint64_t kNoiseStream = 4;
constexpr float kDegToRad = static_cast<float>(M_PI / 180.0);

struct Sample {
  int x = 0;              // pixel column
  float sx = 0, sy = 0;   // offset from the pixel centre
  Eigen::Vector3f dir;    // unit world direction
  Hit hit;
  Eigen::Vector3f to_light = Eigen::Vector3f::Zero();  // unit
  float light_dist = 0;
  bool lit = true;
};

Eigen::Vector3f Rgb(const std::array<double, 3>& a) {
  return Eigen::Vector3f(static_cast<float>(a[0]), static_cast<float>(a[1]),
                         static_cast<float>(a[2]));
}

float SrgbEncode(float v) {
  v = std::clamp(v, 0.0f, 1.0f);
  return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

// lround(255 * SrgbEncode(v)) without a powf per call: the 255 thresholds at
// which the code steps up, found once by bisection over the float values (the
// encoding is monotone), then a branch-free binary search per value. The same
// codes as the direct formula.
class SrgbQuantizer {
 public:
  SrgbQuantizer() {
    auto code = [](float v) { return std::lround(255.0f * SrgbEncode(v)); };
    threshold_[0] = -std::numeric_limits<float>::infinity();
    for (int k = 1; k < 256; ++k) {
      // The smallest float v in [0, 1] with code(v) >= k (positive floats
      // order as their bit patterns).
      uint32_t lo = std::bit_cast<uint32_t>(0.0f), hi = std::bit_cast<uint32_t>(1.0f);
      while (hi - lo > 1) {
        const uint32_t mid = lo + (hi - lo) / 2;
        if (code(std::bit_cast<float>(mid)) >= k) hi = mid; else lo = mid;
      }
      threshold_[k] = std::bit_cast<float>(hi);
    }
  }
  uint8_t operator()(float v) const {
    int k = 0;
    for (int step = 128; step > 0; step /= 2) k += threshold_[k + step] <= v ? step : 0;
    return static_cast<uint8_t>(k);
  }
  // Three values at once: the same searches, interleaved so that the three
  // chains of dependent loads overlap.
  void Three(const float* v, uint8_t* out) const {
    int k0 = 0, k1 = 0, k2 = 0;
    for (int step = 128; step > 0; step /= 2) {
      k0 += threshold_[k0 + step] <= v[0] ? step : 0;
      k1 += threshold_[k1 + step] <= v[1] ? step : 0;
      k2 += threshold_[k2 + step] <= v[2] ? step : 0;
    }
    out[0] = static_cast<uint8_t>(k0);
    out[1] = static_cast<uint8_t>(k1);
    out[2] = static_cast<uint8_t>(k2);
  }

 private:
  float threshold_[256];
};

// Shades one sample (its hit and shadow result already known).
class Shader {
 public:
  Shader(const EmbreeScene& scene)
      : scene_(scene),
        hair_(scene.options().hair),
        lights_(scene.options().lights),
        key_pos_(Rgb(lights_.key_position_m)),
        key_rgb_(Rgb(lights_.key_rgb)),
        ambient_(Rgb(lights_.ambient_rgb)),
        background_(Rgb(scene.options().room.background_rgb)),
        tint_(Rgb(hair_.secondary_tint)),
        shift_(static_cast<float>(hair_.highlight_shift_deg) * kDegToRad),
        width_(static_cast<float>(hair_.highlight_width_deg) * kDegToRad) {}

  // Where the shadow ray of a hit goes (a random point of the key light's disc).
  void LightSample(const Hit& hit, Rng& rng, Sample* s) const {
    Eigen::Vector3f target = key_pos_;
    if (lights_.key_radius_m > 0) {
      const Eigen::Vector3f axis = (key_pos_ - hit.position).normalized();
      Eigen::Vector3f a = axis.unitOrthogonal();
      Eigen::Vector3f b = axis.cross(a);
      const float r = static_cast<float>(lights_.key_radius_m * std::sqrt(rng.Uniform()));
      const float phi = static_cast<float>(2 * M_PI * rng.Uniform());
      float sin_phi, cos_phi;
      SinCosF(phi, &sin_phi, &cos_phi);
      target += r * (cos_phi * a + sin_phi * b);
    }
    const Eigen::Vector3f d = target - hit.position;
    s->light_dist = d.norm();
    s->to_light = d * (1.0f / s->light_dist);  // one division, not three
  }

  Eigen::Vector3f Shade(const Sample& s) const {
    const Hit& hit = s.hit;
    if (!hit.Valid()) return background_;
    const HitMaterial m = scene_.Material(hit);
    const Eigen::Vector3f irradiance =
        s.lit ? Eigen::Vector3f(key_rgb_ / (s.light_dist * s.light_dist)) : Eigen::Vector3f::Zero();
    const Eigen::Vector3f& l = s.to_light;
    if (hit.surface != Surface::kHair) {
      const float cos_l = std::max(0.0f, hit.normal.dot(l));
      return m.albedo.cwiseProduct(ambient_ + irradiance * cos_l);
    }
    const Eigen::Vector3f& t = hit.tangent;
    const Eigen::Vector3f v = -s.dir;
    const float tl = std::clamp(t.dot(l), -1.0f, 1.0f);
    const float tv = std::clamp(t.dot(v), -1.0f, 1.0f);
    const float sin_tl = std::sqrt(std::max(0.0f, 1 - tl * tl));
    // Kajiya-Kay diffuse, and an ambient term scaled like it (the fill light
    // comes from everywhere; a fibre's average over directions is pi/4).
    Eigen::Vector3f out = m.albedo.cwiseProduct(ambient_ * 0.85f + irradiance * sin_tl);
    if (s.lit) {
      // Longitudinal angles from the normal plane; the half angle.
      const float theta_i = std::asin(tl), theta_r = std::asin(tv);
      const float theta_h = 0.5f * (theta_i + theta_r);
      // Azimuth between light and view around the fibre.
      Eigen::Vector3f lp = l - tl * t, vp = v - tv * t;
      const float ln = lp.norm(), vn = vp.norm();
      float cos_phi = 1.0f;
      if (ln > 1e-6f && vn > 1e-6f) cos_phi = std::clamp(lp.dot(vp) / (ln * vn), -1.0f, 1.0f);
      const float cos_half_phi = std::sqrt(0.5f * (1 + cos_phi));
      auto lobe = [](float x, float width) { return std::exp(-0.5f * x * x / (width * width)); };
      const float r_lobe = lobe(theta_h - shift_, width_) * cos_half_phi;
      const float trt_lobe = lobe(theta_h + 1.5f * shift_, 2 * width_);
      out += irradiance.cwiseProduct(
          Eigen::Vector3f::Constant(static_cast<float>(hair_.primary_strength) * r_lobe) +
          tint_ * static_cast<float>(hair_.secondary_strength) * trt_lobe);
    }
    return out;
  }

 private:
  const EmbreeScene& scene_;
  const HairMaterial& hair_;
  const LightOptions& lights_;
  Eigen::Vector3f key_pos_, key_rgb_, ambient_, background_, tint_;
  float shift_, width_;
};

}  // namespace

std::string ColorFrame::BriefReport() const {
  return StrCat("color: ", primary_rays, " primary + ", shadow_rays, " shadow rays, ",
                refined_pixels, " refined px, ", seconds, " s");
}

namespace {

// The image direction (pixels, not unit) of a 3D tangent at a point, through
// the camera's projection with distortion: a central difference. Zero when the
// point is not in front of the camera.
Eigen::Vector2d ProjectedTangent(const CameraModel& camera, const Rigid3& camera_from_world,
                                 const Eigen::Vector3f& point, const Eigen::Vector3f& tangent) {
  const Eigen::Vector3d pw = point.cast<double>();
  const Eigen::Vector3d tw = tangent.cast<double>();
  const Eigen::Vector3d p = camera_from_world * pw;
  const double eps = 1e-4 * std::max(0.1, p.z());
  const Eigen::Vector3d q = camera_from_world * Eigen::Vector3d(pw + eps * tw);
  const Eigen::Vector3d r = camera_from_world * Eigen::Vector3d(pw - eps * tw);
  if (q.z() <= 0 || r.z() <= 0) return Eigen::Vector2d::Zero();
  return camera.Project(q) - camera.Project(r);
}

}  // namespace

float ProjectedOrientation(const CameraModel& camera, const Rigid3& camera_from_world,
                           const Eigen::Vector3f& point, const Eigen::Vector3f& tangent) {
  const Eigen::Vector2d d = ProjectedTangent(camera, camera_from_world, point, tangent);
  if (d.squaredNorm() == 0) return std::numeric_limits<float>::quiet_NaN();
  double a = std::atan2(d.y(), d.x());
  if (a < 0) a += M_PI;
  if (a >= M_PI) a -= M_PI;
  const float f = static_cast<float>(a);
  return f >= static_cast<float>(M_PI) ? 0.0f : f;
}

namespace {

// NormalPairsF for a row's sensor noise, compiled for AVX2 too where the CPU
// has it (the same IEEE operations on wider registers, no FMA: identical).
__attribute__((target_clones("avx2", "default"))) void RowNormals(int pairs,
                                                                  const uint64_t* draws,
                                                                  float* out) {
  NormalPairsF(pairs, draws, out);
}

// The image direction of a 3D tangent at a point, analytically: the camera's
// projection differentiated (pinhole, then the distortion's 2x2 Jacobian at
// the point's normalized coordinates, then the focal lengths), up to a
// positive scale (the caller normalizes). ProjectedTangent's central
// difference in closed form, in float: ~1e-6 rad of the same direction.
class TangentProjector {
 public:
  TangentProjector(const CameraModel& camera, const Rigid3& camera_from_world)
      : d_(camera.distortion),
        fx_(static_cast<float>(camera.fx)),
        fy_(static_cast<float>(camera.fy)),
        rotation_(camera_from_world.rotation.cast<float>()),
        translation_(camera_from_world.translation.cast<float>()) {}
  // False when the point is not in front of the camera.
  bool Tangent(const Eigen::Vector3f& point, const Eigen::Vector3f& tangent, float* dx,
               float* dy) const {
    const Eigen::Vector3f p = rotation_ * point + translation_;
    if (!(p.z() > 0)) return false;
    const Eigen::Vector3f t = rotation_ * tangent;
    const float x = p.x() / p.z(), y = p.y() / p.z();
    // d(normalized)/ds, times z (a positive scale).
    const float ux = t.x() - x * t.z(), uy = t.y() - y * t.z();
    const float k1 = static_cast<float>(d_.k1), k2 = static_cast<float>(d_.k2),
                k3 = static_cast<float>(d_.k3), p1 = static_cast<float>(d_.p1),
                p2 = static_cast<float>(d_.p2);
    const float x2 = x * x, y2 = y * y, xy = x * y, r2 = x2 + y2;
    const float radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const float dradial = k1 + r2 * (2 * k2 + r2 * 3 * k3);
    const float j00 = radial + 2 * x2 * dradial + 2 * p1 * y + 6 * p2 * x;
    const float j01 = 2 * xy * dradial + 2 * p1 * x + 2 * p2 * y;
    const float j11 = radial + 2 * y2 * dradial + 6 * p1 * y + 2 * p2 * x;
    *dx = fx_ * (j00 * ux + j01 * uy);
    *dy = fy_ * (j01 * ux + j11 * uy);
    return true;
  }

 private:
  Distortion d_;
  float fx_, fy_;
  Eigen::Matrix3f rotation_;
  Eigen::Vector3f translation_;
};

// What the gather needs of one traced sample: its radiance, where in the pixel
// it fell, and the hair truth (projected orientation, strand).
struct SampleResult {
  Eigen::Vector3f radiance = Eigen::Vector3f::Zero();
  float sx = 0, sy = 0;
  // Hair: the projected tangent's doubled angle as a unit vector (cos 2a,
  // sin 2a), what the orientation mean sums; zero when unprojectable.
  float c2 = 0, s2 = 0;
  int32_t strand = -1;
  Surface surface = Surface::kNone;
};

// A row's working vectors, kept per thread across rows and renders: each row
// clears and refills them, so after the first rows nothing is allocated (a
// row's sample vector is ~200 KB: above malloc's mmap threshold, a fresh block
// and its page faults every row otherwise).
struct RowScratch {
  std::vector<Sample> samples;
  std::vector<Rng> light_rngs;
  std::vector<SampleResult> results;
  std::vector<char> refine;
  std::vector<size_t> refine_begin;
  std::vector<uint64_t> draws;
  std::vector<float> normals;
};
thread_local RowScratch row_scratch;

// Memory for large arrays filled once per render, in transparent huge pages
// where the kernel gives them on request (Debian's "madvise" mode). On this VM
// a 4 KB page fault costs ~16 us of CPU (a 2 MB one ~60x less per byte): the
// render's ~100 MB of first pass and images in 4 KB pages, with per-row
// vectors, were ~21k faults, ~0.35 s of a ~4.8 s render (bench_sim_render).
void* HugeAlloc(size_t bytes, const char* what) {
  constexpr size_t kHuge = size_t{2} << 20;
  const size_t rounded = std::max<size_t>(kHuge, (bytes + kHuge - 1) / kHuge * kHuge);
  void* p = std::aligned_alloc(kHuge, rounded);
  HAIRLAB_CHECK(p != nullptr, "RenderColor: cannot allocate ", rounded, " bytes for ", what);
#ifdef MADV_HUGEPAGE
  ::madvise(p, rounded, MADV_HUGEPAGE);
#endif
  return p;
}

// An uninitialised array of n values in HugeAlloc memory (trivially
// destructible; the caller constructs every element, placement new, before
// reading it).
template <class T>
struct HugeArray {
  static_assert(std::is_trivially_destructible_v<T>);
  explicit HugeArray(size_t n) {
    data.reset(static_cast<T*>(HugeAlloc(n * sizeof(T), "the first pass")));
  }
  struct Free {
    void operator()(T* p) const { std::free(p); }
  };
  std::unique_ptr<T[], Free> data;
};

// cv::Mat storage from HugeAlloc, for the frame's four full-size images
// (OpenCV's StdMatAllocator with another allocation). Never destroyed, so
// frames may outlive anything.
class HugePageMatAllocator : public cv::MatAllocator {
 public:
  cv::UMatData* allocate(int dims, const int* sizes, int type, void* data0, size_t* step,
                         cv::AccessFlag, cv::UMatUsageFlags) const override {
    size_t total = CV_ELEM_SIZE(type);
    for (int i = dims - 1; i >= 0; i--) {
      if (step) {
        if (data0 && step[i] != cv::Mat::AUTO_STEP) {
          total = step[i];
        } else {
          step[i] = total;
        }
      }
      total *= sizes[i];
    }
    auto* data = static_cast<uchar*>(data0 ? data0 : HugeAlloc(total, "a color frame image"));
    cv::UMatData* u = new cv::UMatData(this);
    u->data = u->origdata = data;
    u->size = total;
    if (data0) u->flags |= cv::UMatData::USER_ALLOCATED;
    return u;
  }
  bool allocate(cv::UMatData* u, cv::AccessFlag, cv::UMatUsageFlags) const override {
    return u != nullptr;
  }
  void deallocate(cv::UMatData* u) const override {
    if (u == nullptr) return;
    if (!(u->flags & cv::UMatData::USER_ALLOCATED)) std::free(u->origdata);
    u->origdata = nullptr;
    delete u;
  }
};

// An h x w image of `type` filled with `value`, in huge pages.
cv::Mat HugeMat(int h, int w, int type, const cv::Scalar& value) {
  static const cv::MatAllocator* const allocator = new HugePageMatAllocator;
  cv::Mat m;
  m.allocator = const_cast<cv::MatAllocator*>(allocator);
  m.create(h, w, type);
  m.setTo(value);
  return m;
}

}  // namespace

ColorFrame RenderColor(const EmbreeScene& scene, const ColorView& view,
                       const ColorModelOptions& options, uint64_t seed, cv::Rect roi,
                       Progress* progress) {
  const auto start = std::chrono::steady_clock::now();
  const CameraModel& cam = view.camera;
  const int w = cam.width, h = cam.height;
  if (roi.area() == 0) roi = cv::Rect(0, 0, w, h);
  roi &= cv::Rect(0, 0, w, h);
  ColorFrame frame;
  frame.color = HugeMat(h, w, CV_8UC3, cv::Scalar::all(0));
  frame.hair_mask = HugeMat(h, w, CV_8UC1, cv::Scalar::all(0));
  frame.orientation = HugeMat(h, w, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  frame.strand_id = HugeMat(h, w, CV_32SC1, cv::Scalar(static_cast<int32_t>(kNoStrand)));
  if (!options.enabled || roi.area() == 0) return frame;

  std::optional<CameraRays> own_rays;
  const CameraRays& rays =
      CameraRays::SharedOrOwn(view.rays, cam, view.world_from_color, &own_rays, "RenderColor: ColorView::rays");
  const Eigen::Vector3f origin = rays.origin();
  const Rigid3 color_from_world = view.world_from_color.Inverse();
  const Shader shader(scene);
  const SrgbQuantizer srgb;
  const TangentProjector projector(cam, color_from_world);
  const bool shadows = scene.options().lights.shadows;
  const float exposure = static_cast<float>(options.exposure);
  const int spp = options.samples_per_pixel;
  const bool adaptive = options.adaptive && spp > options.initial_samples;
  const int first = adaptive ? options.initial_samples : spp;
  const float threshold = static_cast<float>(options.adaptive_threshold);
  const uint64_t sensor = static_cast<uint64_t>(view.sensor_index);
  const int row_w = roi.width;
  std::atomic<int64_t> primary{0}, shadow{0}, refined{0};

  // Traces `samples` (rays set): hits, a shadow ray each, radiance; then keeps
  // what the gather needs in `out` (same order). `light_rng(i)` is sample i's
  // light-sampling stream.
  auto trace = [&](std::vector<Sample>& samples, auto&& light_rng, SampleResult* out,
                   int64_t* n_primary, int64_t* n_shadow) {
    Eigen::Vector3f orgs[16], dirs[16];
    Hit hits[16];
    float tfar[16];
    bool occ[16];
    int idx[16];
    const size_t e = samples.size();
    for (size_t c = 0; c < e; c += 16) {
      const int m = static_cast<int>(std::min<size_t>(16, e - c));
      for (int i = 0; i < m; ++i) {
        orgs[i] = origin;
        dirs[i] = samples[c + i].dir;
      }
      scene.Intersect16(m, orgs, dirs, 0.0f, hits);
      *n_primary += m;
      int ns = 0;
      for (int i = 0; i < m; ++i) {
        Sample& smp = samples[c + i];
        smp.hit = hits[i];
        if (!smp.hit.Valid()) continue;
        shader.LightSample(smp.hit, light_rng(c + i), &smp);
        smp.lit = true;
        if (shadows) {
          // Start off the surface: a fibre radius or two beyond it for hair.
          const float offset =
              smp.hit.surface == Surface::kHair ? 3 * scene.geometry().fibre_radius_m : 1e-4f;
          orgs[ns] = smp.hit.position + smp.to_light * offset;
          if (smp.hit.surface != Surface::kHair) orgs[ns] += smp.hit.normal * 1e-4f;
          dirs[ns] = smp.to_light;
          tfar[ns] = smp.light_dist - offset;
          idx[ns++] = i;
        }
      }
      if (ns > 0) {
        scene.Occluded16(ns, orgs, dirs, 0.0f, tfar, occ);
        *n_shadow += ns;
        for (int j = 0; j < ns; ++j) samples[c + idx[j]].lit = !occ[j];
      }
      for (int i = 0; i < m; ++i) {
        const Sample& smp = samples[c + i];
        // Every field written: `out` may be uninitialised memory.
        SampleResult r;
        r.radiance = shader.Shade(smp);
        r.sx = smp.sx;
        r.sy = smp.sy;
        r.surface = smp.hit.surface;
        if (smp.hit.surface == Surface::kHair) {
          r.strand = smp.hit.strand;
          float dx, dy;
          if (projector.Tangent(smp.hit.position, smp.hit.tangent, &dx, &dy)) {
            const float n2 = dx * dx + dy * dy;
            if (n2 > 0 && std::isfinite(n2)) {
              r.c2 = (dx * dx - dy * dy) / n2;
              r.s2 = 2 * dx * dy / n2;
            }
          }
        }
        new (&out[c + i]) SampleResult(r);  // begins its lifetime in raw storage
      }
    }
  };

  // `count` stratified samples of pixel (x, y), built in place; directions 16
  // at a time through the pixel's footprint (CameraRays::WorldDirections16).
  auto add_samples = [&](int x, int y, int count, Rng& rng, std::vector<Sample>* samples) {
    const int cols = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(count))));
    const int rows = (count + cols - 1) / cols;
    const size_t begin = samples->size();
    samples->resize(begin + count);
    Sample* out = samples->data() + begin;
    for (int s = 0; s < count; ++s) {
      out[s].x = x;
      out[s].sx = ((s % cols) + static_cast<float>(rng.Uniform())) / cols - 0.5f;
      out[s].sy = ((s / cols) + static_cast<float>(rng.Uniform())) / rows - 0.5f;
    }
    int s = 0;
    for (; s + 16 <= count; s += 16) {
      alignas(64) float ox[16], oy[16], dx[16], dy[16], dz[16];
      for (int i = 0; i < 16; ++i) {
        ox[i] = out[s + i].sx;
        oy[i] = out[s + i].sy;
      }
      rays.WorldDirections16(static_cast<float>(x), static_cast<float>(y), ox, oy, dx, dy, dz);
      for (int i = 0; i < 16; ++i) out[s + i].dir = Eigen::Vector3f(dx[i], dy[i], dz[i]);
    }
    for (; s < count; ++s)
      out[s].dir = rays.WorldDirection(x + out[s].sx, static_cast<float>(y) + out[s].sy);
  };

  // Pass 1: `first` samples in every pixel of the roi, kept for the second pass
  // (which looks at each pixel's 3x3 neighbourhood).
  const HugeArray<SampleResult> first_pass_storage(static_cast<size_t>(roi.area()) * first);
  SampleResult* const first_pass = first_pass_storage.data.get();
  ParallelFor(roi.y, roi.y + roi.height, [&](int64_t y) {
    RowScratch& scratch = row_scratch;
    std::vector<Sample>& samples = scratch.samples;
    samples.clear();
    std::vector<Rng>& light_rngs = scratch.light_rngs;
    light_rngs.clear();
    for (int x = roi.x; x < roi.x + roi.width; ++x) {
      const uint64_t pixel = static_cast<uint64_t>(y) * w + x;
      Rng rng(seed, {sensor, kColorStream, pixel});
      add_samples(x, static_cast<int>(y), first, rng, &samples);
      light_rngs.emplace_back(seed,
                              std::initializer_list<uint64_t>{sensor, kColorStream + 100, pixel});
    }
    int64_t n_primary = 0, n_shadow = 0;
    trace(samples, [&](size_t i) -> Rng& { return light_rngs[i / first]; },
          first_pass + static_cast<size_t>(y - roi.y) * row_w * first, &n_primary, &n_shadow);
    primary += n_primary;
    shadow += n_shadow;
  });

  // Pass 2, per row: which pixels refine (adaptive: the pixel or a neighbour
  // sees hair, the pixel sees the board, or the first-pass samples of the pixel
  // and its 8 neighbours disagree by more than the threshold), spp more samples
  // there, then the gather, sensor noise and the tone curve.
  ParallelFor(roi.y, roi.y + roi.height, [&](int64_t y) {
    auto first_of = [&](int64_t yy, int px) {
      return &first_pass[(static_cast<size_t>(yy - roi.y) * row_w + px) * first];
    };
    RowScratch& scratch = row_scratch;
    std::vector<char>& refine = scratch.refine;
    refine.assign(row_w, 0);
    if (adaptive) {
      for (int px = 0; px < row_w; ++px) {
        const SampleResult* own = first_of(y, px);
        Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f), hi = -lo;
        bool need = false;
        for (int s = 0; s < first && !need; ++s) {
          need = own[s].surface == Surface::kHair || own[s].surface == Surface::kBoard;
          lo = lo.cwiseMin(own[s].radiance);
          hi = hi.cwiseMax(own[s].radiance);
        }
        for (int dy = -1; dy <= 1 && !need; ++dy) {
          const int64_t yy = y + dy;
          if (yy < roi.y || yy >= roi.y + roi.height) continue;
          for (int dx = -1; dx <= 1 && !need; ++dx) {
            const int xx = px + dx;
            if ((dx == 0 && dy == 0) || xx < 0 || xx >= row_w) continue;
            const SampleResult* nb = first_of(yy, xx);
            for (int s = 0; s < first && !need; ++s) {
              need = nb[s].surface == Surface::kHair;
              lo = lo.cwiseMin(nb[s].radiance);
              hi = hi.cwiseMax(nb[s].radiance);
            }
          }
        }
        refine[px] = need || (hi - lo).maxCoeff() * exposure > threshold;
      }
    }
    std::vector<Sample>& samples = scratch.samples;
    samples.clear();
    std::vector<Rng>& light_rngs = scratch.light_rngs;
    light_rngs.clear();
    std::vector<size_t>& refine_begin = scratch.refine_begin;
    refine_begin.assign(row_w, 0);
    int64_t nref = 0;
    for (int px = 0; px < row_w; ++px) {
      if (!refine[px]) continue;
      ++nref;
      const uint64_t pixel = static_cast<uint64_t>(y) * w + roi.x + px;
      refine_begin[px] = samples.size();
      Rng rng(seed, {sensor, kRefineStream, pixel});
      add_samples(roi.x + px, static_cast<int>(y), spp, rng, &samples);
      light_rngs.emplace_back(seed,
                              std::initializer_list<uint64_t>{sensor, kRefineStream + 100, pixel});
    }
    std::vector<SampleResult>& results = scratch.results;
    results.resize(samples.size());
    int64_t n_primary = 0, n_shadow = 0;
    if (!samples.empty())
      trace(samples, [&](size_t i) -> Rng& { return light_rngs[i / spp]; }, results.data(),
            &n_primary, &n_shadow);

    // The row's sensor noise: three standard normals per pixel.
    Rng noise_rng(seed, {sensor, kNoiseStream, static_cast<uint64_t>(y)});
    const int pairs = (3 * row_w + 1) / 2;
    std::vector<uint64_t>& draws = scratch.draws;
    draws.resize(pairs);
    noise_rng.NextU64s(draws.data(), pairs);
    std::vector<float>& normals = scratch.normals;
    normals.resize(2 * static_cast<size_t>(pairs));
    RowNormals(pairs, draws.data(), normals.data());
    for (int px = 0; px < row_w; ++px) {
      const int x = roi.x + px;
      Eigen::Vector3f sum = Eigen::Vector3f::Zero();
      int count = 0, hair = 0;
      double c2 = 0, s2 = 0;
      float best_r2 = 1e30f;
      int32_t best_strand = -1;
      auto visit = [&](const SampleResult& smp) {
        sum += smp.radiance;
        ++count;
        if (smp.surface != Surface::kHair) return;
        ++hair;
        c2 += smp.c2;
        s2 += smp.s2;
        const float r2 = smp.sx * smp.sx + smp.sy * smp.sy;
        if (r2 < best_r2) {
          best_r2 = r2;
          best_strand = smp.strand;
        }
      };
      const SampleResult* own = first_of(y, px);
      for (int s = 0; s < first; ++s) visit(own[s]);
      if (refine[px])
        for (int s = 0; s < spp; ++s) visit(results[refine_begin[px] + s]);
      Eigen::Vector3f rgb = sum / static_cast<float>(count) * exposure;
      float noisy[3];
      for (int ch = 0; ch < 3; ++ch) {
        const float v = std::max(0.0f, rgb[ch]);
        const double sigma = std::sqrt(options.noise_sigma * options.noise_sigma +
                                       options.shot_noise * std::min(1.0f, v));
        noisy[2 - ch] = v + normals[3 * px + ch] * static_cast<float>(sigma);  // BGR
      }
      srgb.Three(noisy, &frame.color.at<cv::Vec3b>(y, x)[0]);
      if (2 * hair >= count && hair > 0) {
        frame.hair_mask.at<uint8_t>(y, x) = 255;
        double a = 0.5 * std::atan2(s2, c2);
        if (a < 0) a += M_PI;
        if (a >= M_PI) a -= M_PI;
        const float fa = static_cast<float>(a);
        frame.orientation.at<float>(y, x) = fa >= static_cast<float>(M_PI) ? 0.0f : fa;
        frame.strand_id.at<int32_t>(y, x) = best_strand;
      }
    }
    primary += n_primary;
    shadow += n_shadow;
    refined += nref;
    if (progress) progress->Add(1);
  });
  frame.primary_rays = primary;
  frame.shadow_rays = shadow;
  frame.refined_pixels = refined;
  frame.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return frame;
}

}  // namespace hairlab
