#include "sim/wig_style.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Geometry>

#include "core/error.h"
#include "core/options.h"
#include "core/rng.h"

namespace hairlab {

namespace {

constexpr float kDegToRad = std::numbers::pi_v<float> / 180.0f;

using wig_geometry::SmoothStep;
using wig_geometry::Tangential;

// 1 up to 0.6 of `hold`, fading to 0 at `hold`.
float Hold(float hold, float s) { return hold > 0 ? SmoothStep(hold, 0.6f * hold, s) : 0.0f; }

}  // namespace

void WigStyleOptions::Check() const {
  HAIRLAB_CHECK(kind == "none" || kind == "side_swept" || kind == "layered" ||
                    kind == "ponytail" || kind == "messy",
                "style.kind must be none, side_swept, layered, ponytail or messy, got '", kind,
                "'");
  CheckRange("style.sweep_length_m", sweep_length_m, 0.0, 1.0);
  CheckRange("style.sweep_length_spread", sweep_length_spread, 0.0, 0.95);
  CheckRange("style.sweep_back_deg", sweep_back_deg, -90.0, 90.0);
  CheckRange("style.sweep_strength", sweep_strength, 0.0, 100.0);
  CheckRange("style.sweep_min_height", sweep_min_height, 0.0, 1.0);
  CheckRange("style.sweep_fan_deg", sweep_fan_deg, -90.0, 90.0);
  CheckRange("style.sweep_wisp_deg", sweep_wisp_deg, 0.0, 90.0);
  CheckRange("style.stray_share", stray_share, 0.0, 1.0);
  CheckRange("style.stray_turn_deg", stray_turn_deg, 0.0, 90.0);
  CheckRange("style.tail_twist_deg", tail_twist_deg, -60.0, 60.0);
  HAIRLAB_CHECK(!layer_lengths_m.empty() && layer_lengths_m.size() <= 16,
                "style.layer_lengths_m must hold 1 to 16 lengths, got ", layer_lengths_m.size());
  for (size_t i = 0; i < layer_lengths_m.size(); ++i)
    CheckRange(StrCat("style.layer_lengths_m[", i, "]").c_str(), layer_lengths_m[i], 0.01, 2.0);
  CheckRange("style.layer_angle_deg", layer_angle_deg, -90.0, 90.0);
  CheckRange("style.layer_jitter", layer_jitter, 0.0, 1.0);
  CheckRange("style.layer_length_sigma_m", layer_length_sigma_m, 0.0, 0.5);
  CheckRange("style.layer_hold_m", layer_hold_m, 0.0, 2.0);
  CheckRange("style.tie_back_deg", tie_back_deg, 0.0, 150.0);
  CheckRange("style.tie_radius_m", tie_radius_m, 0.002, 0.05);
  CheckRange("style.slot_jitter_deg", slot_jitter_deg, 0.0, 180.0);
  CheckRange("style.tie_pull", tie_pull, 0.0, 100.0);
  CheckRange("style.tail_spread_deg", tail_spread_deg, 0.0, 60.0);
  CheckRange("style.tail_lift_m", tail_lift_m, 0.0, 0.5);
  CheckRange("style.tie_guide_m", tie_guide_m, 0.0, 0.2);
  CheckRange("style.wisp_turn_deg", wisp_turn_deg, 0.0, 90.0);
  CheckRange("style.turn_length_m", turn_length_m, 0.0, 2.0);
  CheckRange("style.flyaway_share", flyaway_share, 0.0, 1.0);
  CheckRange("style.flyaway_lift_deg", flyaway_lift_deg, 0.0, 90.0);
  CheckRange("style.flyaway_gravity", flyaway_gravity, 0.0, 1.0);
}

StyleField::StyleField(const WigStyleOptions& style, const Head& head, double parting_x_m,
                       float low_y)
    : o_(style), head_(head), parting_x_(static_cast<float>(parting_x_m)), low_y_(low_y) {
  if (o_.kind != "ponytail") return;
  // The tie on the head's surface, tie_back_deg from the top toward the back,
  // lifted out of the hair's volume by its radius.
  const Eigen::Vector3f c = head.cranium_centre();
  const float th = static_cast<float>(o_.tie_back_deg) * kDegToRad;
  Eigen::Vector3f p = c + 0.2f * Eigen::Vector3f(0, std::cos(th), -std::sin(th));
  for (int it = 0; it < 20; ++it) p -= head.SignedDistance(p) * head.Gradient(p);
  const Eigen::Vector3f n = head.Gradient(p);
  tie_ = p + (0.01f + static_cast<float>(o_.tie_radius_m)) * n;
  // The tail leaves the tie down and out from the head.
  tail_dir_ = (-Eigen::Vector3f::UnitY() + 0.6f * Tangential(n, Eigen::Vector3f::UnitY()).normalized())
                  .normalized();
}

float StyleField::HeightShare(const Eigen::Vector3f& p) const {
  return std::clamp((p.y() - low_y_) / (head_.top_y() - low_y_), 0.0f, 1.0f);
}

Eigen::Vector3f StyleField::TurnAround(const Eigen::Vector3f& v, const Eigen::Vector3f& n,
                                       float angle) const {
  return Eigen::AngleAxisf(angle, n) * v;
}

Eigen::Vector3f StyleField::Comb(const Eigen::Vector3f& p, const Eigen::Vector3f& n,
                                 const Eigen::Vector3f& comb) const {
  if (o_.kind == "side_swept") {
    if (HeightShare(p) < o_.sweep_min_height) return comb;
    // The far side: across the crown toward -x, turned toward the back. The
    // near side: back behind the ear (toward -z and out to +x).
    const float b = static_cast<float>(o_.sweep_back_deg) * kDegToRad;
    const Eigen::Vector3f world =
        p.x() < parting_x_
            ? Eigen::Vector3f(std::cos(b) * -Eigen::Vector3f::UnitX() +
                              std::sin(b) * -Eigen::Vector3f::UnitZ())
            : Eigen::Vector3f(-Eigen::Vector3f::UnitZ() + 0.3f * Eigen::Vector3f::UnitX());
    const Eigen::Vector3f sweep = Tangential(world, n);
    return sweep.norm() > 1e-4f ? Eigen::Vector3f(sweep.normalized()) : comb;
  }
  if (o_.kind == "ponytail") {
    const Eigen::Vector3f to = Tangential(tie_ - p, n);
    return to.norm() > 1e-4f ? Eigen::Vector3f(to.normalized()) : comb;
  }
  return comb;
}

StrandStyle StyleField::Draw(uint64_t seed, int64_t strand, int32_t wisp,
                             const ScalpPoint& root) const {
  StrandStyle st;
  if (!active()) return st;
  Rng rng(seed, {5, static_cast<uint64_t>(strand)});
  const float f = HeightShare(root.position);
  Rng wisp_rng(seed, {6, static_cast<uint64_t>(std::max(0, wisp))});
  st.wisp_turn_rad = static_cast<float>(wisp_rng.Normal() * o_.wisp_turn_deg) * kDegToRad;
  st.wisp_hold_m = static_cast<float>(o_.turn_length_m);
  if (o_.kind == "side_swept") {
    st.swept = f >= o_.sweep_min_height;
    // The wisp's hold and sweep turn; its strands' holds around the wisp's.
    const double wisp_hold = 1 + o_.sweep_length_spread * wisp_rng.Uniform(-1.0, 1.0);
    const double wisp_sweep = wisp_rng.Normal() * o_.sweep_wisp_deg;
    st.hold_m = static_cast<float>(
        o_.sweep_length_m * wisp_hold * (1 + 0.1 * o_.sweep_length_spread * rng.Uniform(-1.0, 1.0)));
    // From the front of the parting (+z) to its back, over the cranium's ~16 cm.
    const float z = (root.position.z() - head_.cranium_centre().z()) / 0.08f;
    st.turn_rad = static_cast<float>(o_.sweep_fan_deg * 0.5 * std::clamp(z, -1.0f, 1.0f) +
                                     wisp_sweep) *
                  kDegToRad;
  } else if (o_.kind == "layered") {
    const int layers = static_cast<int>(o_.layer_lengths_m.size());
    const double share = std::clamp(f + o_.layer_jitter * rng.Normal(), 0.0, 0.999);
    st.layer = std::clamp(static_cast<int>((1 - share) * layers), 0, layers - 1);
    st.length_m = static_cast<float>(
        std::max(0.02, o_.layer_lengths_m[st.layer] + o_.layer_length_sigma_m * rng.Normal()));
    // Layer by layer turned one way and the other, the lowest by half.
    const int above = layers - 1 - st.layer;
    st.turn_rad = static_cast<float>(o_.layer_angle_deg) * kDegToRad *
                  (above == 0 ? -0.5f : (above % 2 == 1 ? 1.0f : -1.0f));
    st.hold_m = static_cast<float>(o_.layer_hold_m);
  } else if (o_.kind == "ponytail") {
    // The slot: on the side of the tie's disc the strand arrives from.
    const Eigen::Vector3f from = root.position - tie_;
    Eigen::Vector3f side = from - from.dot(tail_dir_) * tail_dir_;
    const Eigen::Vector3f u0 = tail_dir_.cross(Eigen::Vector3f::UnitX()).normalized();
    side = side.norm() > 1e-4f ? Eigen::Vector3f(side.normalized()) : u0;
    // Give or take slot_jitter_deg around the band: neighbouring strands
    // converge on slots apart, so they cross at small angles on the way.
    const float jitter =
        static_cast<float>(rng.Normal()) * static_cast<float>(o_.slot_jitter_deg) * kDegToRad;
    side = Eigen::AngleAxisf(jitter, tail_dir_) * side;
    st.slot = static_cast<float>(o_.tie_radius_m * std::sqrt(rng.Uniform())) * side;
    const double phi = rng.Uniform(0, 2 * std::numbers::pi);
    const double spread = std::tan(o_.tail_spread_deg * kDegToRad * std::sqrt(rng.Uniform()));
    const Eigen::Vector3f u = tail_dir_.cross(Eigen::Vector3f::UnitX()).normalized();
    const Eigen::Vector3f w = tail_dir_.cross(u);
    st.fan = static_cast<float>(spread) *
             (static_cast<float>(std::cos(phi)) * u + static_cast<float>(std::sin(phi)) * w);
  } else if (o_.kind == "messy") {
    if (rng.Uniform() < o_.flyaway_share) {
      st.flyaway = true;
      st.lift_rad = static_cast<float>(o_.flyaway_lift_deg) * kDegToRad;
      st.gravity_scale = static_cast<float>(o_.flyaway_gravity);
      // A flyaway goes its own way, not its wisp's.
      st.wisp_turn_rad = static_cast<float>(rng.Normal() * 2 * o_.wisp_turn_deg) * kDegToRad;
      st.wisp_hold_m = static_cast<float>(2 * o_.turn_length_m);
    }
  }
  if (!st.flyaway && rng.Uniform() < o_.stray_share) {
    st.stray = true;
    st.wisp_turn_rad = static_cast<float>(rng.Normal() * o_.stray_turn_deg) * kDegToRad;
    st.wisp_hold_m = static_cast<float>(o_.turn_length_m * rng.Uniform(0.5, 1.5));
  }
  return st;
}

void StyleField::Steer(const StrandStyle& st, StyleGrowth* growth, const Eigen::Vector3f& p,
                       float s, const Eigen::Vector3f& normal, Eigen::Vector3f* target) const {
  if (o_.kind == "side_swept") {
    const float w = st.swept ? static_cast<float>(o_.sweep_strength) * Hold(st.hold_m, s) : 0.0f;
    if (w > 0)
      *target += w * TurnAround(Comb(p, normal, Eigen::Vector3f::Zero()), normal, st.turn_rad);
  } else if (o_.kind == "layered") {
    const float a = st.turn_rad * Hold(st.hold_m, s);
    if (a != 0) *target = TurnAround(*target, normal, a);
  } else if (o_.kind == "ponytail") {
    if (!growth->tied) {
      const Eigen::Vector3f to = tie_ + st.slot - p;
      const float dist = to.norm();
      // Over the scalp while far, held to it by the pull toward the slot (a
      // strand under tension wraps the head: the straight line to the slot
      // points into the head, and the collision slides it along the scalp),
      // straight in near the tie.
      const Eigen::Vector3f chord = to / std::max(dist, 1e-6f);
      Eigen::Vector3f dir = Tangential(to, normal);
      if (dir.norm() > 1e-6f) dir.normalize();
      const float near = SmoothStep(0.05f, 0.02f, dist);
      dir = (1 - near) * (dir + chord).normalized() + near * chord;
      *target = static_cast<float>(o_.tie_pull) * dir + 0.2f * *target;
    } else {
      const float since = s - growth->tied_at_m;
      // Wound around the tail's axis: the offset from it, turned a quarter about it.
      const Eigen::Vector3f off = p - tie_;
      const Eigen::Vector3f radial = off - off.dot(tail_dir_) * tail_dir_;
      Eigen::Vector3f wind = Eigen::Vector3f::Zero();
      if (radial.norm() > 1e-4f)
        wind = std::tan(static_cast<float>(o_.tail_twist_deg) * kDegToRad) *
               tail_dir_.cross(radial.normalized());
      const Eigen::Vector3f out = tail_dir_ + st.fan + wind;
      const float lift = o_.tail_lift_m > 0 ? SmoothStep(static_cast<float>(o_.tail_lift_m), 0.0f, since) : 0.0f;
      *target = (1 - lift) * *target + (1 + lift) * out;
    }
  }
  // A ponytail's wisps and strays turn again below the tie, around the
  // tail's surface normal (the strand's offset from the tail's axis): the
  // tail's wisps fall across one another as the scalp's do.
  const bool tail = o_.kind == "ponytail" && growth->tied;
  const float a = st.wisp_turn_rad * Hold(st.wisp_hold_m, tail ? s - growth->tied_at_m : s);
  if (a == 0) return;
  Eigen::Vector3f axis = normal;
  if (tail) {
    const Eigen::Vector3f off = p - tie_;
    const Eigen::Vector3f radial = off - off.dot(tail_dir_) * tail_dir_;
    if (radial.norm() > 1e-3f) axis = radial.normalized();
  }
  *target = TurnAround(*target, axis, a);
}

void StyleField::Constrain(const StrandStyle& st, StyleGrowth* growth, float s,
                           Eigen::Vector3f* q) const {
  if (o_.kind != "ponytail") return;
  const float r = static_cast<float>(o_.tie_radius_m);
  if (!growth->tied) {
    // The gathering hand: near its slot the step turns toward it, fully at a
    // third of tie_guide_m, keeping the step's length.
    const Eigen::Vector3f slot = tie_ + st.slot;
    if (growth->has_last) {
      const Eigen::Vector3f& p = growth->last;
      const Eigen::Vector3f to = slot - p;
      const float dist = to.norm();
      const float guide = static_cast<float>(o_.tie_guide_m);
      const float w = guide > 0 ? SmoothStep(guide, guide / 3, dist) : 0.0f;
      const Eigen::Vector3f step = *q - p;
      const float len = step.norm();
      if (w > 0 && dist > 1e-6f && len > 1e-9f) {
        const Eigen::Vector3f dir = ((1 - w) * step / len + w * to / dist).normalized();
        *q = p + std::min(len, dist) * dir;
      }
    }
    // Tied: at its slot, or anywhere in the band's disc.
    const Eigen::Vector3f off = *q - tie_;
    const float along = off.dot(tail_dir_);
    const float across = (off - along * tail_dir_).norm();
    if ((*q - slot).norm() < 0.25f * r || off.norm() < r ||
        (across < r && std::abs(along) < 0.25f * r)) {
      growth->tied = true;
      growth->tied_at_m = s;
    }
    growth->has_last = true;
    growth->last = *q;
    return;
  }
  // The band holds the bundle for its first centimetre below the tie.
  if (s - growth->tied_at_m > 0.01f) return;
  const Eigen::Vector3f off = *q - tie_;
  const Eigen::Vector3f across = off - off.dot(tail_dir_) * tail_dir_;
  const float a = across.norm();
  if (a > r) *q -= (1 - r / a) * across;
}

}  // namespace hairlab
