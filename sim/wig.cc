#include "sim/wig.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <nanoflann.hpp>
#include <numbers>
#include <numeric>

#include "core/error.h"
#include "core/parallel.h"
#include "core/units.h"
#include "sim/strand_file_wig.h"

namespace hairlab {

namespace {

constexpr float kPi = std::numbers::pi_v<float>;
constexpr float kRootOffset = 0.0003f;  // roots sit 0.3 mm above the scalp
constexpr float kDegToRad = kPi / 180.0f;

using wig_geometry::SmoothStep;
using wig_geometry::Tangential;

// Any unit vector perpendicular to d.
Eigen::Vector3f Perpendicular(const Eigen::Vector3f& d) {
  const Eigen::Vector3f a =
      std::abs(d.x()) < 0.9f ? Eigen::Vector3f::UnitX() : Eigen::Vector3f::UnitY();
  return d.cross(a).normalized();
}

// Turns unit d by a random angle ~ |Normal(0, sigma)| about a random axis perpendicular to it.
Eigen::Vector3f RandomTurn(const Eigen::Vector3f& d, float sigma_rad, Rng& rng) {
  if (sigma_rad <= 0) return d;
  const Eigen::Vector3f u = Perpendicular(d);
  const Eigen::Vector3f w = d.cross(u);
  const float a = static_cast<float>(rng.Normal()) * sigma_rad;
  const float b = static_cast<float>(rng.Normal()) * sigma_rad;
  return (d + a * u + b * w).normalized();
}

using Feature = Eigen::Matrix<float, 6, 1>;
struct KdCloud {
  const std::vector<Feature>* pts;
  size_t kdtree_get_point_count() const { return pts->size(); }
  float kdtree_get_pt(size_t i, size_t d) const { return (*pts)[i][d]; }
  template <class B>
  bool kdtree_get_bbox(B&) const {
    return false;
  }
};
using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, KdCloud>,
                                                   KdCloud, 6, uint32_t>;

// The generator's state shared by all strands (read-only while growing).
class Grower {
 public:
  Grower(const WigOptions& o, const Head& head, uint64_t seed)
      : o_(o),
        head_(head),
        seed_(seed),
        style_(o.style, head, o.parting_x_m,
               head.top_y() - static_cast<float>(head.options().hairline_back_m)) {
    step_ = static_cast<float>(o.segment_length_m);
    alpha_ = std::min(1.0f, static_cast<float>(o.segment_length_m / o.bend_length_m));
    noise_step_ = static_cast<float>(o.direction_noise_deg) * kDegToRad * std::sqrt(step_ / 0.01f);
    // The crown whorl: on the surface, crown_back_deg from the top toward the back.
    const Eigen::Vector3f c = head.cranium_centre();
    const float th = static_cast<float>(o.crown_back_deg) * kDegToRad;
    Eigen::Vector3f p = c + 0.2f * Eigen::Vector3f(0, std::cos(th), -std::sin(th));
    for (int it = 0; it < 20; ++it) p -= head.SignedDistance(p) * head.Gradient(p);
    crown_ = p;
    face_top_y_ = head.HairlineY(0);
    low_y_ = head.top_y() - static_cast<float>(head.options().hairline_back_m);
  }

  // Unit combing direction, tangent to the head at p (normal n = head gradient).
  Eigen::Vector3f Comb(const Eigen::Vector3f& p, const Eigen::Vector3f& n) const {
    const Eigen::Vector3f c = head_.cranium_centre();
    // Swept back at the forehead (instead of down over the face).
    const float az = head_.Azimuth(p);
    const float cos_az = std::max(0.0f, std::cos(az));
    const float w_front = std::min(1.0f, static_cast<float>(o_.front_sweep) * cos_az * cos_az);
    Eigen::Vector3f comb = (1 - w_front) * Tangential(-Eigen::Vector3f::UnitY(), n) +
                           w_front * Tangential(-Eigen::Vector3f::UnitZ(), n);
    // Away from the parting line, in front of the crown, on the upper head.
    const float w_part = SmoothStep(c.y() - 0.01f, c.y() + 0.04f, p.y()) *
                         SmoothStep(crown_.z() - 0.03f, crown_.z() + 0.01f, p.z());
    const float side = p.x() >= c.x() + o_.parting_x_m ? 1.0f : -1.0f;
    comb += 1.5f * w_part * Tangential(side * Eigen::Vector3f::UnitX(), n);
    // Radially out of the crown whorl, twisted.
    const Eigen::Vector3f r = Tangential(p - crown_, n);
    const float rn = r.norm();
    if (rn > 1e-6f) {
      const float q = rn / static_cast<float>(o_.crown_radius_m);
      const float w_crown = 2.0f * std::exp(-q * q);
      const float tw = static_cast<float>(o_.whorl_twist_deg) * kDegToRad;
      const Eigen::Vector3f radial = r / rn;
      comb += w_crown * (std::cos(tw) * radial + std::sin(tw) * n.cross(radial));
    }
    const float len = comb.norm();
    comb = len > 1e-6f ? Eigen::Vector3f(comb / len) : Perpendicular(n);
    return style_.active() ? style_.Comb(p, n, comb) : comb;
  }

