#include "sim/color_render.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/parallel.h"
#include "core/rng.h"
#include "core/truth.h"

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
  Eigen::Vector3f radiance = Eigen::Vector3f::Zero();
};

Eigen::Vector3f Rgb(const std::array<double, 3>& a) {
  return Eigen::Vector3f(static_cast<float>(a[0]), static_cast<float>(a[1]),
                         static_cast<float>(a[2]));
}

float SrgbEncode(float v) {
  v = std::clamp(v, 0.0f, 1.0f);
  return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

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
      target += r * (std::cos(phi) * a + std::sin(phi) * b);
    }
    const Eigen::Vector3f d = target - hit.position;
    s->light_dist = d.norm();
    s->to_light = d / s->light_dist;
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

float ProjectedOrientation(const CameraModel& camera, const Rigid3& camera_from_world,
                           const Eigen::Vector3f& point, const Eigen::Vector3f& tangent) {
  const Eigen::Vector3d pw = point.cast<double>();
  const Eigen::Vector3d tw = tangent.cast<double>();
  const Eigen::Vector3d p = camera_from_world * pw;
  const double eps = 1e-4 * std::max(0.1, p.z());
  const Eigen::Vector3d q = camera_from_world * Eigen::Vector3d(pw + eps * tw);
  const Eigen::Vector3d r = camera_from_world * Eigen::Vector3d(pw - eps * tw);
  if (q.z() <= 0 || r.z() <= 0) return std::numeric_limits<float>::quiet_NaN();
  const Eigen::Vector2d d = camera.Project(q) - camera.Project(r);
  double a = std::atan2(d.y(), d.x());
  if (a < 0) a += M_PI;
  if (a >= M_PI) a -= M_PI;
  const float f = static_cast<float>(a);
  return f >= static_cast<float>(M_PI) ? 0.0f : f;
}