  // Steering away from the face: in front of the face (below the forehead
  // hairline, within the face's breadth), toward the nearer side and back,
  // weighted by face_avoidance and by how far into that region p is. Zero elsewhere.
  Eigen::Vector3f FaceAvoidance(const Eigen::Vector3f& p) const {
    if (o_.face_avoidance <= 0) return Eigen::Vector3f::Zero();
    const Eigen::Vector3f c = head_.cranium_centre();
    const float dx = p.x() - c.x();
    const float w = SmoothStep(c.z() + 0.02f, c.z() + 0.06f, p.z()) *
                    SmoothStep(0.08f, 0.05f, std::abs(dx)) *
                    SmoothStep(face_top_y_ + 0.02f, face_top_y_ - 0.01f, p.y());
    if (w <= 0) return Eigen::Vector3f::Zero();
    const Eigen::Vector3f away(dx >= 0 ? 1.0f : -1.0f, 0.0f, -0.5f);
    return static_cast<float>(o_.face_avoidance) * w * away.normalized();
  }

  // Extra clearance of a strand by its root's height: crown strands lie over nape strands.
  float VolumeOffset(const Eigen::Vector3f& root) const {
    const float f = std::clamp((root.y() - low_y_) / (head_.top_y() - low_y_), 0.0f, 1.0f);
    return static_cast<float>(o_.volume_thickness_m) * f;
  }

  float Clearance(float s, float volume_offset) const {
    const float base = kRootOffset + (static_cast<float>(o_.clearance_m) - kRootOffset) *
                                         SmoothStep(0.0f, 0.005f, s);
    return std::max(kRootOffset, base) +
           volume_offset * SmoothStep(0.0f, static_cast<float>(o_.volume_ramp_m), s);
  }

  // Grows the axis of a strand from its root: `count` steps of step_ each.
  // `style`: the strand's style draws (null: no style).
  void GrowAxis(const ScalpPoint& root, int count, float volume_offset, Rng& rng,
                std::vector<Eigen::Vector3f>* axis, const StrandStyle* style = nullptr) const {
    axis->clear();
    axis->reserve(count + 1);
    Eigen::Vector3f p = root.position + kRootOffset * root.normal;
    const float lift = style && style->lift_rad >= 0
                           ? style->lift_rad
                           : static_cast<float>(o_.root_lift_deg) * kDegToRad;
    StyleGrowth growth;
    Eigen::Vector3f d =
        (std::cos(lift) * Comb(p, root.normal) + std::sin(lift) * root.normal).normalized();
    d = RandomTurn(d, static_cast<float>(o_.root_noise_deg) * kDegToRad, rng);
    if (d.dot(root.normal) < 0.05f)
      d = (d + (0.05f - d.dot(root.normal)) * root.normal).normalized();
    axis->push_back(p);
    const Eigen::Vector3f down = -Eigen::Vector3f::UnitY();
    const float gravity = static_cast<float>(o_.gravity) * (style ? style->gravity_scale : 1.0f);
    const float comb_length = static_cast<float>(o_.comb_length_m);
    Eigen::Vector3f normal = root.normal;  // head normal near p, refreshed every few steps
    for (int k = 1; k <= count; ++k) {
      const float s = (k - 1) * step_;
      const float wc = std::exp(-s / comb_length);
      Eigen::Vector3f target = gravity * down + FaceAvoidance(p);
      if (wc > 0.02f) {
        if (k % 4 == 0) normal = head_.Gradient(p);
        target += wc * Comb(p, normal);
      }
      if (style) {
        if (k % 4 == 0 && wc <= 0.02f) normal = head_.Gradient(p);
        style_.Steer(*style, &growth, p, s, normal, &target);
      }
      const float tl = target.norm();
      if (tl > 1e-6f) d = (d + alpha_ * (target / tl - d)).normalized();
      d = RandomTurn(d, noise_step_, rng);
      Eigen::Vector3f q = p + step_ * d;
      const float clearance = Clearance(s + step_, volume_offset);
      if (head_.SignedDistance(q) < clearance) {
        // Contact: slide along the head (drop the inward part of the step),
        // then push out to the clearance and restore the segment length.
        const Eigen::Vector3f g = head_.Gradient(q);
        normal = g;
        const float dn = d.dot(g);
        if (dn < 0) {
          const Eigen::Vector3f t = d - dn * g;
          if (t.norm() > 1e-4f) d = t.normalized();
        }
        q = head_.PushOut(p + step_ * d, clearance);
        q = p + step_ * (q - p).normalized();
      }
      if (style) {
        style_.Constrain(*style, &growth, s + step_, &q);
        if (head_.SignedDistance(q) < clearance) q = head_.PushOut(q, clearance);
      }
      d = (q - p).normalized();
      p = q;
      axis->push_back(p);
    }
  }

  const WigOptions& o_;
  const Head& head_;
  uint64_t seed_;
  float step_ = 0.0015f;
  float alpha_ = 0.05f;
  float noise_step_ = 0;
  Eigen::Vector3f crown_;
  float low_y_ = 0;
  float face_top_y_ = 0;
  StyleField style_;
};

// Parallel-transport frames along a polyline (n1 starts as `n1_root`, made perpendicular).
void TransportFrames(const std::vector<Eigen::Vector3f>& pts, const Eigen::Vector3f& n1_root,
                     std::vector<Eigen::Vector3f>* n1, std::vector<Eigen::Vector3f>* n2) {
  const size_t n = pts.size();
  n1->resize(n);
  n2->resize(n);
  std::vector<Eigen::Vector3f> t;
  StrandTangents(pts, &t);
  Eigen::Vector3f u = Tangential(n1_root, t[0]);
  if (u.norm() < 1e-6f) u = Perpendicular(t[0]);
  u.normalize();
  for (size_t i = 0; i < n; ++i) {
    if (i > 0) {
      u = Tangential(u, t[i]);
      const float len = u.norm();
      u = len > 1e-6f ? Eigen::Vector3f(u / len) : Perpendicular(t[i]);
    }
    (*n1)[i] = u;
    (*n2)[i] = t[i].cross(u);
  }
}

// Resamples a polyline to n equal arc-length intervals over its first `length` metres.
void ResampleEqual(const std::vector<Eigen::Vector3f>& pts, double length, double step,
                   std::vector<Eigen::Vector3f>* out) {
  std::vector<double> arc(pts.size(), 0);
  for (size_t i = 1; i < pts.size(); ++i) arc[i] = arc[i - 1] + (pts[i] - pts[i - 1]).norm();
  const double total = std::min(length, arc.back());
  const int n = std::max(1, static_cast<int>(std::lround(total / step)));
  out->clear();
  out->reserve(n + 1);
  size_t j = 0;
  for (int i = 0; i <= n; ++i) {
    const double s = total * i / n;
    while (j + 2 < pts.size() && arc[j + 1] < s) ++j;
    const double seg = arc[j + 1] - arc[j];
    const float t = seg > 0 ? static_cast<float>(std::clamp((s - arc[j]) / seg, 0.0, 1.0)) : 0.0f;
    out->push_back(pts[j] + t * (pts[j + 1] - pts[j]));
  }
}

// Arc length per unit axis length of the wave and curl displacement (one
// period of each, on a straight axis), so the axis is grown long enough.
double StyleArcRatio(const WigOptions& o) {
  double ratio = 1.0;
  if (o.curl_radius_m > 0) {
    const double c = 2 * std::numbers::pi * o.curl_radius_m * (1 + o.curl_radius_sigma);
    ratio *= std::sqrt(1 + (c / o.curl_period_m) * (c / o.curl_period_m));
  }
  if (o.wave_amplitude_m > 0) {
    const double k = 2 * std::numbers::pi * o.wave_amplitude_m / o.wave_period_m;
    double arc = 0;
    constexpr int kN = 256;
    for (int i = 0; i < kN; ++i) {
      const double x = (i + 0.5) / kN * 2 * std::numbers::pi;
      arc += std::sqrt(1 + k * k * std::cos(x) * std::cos(x)) / kN;
    }
    ratio *= arc;
  }
  return ratio;
}

}  // namespace

void WigOptions::Check() const {
  MetresPerUnit(strand_units, "strand_units");
  for (int k = 0; k < 3; ++k) {
    HAIRLAB_CHECK(std::isfinite(strand_translation_m[k]), "strand_translation_m must be finite");
    HAIRLAB_CHECK(std::isfinite(strand_rotation_deg[k]), "strand_rotation_deg must be finite");
  }
  CheckPositive("strand_scale", strand_scale);
  CheckRange("strand_clearance_m", strand_clearance_m, -1.0, 0.01);
  CheckRange<int64_t>("num_strands", num_strands, 1, 2'000'000);
  CheckRange("density_per_cm2", density_per_cm2, 0.0, 1000.0);
  CheckRange("segment_length_m", segment_length_m, 0.0005, 0.01);
  CheckRange("length_m", length_m, 0.005, 2.0);
  CheckRange("length_sigma_m", length_sigma_m, 0.0, 1.0);
  CheckRange("length_min_m", length_min_m, 2 * segment_length_m, length_m);
  CheckRange("length_max_m", length_max_m, length_m, 3.0);
  CheckRange("root_lift_deg", root_lift_deg, 0.0, 90.0);
  CheckRange("parting_x_m", parting_x_m, -0.1, 0.1);
  CheckRange("crown_back_deg", crown_back_deg, 0.0, 90.0);
  CheckPositive("crown_radius_m", crown_radius_m);
  CheckRange("whorl_twist_deg", whorl_twist_deg, -90.0, 90.0);
  CheckRange("front_sweep", front_sweep, 0.0, 10.0);
  CheckRange("face_avoidance", face_avoidance, 0.0, 100.0);
  CheckPositive("comb_length_m", comb_length_m);
  CheckRange("gravity", gravity, 0.0, 100.0);
  CheckPositive("bend_length_m", bend_length_m);
  CheckRange("direction_noise_deg", direction_noise_deg, 0.0, 90.0);
  CheckRange("root_noise_deg", root_noise_deg, 0.0, 90.0);
  CheckRange("clearance_m", clearance_m, 0.0, 0.05);
  CheckRange("volume_thickness_m", volume_thickness_m, 0.0, 0.2);
  CheckPositive("volume_ramp_m", volume_ramp_m);
  CheckRange<int64_t>("wisp_size", wisp_size, 1, 1'000'000);
  CheckRange("kmeans_iterations", kmeans_iterations, 0, 1000);
  CheckRange("wisp_direction_weight_m", wisp_direction_weight_m, 0.0, 1.0);
  CheckRange("wisp_elongation", wisp_elongation, 1.0, 100.0);
  CheckRange("clump_strength", clump_strength, 0.0, 1.0);
  CheckPositive("clump_power", clump_power);
  CheckRange("clump_onset_m", clump_onset_m, 0.0, 1.0);
  CheckRange("clump_normal_strength", clump_normal_strength, -1.0, 1.0);
  CheckRange("wisp_radius_m", wisp_radius_m, 0.0, 0.1);
  CheckRange("wisp_thickness_m", wisp_thickness_m, 0.0, 0.1);
  CheckRange("wave_amplitude_m", wave_amplitude_m, 0.0, 0.2);
  CheckPositive("wave_period_m", wave_period_m);
  CheckRange("curl_radius_m", curl_radius_m, 0.0, 0.1);
  CheckPositive("curl_period_m", curl_period_m);
  CheckRange("curl_radius_sigma", curl_radius_sigma, 0.0, 1.0);
  CheckRange("style_ramp_m", style_ramp_m, 0.0, 1.0);
  CheckRange("phase_jitter_rad", phase_jitter_rad, 0.0, 10.0);
  style.Check();
}

WigOptions WigPreset(std::string_view name) {
  WigOptions o;
  if (name == "long_straight") return o;
  if (name == "wavy") {
    o.wave_amplitude_m = 0.01;
    o.wave_period_m = 0.05;
    o.clump_strength = 0.5;
    o.style_ramp_m = 0.04;
    return o;
  }
  if (name == "curly") {
    o.length_m = 0.25;
    o.length_sigma_m = 0.015;
    o.curl_radius_m = 0.008;
    o.curl_period_m = 0.025;
    o.clump_strength = 0.7;
    o.volume_thickness_m = 0.02;
    o.bend_length_m = 0.02;
    return o;
  }
  if (name == "short") {
    o.length_m = 0.065;
    o.length_sigma_m = 0.008;
    o.gravity = 0.15;
    o.comb_length_m = 0.2;
    o.bend_length_m = 0.05;
    o.root_lift_deg = 15;
    o.clump_strength = 0.3;
    o.volume_thickness_m = 0.006;
    o.volume_ramp_m = 0.02;
    return o;
  }
  Fail("unknown wig preset '", name, "' (expected long_straight, wavy, curly or short)");
}

std::vector<std::string> WigPresetNames() { return {"long_straight", "wavy", "curly", "short"}; }

std::string WigSummary::BriefReport() const {
  return StrCat("wig: ", strands, " strands, ", points, " points, ", wisps, " wisps, mean length ",
                mean_length_m * 100, " cm, ", seconds, " s");
}

std::vector<int32_t> ClusterRoots(const std::vector<Eigen::Vector3f>& roots,
                                  const std::vector<Eigen::Vector3f>& directions,
                                  double direction_weight_m, int64_t wisp_size, int iterations,
                                  uint64_t seed, double elongation) {
  const int64_t n = static_cast<int64_t>(roots.size());
  std::vector<int32_t> id(n, 0);
  if (n == 0) return id;
  HAIRLAB_CHECK(wisp_size >= 1, "wisp_size must be >= 1, got ", wisp_size);
  HAIRLAB_CHECK(directions.empty() || directions.size() == roots.size(),
                "ClusterRoots: ", directions.size(), " directions for ", n, " roots");
  std::vector<Feature> features(n);
  for (int64_t i = 0; i < n; ++i) {
    features[i].head<3>() = roots[i];
    if (elongation > 1 && !directions.empty())
      features[i].head<3>() -=
          static_cast<float>(1 - 1 / elongation) * roots[i].dot(directions[i]) * directions[i];
    features[i].tail<3>() = directions.empty()
                                ? Eigen::Vector3f::Zero()
                                : Eigen::Vector3f(directions[i] * direction_weight_m);
  }
  const int64_t k = std::clamp<int64_t>((n + wisp_size - 1) / wisp_size, 1, n);
  // Initial centres: k distinct roots (partial Fisher-Yates).
  std::vector<int64_t> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  Rng rng(seed, {3});
  for (int64_t i = 0; i < k; ++i) std::swap(perm[i], perm[i + rng.UniformInt(n - i)]);
  std::vector<Feature> centres(k);
  for (int64_t i = 0; i < k; ++i) centres[i] = features[perm[i]];
  auto assign = [&]() {
    KdCloud cloud{&centres};
    KdTree tree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(8));
    ParallelFor(
        0, n,
        [&](int64_t i) {
          uint32_t index = 0;
          float dist = 0;
          tree.knnSearch(features[i].data(), 1, &index, &dist);
          id[i] = static_cast<int32_t>(index);
        },
        1024);
  };
  assign();
  for (int it = 0; it < iterations; ++it) {
    std::vector<Eigen::Matrix<double, 6, 1>> sum(k, Eigen::Matrix<double, 6, 1>::Zero());
    std::vector<int64_t> count(k, 0);
    for (int64_t i = 0; i < n; ++i) {  // in order: deterministic sums
      sum[id[i]] += features[i].cast<double>();
      ++count[id[i]];
    }
    for (int64_t c = 0; c < k; ++c)
      if (count[c] > 0) centres[c] = (sum[c] / count[c]).cast<float>();
    assign();
  }
  // Renumber to drop empty clusters (ids in order of cluster index).
  std::vector<int32_t> remap(k, -1);
  for (int64_t i = 0; i < n; ++i) remap[id[i]] = 0;
  int32_t next = 0;
  for (int64_t c = 0; c < k; ++c)
    if (remap[c] == 0) remap[c] = next++;
  for (int64_t i = 0; i < n; ++i) id[i] = remap[id[i]];
  return id;
}