ColorFrame RenderColor(const EmbreeScene& scene, const ColorView& view,
                       const ColorModelOptions& options, uint64_t seed, cv::Rect roi,
                       Progress* progress) {
  const auto start = std::chrono::steady_clock::now();
  const CameraModel& cam = view.camera;
  const int w = cam.width, h = cam.height;
  if (roi.area() == 0) roi = cv::Rect(0, 0, w, h);
  roi &= cv::Rect(0, 0, w, h);
  ColorFrame frame;
  frame.color = cv::Mat::zeros(h, w, CV_8UC3);
  frame.hair_mask = cv::Mat::zeros(h, w, CV_8UC1);
  frame.orientation =
      cv::Mat(h, w, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  frame.strand_id = cv::Mat(h, w, CV_32SC1, cv::Scalar(static_cast<int32_t>(kNoStrand)));
  if (!options.enabled) return frame;

  const CameraRays rays(cam, view.world_from_color);
  const Eigen::Vector3f origin = rays.origin();
  const Rigid3 color_from_world = view.world_from_color.Inverse();
  const Shader shader(scene);
  const bool shadows = scene.options().lights.shadows;
  const float exposure = static_cast<float>(options.exposure);
  const int spp = options.samples_per_pixel;
  const int first = options.adaptive ? options.initial_samples : spp;
  std::atomic<int64_t> primary{0}, shadow{0}, refined{0};

  ParallelFor(roi.y, roi.y + roi.height, [&](int64_t y) {
    std::vector<Sample> samples;
    std::vector<int> pixel_begin, pixel_count;
    int64_t local_primary = 0, local_shadow = 0;

    // Traces samples[b, e) (rays already set): hits, shadow rays, radiance.
    auto trace = [&](size_t b, size_t e, std::vector<Rng>& light_rngs) {
      Eigen::Vector3f orgs[16], dirs[16];
      Hit hits[16];
      float tfar[16];
      bool occ[16];
      for (size_t c = b; c < e; c += 16) {
        const int m = static_cast<int>(std::min<size_t>(16, e - c));
        for (int i = 0; i < m; ++i) {
          orgs[i] = origin;
          dirs[i] = samples[c + i].dir;
        }
        scene.Intersect16(m, orgs, dirs, 0.0f, hits);
        local_primary += m;
        int ns = 0;
        int idx[16];
        for (int i = 0; i < m; ++i) {
          Sample& s = samples[c + i];
          s.hit = hits[i];
          if (!s.hit.Valid()) continue;
          shader.LightSample(s.hit, light_rngs[s.x - roi.x], &s);
          s.lit = true;
          if (shadows) {
            // Start off the surface: a fibre radius or two beyond it for hair.
            const float offset = s.hit.surface == Surface::kHair ? 3 * scene.geometry().fibre_radius_m
                                                                : 1e-4f;
            orgs[ns] = s.hit.position + s.to_light * offset;
            if (s.hit.surface != Surface::kHair) orgs[ns] += s.hit.normal * 1e-4f;
            dirs[ns] = s.to_light;
            tfar[ns] = s.light_dist - offset;
            idx[ns++] = i;
          }
        }
        if (ns > 0) {
          scene.Occluded16(ns, orgs, dirs, 0.0f, tfar, occ);
          local_shadow += ns;
          for (int j = 0; j < ns; ++j) samples[c + idx[j]].lit = !occ[j];
        }
        for (int i = 0; i < m; ++i) samples[c + i].radiance = shader.Shade(samples[c + i]);
      }
    };

    auto add_samples = [&](int x, int count, Rng& rng) {
      const int cols = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(count))));
      const int rows = (count + cols - 1) / cols;
      for (int s = 0; s < count; ++s) {
        Sample smp;
        smp.x = x;
        smp.sx = ((s % cols) + static_cast<float>(rng.Uniform())) / cols - 0.5f;
        smp.sy = ((s / cols) + static_cast<float>(rng.Uniform())) / rows - 0.5f;
        smp.dir = rays.WorldDirection(x + smp.sx, static_cast<float>(y) + smp.sy);
        samples.push_back(smp);
      }
    };

    const int row_w = roi.width;
    std::vector<Rng> pass_rngs, light_rngs;
    pass_rngs.reserve(row_w);
    light_rngs.reserve(row_w);
    for (int x = roi.x; x < roi.x + roi.width; ++x) {
      const uint64_t pixel = static_cast<uint64_t>(y) * w + x;
      pass_rngs.emplace_back(seed, std::initializer_list<uint64_t>{
                                       static_cast<uint64_t>(view.sensor_index), kColorStream, pixel});
      light_rngs.emplace_back(seed, std::initializer_list<uint64_t>{
                                        static_cast<uint64_t>(view.sensor_index), kColorStream + 100,
                                        pixel});
    }
    // First pass.
    samples.reserve(static_cast<size_t>(row_w) * first);
    for (int x = roi.x; x < roi.x + roi.width; ++x) add_samples(x, first, pass_rngs[x - roi.x]);
    trace(0, samples.size(), light_rngs);
    // Which pixels refine.
    std::vector<char> refine(row_w, 0);
    if (options.adaptive && spp > first) {
      for (int px = 0; px < row_w; ++px) {
        Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f), hi = -lo;
        bool special = false;
        for (int s = 0; s < first; ++s) {
          const Sample& smp = samples[static_cast<size_t>(px) * first + s];
          lo = lo.cwiseMin(smp.radiance);
          hi = hi.cwiseMax(smp.radiance);
          special = special || smp.hit.surface == Surface::kHair ||
                    smp.hit.surface == Surface::kBoard;
        }
        refine[px] = special || (hi - lo).maxCoeff() * exposure > options.adaptive_threshold;
      }
      const size_t before = samples.size();
      int64_t nref = 0;
      for (int px = 0; px < row_w; ++px) {
        if (!refine[px]) continue;
        ++nref;
        Rng rng(seed, {static_cast<uint64_t>(view.sensor_index), kRefineStream,
                       static_cast<uint64_t>(y) * w + roi.x + px});
        add_samples(roi.x + px, spp, rng);
      }
      trace(before, samples.size(), light_rngs);
      refined += nref;
    }
    // Gather per pixel: first-pass samples are [px*first, ...), refine samples follow in order.
    std::vector<size_t> refine_begin(row_w, 0);
    {
      size_t cursor = static_cast<size_t>(row_w) * first;
      for (int px = 0; px < row_w; ++px)
        if (refine[px]) {
          refine_begin[px] = cursor;
          cursor += spp;
        }
    }
    Rng noise_rng(seed, {static_cast<uint64_t>(view.sensor_index), kNoiseStream,
                         static_cast<uint64_t>(y)});
    for (int px = 0; px < row_w; ++px) {
      const int x = roi.x + px;
      Eigen::Vector3f sum = Eigen::Vector3f::Zero();
      int count = 0, hair = 0;
      double c2 = 0, s2 = 0;
      float best_r2 = 1e30f;
      int32_t best_strand = -1;
      auto visit = [&](const Sample& smp) {
        sum += smp.radiance;
        ++count;
        if (smp.hit.surface != Surface::kHair) return;
        ++hair;
        const float a = ProjectedOrientation(cam, color_from_world, smp.hit.position, smp.hit.tangent);
        if (std::isfinite(a)) {
          c2 += std::cos(2.0 * a);
          s2 += std::sin(2.0 * a);
        }
        const float r2 = smp.sx * smp.sx + smp.sy * smp.sy;
        if (r2 < best_r2) {
          best_r2 = r2;
          best_strand = smp.hit.strand;
        }
      };
      for (int s = 0; s < first; ++s) visit(samples[static_cast<size_t>(px) * first + s]);
      if (refine[px])
        for (int s = 0; s < spp; ++s) visit(samples[refine_begin[px] + s]);
      Eigen::Vector3f rgb = sum / static_cast<float>(count) * exposure;
      cv::Vec3b& out = frame.color.at<cv::Vec3b>(y, x);
      for (int ch = 0; ch < 3; ++ch) {
        const float v = std::max(0.0f, rgb[ch]);
        const double sigma = std::sqrt(options.noise_sigma * options.noise_sigma +
                                       options.shot_noise * std::min(1.0f, v));
        const float noisy = v + static_cast<float>(noise_rng.Normal() * sigma);
        out[2 - ch] = static_cast<uint8_t>(std::lround(255.0f * SrgbEncode(noisy)));
      }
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
    primary += local_primary;
    shadow += local_shadow;
    if (progress) progress->Add(1);
  });
  frame.primary_rays = primary;
  frame.shadow_rays = shadow;
  frame.refined_pixels = refined;
  frame.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return frame;
}

}  // namespace hairlab