namespace {

Wig ProceduralWig(const WigOptions& o, const Head& head, uint64_t seed) {
  const int64_t n =
      o.density_per_cm2 > 0
          ? std::max<int64_t>(1, std::llround(o.density_per_cm2 * head.ScalpArea() * 1e4))
          : o.num_strands;
  // 1. Roots.
  std::vector<ScalpPoint> roots(n);
  ParallelFor(
      0, n,
      [&](int64_t i) {
        Rng rng(seed, {1, static_cast<uint64_t>(i)});
        roots[i] = head.SampleScalp(rng);
      },
      256);
  // 2. Wisps (by root position and combing direction) and their centre strands.
  const Grower grower(o, head, seed);
  std::vector<Eigen::Vector3f> root_pos(n), root_dir(n);
  for (int64_t i = 0; i < n; ++i) {
    root_pos[i] = roots[i].position;
    root_dir[i] = grower.Comb(roots[i].position, roots[i].normal);
  }
  Wig wig;
  wig.wisp_id = ClusterRoots(root_pos, root_dir, o.wisp_direction_weight_m, o.wisp_size,
                             o.kmeans_iterations, seed, o.wisp_elongation);
  const int32_t num_wisps =
      n > 0 ? *std::max_element(wig.wisp_id.begin(), wig.wisp_id.end()) + 1 : 0;
  std::vector<Eigen::Vector3d> centroid(num_wisps, Eigen::Vector3d::Zero());
  std::vector<int64_t> members(num_wisps, 0);
  for (int64_t i = 0; i < n; ++i) {
    centroid[wig.wisp_id[i]] += root_pos[i].cast<double>();
    ++members[wig.wisp_id[i]];
  }
  std::vector<int64_t> centre(num_wisps, -1);
  std::vector<double> best(num_wisps, 1e30);
  for (int64_t i = 0; i < n; ++i) {
    const int32_t w = wig.wisp_id[i];
    const double d = (root_pos[i].cast<double>() - centroid[w] / members[w]).squaredNorm();
    if (d < best[w]) {
      best[w] = d;
      centre[w] = i;
    }
  }

  const double arc_ratio = StyleArcRatio(o);
  // Per-strand draws, in a fixed order from the strand's own stream.
  struct StrandDraw {
    float length;
    int axis_steps;
  };
  // The style's draws of every strand (layer lengths, sweeps, turns, flyaways).
  std::vector<StrandStyle> styles;
  if (o.style.active()) {
    styles.resize(n);
    ParallelFor(
        0, n,
        [&](int64_t i) { styles[i] = grower.style_.Draw(seed, i, wig.wisp_id[i], roots[i]); },
        256);
  }
  const StrandStyle* no_style = nullptr;
  auto style_of = [&](int64_t i) { return styles.empty() ? no_style : &styles[i]; };
  auto draw_length = [&](Rng& rng, int64_t i) {
    StrandDraw d;
    d.length = static_cast<float>(
        std::clamp(rng.Normal(o.length_m, o.length_sigma_m), o.length_min_m, o.length_max_m));
    if (!styles.empty() && styles[i].length_m > 0)
      d.length = static_cast<float>(
          std::clamp<double>(styles[i].length_m, o.length_min_m, o.length_max_m));
    // Grown longer than needed (clumping and collision change the arc a little)
    // and cut to the length after styling.
    const double axis_len = d.length / arc_ratio * 1.1 + 0.01;
    d.axis_steps = std::max(2, static_cast<int>(std::ceil(axis_len / o.segment_length_m)) + 1);
    return d;
  };
  // Pass 1: the wisp centres' axes (their streams replay identically in pass 2).
  std::vector<std::vector<Eigen::Vector3f>> centre_axis(num_wisps);
  ParallelFor(0, num_wisps, [&](int64_t w) {
    const int64_t i = centre[w];
    Rng rng(seed, {2, static_cast<uint64_t>(i)});
    const StrandDraw d = draw_length(rng, i);
    grower.GrowAxis(roots[i], d.axis_steps, grower.VolumeOffset(roots[i].position), rng,
                    &centre_axis[w], style_of(i));
  });
  std::vector<float> wisp_phase(num_wisps), wisp_phase2(num_wisps);
  for (int32_t w = 0; w < num_wisps; ++w) {
    Rng rng(seed, {4, static_cast<uint64_t>(w)});
    wisp_phase[w] = static_cast<float>(rng.Uniform(0, 2 * std::numbers::pi));
    wisp_phase2[w] = static_cast<float>(rng.Uniform(0, 2 * std::numbers::pi));
  }

  // Pass 2: every strand.
  std::vector<std::vector<Eigen::Vector3f>> out(n);
  const float step = static_cast<float>(o.segment_length_m);
  ParallelFor(
      0, n,
      [&](int64_t i) {
        Rng rng(seed, {2, static_cast<uint64_t>(i)});
        const StrandDraw d = draw_length(rng, i);
        const float volume = grower.VolumeOffset(roots[i].position);
        std::vector<Eigen::Vector3f> axis;
        grower.GrowAxis(roots[i], d.axis_steps, volume, rng, &axis, style_of(i));
        const int32_t w = wig.wisp_id[i];
        // 4. Clumping: pull toward the closest point of the centre strand's axis
        // (a lateral pull, so the arc length and the tip's place along the wisp
        // stay; pulling toward the same arc length would also drag along the wisp).
        const bool same_group =
            styles.empty() || StyleGroup(styles[i]) == StyleGroup(styles[centre[w]]);
        if (centre[w] != i && same_group &&
            (o.clump_strength > 0 || o.clump_normal_strength > 0 || o.wisp_radius_m > 0 ||
             o.wisp_thickness_m > 0)) {
          const auto& c = centre_axis[w];
          const float strength = static_cast<float>(o.clump_strength);
          const float power = static_cast<float>(o.clump_power);
          const float onset = static_cast<float>(o.clump_onset_m);
          const float radius = static_cast<float>(o.wisp_radius_m);
          const float thickness = static_cast<float>(o.wisp_thickness_m);
          const float normal_strength = static_cast<float>(
              o.clump_normal_strength < 0 ? o.clump_strength : o.clump_normal_strength);
          // The head's vertical axis through the cranium centre, at p's height
          // (the centre itself above it): "out of the hair layer" points away from it.
          const Eigen::Vector3f hc = head.cranium_centre();
          auto head_axis = [&](const Eigen::Vector3f& q) {
            return Eigen::Vector3f(hc.x(), std::min(q.y(), hc.y()), hc.z());
          };
          size_t j = 0;  // the match moves monotonically along the centre strand
          for (size_t k = 1; k < axis.size(); ++k) {
            const Eigen::Vector3f p = axis[k];
            size_t best = j;
            float best_d = (c[j] - p).squaredNorm();
            for (size_t m = j + 1; m < std::min(c.size(), j + 12); ++m) {
              const float dm = (c[m] - p).squaredNorm();
              if (dm < best_d) {
                best_d = dm;
                best = m;
              }
            }
            j = best;
            Eigen::Vector3f target;
            if (j + 1 < c.size()) {
              // Closest point on the segments around c[j] (a line past the centre's end).
              const Eigen::Vector3f t = (c[j + 1] - c[j]) / step;
              const float u = (p - c[j]).dot(t);
              target = c[j] + (j == 0 ? std::max(0.0f, u) : u) * t;
            } else {
              const Eigen::Vector3f t = (c[j] - c[j - 1]) / step;
              target = c[j] + (p - c[j]).dot(t) * t;
            }
            const float s = step * k;
            // The profile: "wisp" holds the pull from clump_onset_m on, "tip" grows it to the tip.
            const float ramp = onset > 0 ? SmoothStep(0.0f, onset, s)
                                         : std::pow(std::min(1.0f, s / d.length), power);
            // Split the offset into across the hair layer (along the outward
            // direction from the head's vertical axis, normal to the centre's
            // tangent) and along it: wisps flatten into ribbons that lie on the
            // layer below them, rather than round bundles with gaps between.
            const Eigen::Vector3f off = p - target;
            Eigen::Vector3f out = target - head_axis(target);
            const Eigen::Vector3f tc =
                (j + 1 < c.size() ? c[j + 1] - c[j] : c[j] - c[j - 1]).normalized();
            out = Tangential(out, tc);
            const float on = out.norm();
            out = on > 1e-6f ? Eigen::Vector3f(out / on) : Perpendicular(tc);
            float across = off.dot(out);
            Eigen::Vector3f along = off - across * out;
            across *= 1 - normal_strength * ramp;
            along *= 1 - strength * ramp;
            // Soft caps: offsets well inside stay, farther ones approach the cap.
            if (radius > 0) {
              const float r = along.norm();
              if (r > 1e-9f) along *= 1 - ramp + ramp * radius * std::tanh(r / radius) / r;
            }
            if (thickness > 0) {
              const float r = std::abs(across);
              if (r > 1e-9f) across *= 1 - ramp + ramp * thickness * std::tanh(r / thickness) / r;
            }
            axis[k] = target + along + across * out;
          }
        }
        // 5. Wave and curl.
        const float phase = wisp_phase[w] + static_cast<float>(rng.Normal() * o.phase_jitter_rad);
        const float phase2 = wisp_phase2[w] + static_cast<float>(rng.Normal() * o.phase_jitter_rad);
        const float curl_r = static_cast<float>(
            o.curl_radius_m * std::max(0.3, 1 + o.curl_radius_sigma * rng.Normal()));
        std::vector<Eigen::Vector3f> pts = axis;
        if (o.wave_amplitude_m > 0 || o.curl_radius_m > 0) {
          std::vector<Eigen::Vector3f> n1, n2;
          const Eigen::Vector3f side = roots[i].normal.cross(axis[1] - axis[0]);
          TransportFrames(axis, side, &n1, &n2);
          float s = 0;
          for (size_t k = 0; k < axis.size(); ++k) {
            if (k > 0) s += (axis[k] - axis[k - 1]).norm();
            const float ramp =
                o.style_ramp_m > 0 ? SmoothStep(0.0f, static_cast<float>(o.style_ramp_m), s) : 1.0f;
            Eigen::Vector3f off = Eigen::Vector3f::Zero();
            if (o.wave_amplitude_m > 0)
              off += static_cast<float>(o.wave_amplitude_m) *
                     std::sin(2 * kPi * s / static_cast<float>(o.wave_period_m) + phase2) * n1[k];
            if (o.curl_radius_m > 0) {
              const float th = 2 * kPi * s / static_cast<float>(o.curl_period_m) + phase;
              off += curl_r * (std::cos(th) * n1[k] + std::sin(th) * n2[k]);
            }
            pts[k] += ramp * off;
          }
        }
        // Collision (clumping, wave and curl may have moved points into the head).
        {
          float s = 0;
          for (size_t k = 1; k < pts.size(); ++k) {
            s += step;
            const float clearance = grower.Clearance(s, volume);
            if (head.SignedDistance(pts[k]) < clearance) pts[k] = head.PushOut(pts[k], clearance);
          }
        }
        // 6. Equal segments over exactly the strand's length, then follow-the-leader
        // so that a kink (where a pushed point doubled back) keeps its segment length.
        std::vector<Eigen::Vector3f>& r = out[i];
        ResampleEqual(pts, d.length, o.segment_length_m, &r);
        if (r.size() >= 2) {
          float arc = 0;
          for (size_t k = 1; k < r.size(); ++k) arc += (r[k] - r[k - 1]).norm();
          const float spacing = std::min(d.length, arc) / (r.size() - 1);
          for (size_t k = 1; k < r.size(); ++k) {
            Eigen::Vector3f dir = r[k] - r[k - 1];
            const float len = dir.norm();
            if (len < 1e-9f) continue;
            Eigen::Vector3f q = r[k - 1] + (spacing / len) * dir;
            const float clearance = grower.Clearance(spacing * k, volume);
            if (head.SignedDistance(q) < kRootOffset) {
              const Eigen::Vector3f pushed = head.PushOut(q, clearance);
              q = r[k - 1] + spacing * (pushed - r[k - 1]).normalized();
              if (head.SignedDistance(q) < 0) q = pushed;
            }
            r[k] = q;
          }
        }
      },
      16);

  int64_t total = 0;
  for (const auto& s : out) total += static_cast<int64_t>(s.size());
  wig.strands.Reserve(n, total);
  for (const auto& s : out) wig.strands.AddStrand(s);
  return wig;
}

}  // namespace

Wig GenerateWig(const WigOptions& options, const Head& head, uint64_t seed,
                const std::filesystem::path& base_dir) {
  CheckOptions(options);
  const auto start = std::chrono::steady_clock::now();
  Wig wig;
  if (options.enabled) {
    wig = options.FromStrandFiles() ? StrandFileWig(options, head, seed, base_dir)
                                    : ProceduralWig(options, head, seed);
  }
  wig.summary.strands = wig.strands.NumStrands();
  wig.summary.points = wig.strands.NumPoints();
  wig.summary.wisps =
      wig.wisp_id.empty() ? 0 : *std::max_element(wig.wisp_id.begin(), wig.wisp_id.end()) + 1;
  wig.summary.mean_length_m =
      wig.summary.strands > 0 ? wig.strands.TotalLength() / wig.summary.strands : 0.0;
  wig.summary.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return wig;
}

}  // namespace hairlab
