#include "sim/wig_children.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <span>

#include "core/error.h"
#include "core/kd_tree.h"
#include "core/parallel.h"
#include "core/rng.h"

namespace hairlab {
namespace {

// One strand file's guides: their roots and a tree over them.
struct Layer {
  std::vector<int64_t> guides;  // indices into the guide model
  std::vector<Eigen::Vector3f> roots;
  std::unique_ptr<CloudKdTree> tree;
};

// A guide's point at normalised arc length t in [0, 1].
class ArcSampler {
 public:
  void Build(std::span<const Eigen::Vector3f> pts) {
    pts_ = pts;
    arc_.assign(pts.size(), 0.0f);
    for (size_t k = 1; k < pts.size(); ++k) arc_[k] = arc_[k - 1] + (pts[k] - pts[k - 1]).norm();
  }
  float length() const { return arc_.empty() ? 0.0f : arc_.back(); }
  float ArcAt(size_t k) const { return arc_[k]; }
  Eigen::Vector3f At(float t) const {
    const float s = std::clamp(t, 0.0f, 1.0f) * length();
    const size_t j = std::min<size_t>(
        std::upper_bound(arc_.begin(), arc_.end(), s) - arc_.begin(), arc_.size() - 1);
    if (j == 0) return pts_[0];
    const float seg = arc_[j] - arc_[j - 1];
    const float u = seg > 0 ? (s - arc_[j - 1]) / seg : 0.0f;
    return pts_[j - 1] + u * (pts_[j] - pts_[j - 1]);
  }

 private:
  std::span<const Eigen::Vector3f> pts_;
  std::vector<float> arc_;
};

Eigen::Vector3f AnyPerpendicular(const Eigen::Vector3f& d) {
  const Eigen::Vector3f a =
      std::abs(d.x()) < 0.9f ? Eigen::Vector3f::UnitX() : Eigen::Vector3f::UnitY();
  return d.cross(a).normalized();
}

// Moves p along the head's gradient until its signed distance is `target`.
Eigen::Vector3f ToDistance(const Head& head, Eigen::Vector3f p, float target) {
  for (int it = 0; it < 6; ++it) {
    const float e = head.SignedDistance(p) - target;
    if (std::abs(e) < 1e-5f) break;
    p -= e * head.Gradient(p);
  }
  return p;
}

}  // namespace

Eigen::Vector3f PushOutFully(const Head& head, Eigen::Vector3f p, float clearance) {
  // Head::PushOut follows one gradient a few steps; near a concave part of a
  // mesh bust (under the jaw, at the shoulders) that can stop short: repeat.
  for (int round = 0; round < 8 && head.SignedDistance(p) < clearance; ++round)
    p = head.PushOut(p, clearance);
  return p;
}

void ChildrenOptions::Check() const {
  CheckRange<int64_t>("fibres", fibres, 0, 5'000'000);
  CheckRange<int64_t>("per_guide", per_guide, -1, 100'000);
  CheckRange("parents", parents, 1, 16);
  CheckRange("root_mix", root_mix, 0.0, 1.0);
  CheckRange("clump", clump, 0.0, 1.0);
  CheckPositive("clump_shape", clump_shape);
  CheckRange("noise_m", noise_m, 0.0, 0.05);
  CheckRange("clearance_m", clearance_m, 0.0, 0.01);
}

int64_t ChildrenPerGuide(const ChildrenOptions& o, int64_t guides) {
  if (!o.enabled || guides <= 0) return 0;
  if (o.per_guide >= 0) return o.per_guide;
  const int64_t total = std::llround(static_cast<double>(o.fibres) / static_cast<double>(guides));
  return std::max<int64_t>(0, total - 1);
}

HairModel MakeChildren(const HairModel& guides, const std::vector<int32_t>& layer,
                       const ChildrenOptions& o, const Head& head, uint64_t seed,
                       std::vector<int64_t>* parent) {
  CheckOptions(o);
  const int64_t n = guides.NumStrands();
  HAIRLAB_CHECK(static_cast<int64_t>(layer.size()) == n, "children: ", layer.size(),
                " layer ids for ", n, " guides");
  const int64_t per = ChildrenPerGuide(o, n);
  HairModel out;
  if (parent) parent->clear();
  if (per == 0 || n == 0) return out;

  // Layers and their root trees.
  const int32_t num_layers = *std::max_element(layer.begin(), layer.end()) + 1;
  std::vector<Layer> layers(num_layers);
  for (int64_t g = 0; g < n; ++g) {
    HAIRLAB_CHECK(layer[g] >= 0 && guides.StrandSize(g) >= 2, "children: guide ", g,
                  " needs a layer id and 2 or more points");
    Layer& l = layers[layer[g]];
    l.guides.push_back(g);
    l.roots.push_back(guides.Strand(g)[0]);
  }
  for (Layer& l : layers) {
    if (l.roots.empty()) continue;
    l.tree = std::make_unique<CloudKdTree>(&l.roots, 10);
  }
  std::vector<ArcSampler> arc(n);
  std::vector<float> root_sd(n);
  ParallelFor(
      0, n,
      [&](int64_t g) {
        arc[g].Build(guides.Strand(g));
        root_sd[g] = head.SignedDistance(guides.Strand(g)[0]);
      },
      256);

  // Sizes: child (g, j) has guide g's point count.
  out.offsets.assign(n * per + 1, 0);
  for (int64_t g = 0; g < n; ++g)
    for (int64_t j = 0; j < per; ++j)
      out.offsets[g * per + j + 1] = out.offsets[g * per + j] + guides.StrandSize(g);
  out.points.resize(static_cast<size_t>(out.offsets.back()));
  if (parent) {
    parent->resize(n * per);
    for (int64_t c = 0; c < n * per; ++c) (*parent)[c] = c / per;
  }

  const float clearance = static_cast<float>(o.clearance_m);
  const float clump = static_cast<float>(o.clump);
  const float shape = static_cast<float>(o.clump_shape);
  const float noise = static_cast<float>(o.noise_m);
  const float mix = static_cast<float>(o.root_mix);
  constexpr float kEps2 = 0.0005f * 0.0005f;
  ParallelFor(
      0, n,
      [&](int64_t g) {
        const Layer& l = layers[layer[g]];
        const size_t k = std::min<size_t>(o.parents, l.roots.size());
        std::vector<uint32_t> nn;
        std::vector<float> d2;
        const auto guide = guides.Strand(g);
        const Eigen::Vector3f& rg = guide[0];
        l.tree->Nearest(rg, static_cast<int>(k), &nn, &d2);
        // The parent's parallel-transported frame (for the noise offset).
        const size_t m = guide.size();
        std::vector<Eigen::Vector3f> n1(m), n2(m);
        {
          Eigen::Vector3f u;
          for (size_t i = 0; i < m; ++i) {
            const Eigen::Vector3f t =
                (guide[std::min(i + 1, m - 1)] - guide[i == 0 ? 0 : i - 1]).normalized();
            if (i == 0) u = AnyPerpendicular(t);
            u = (u - u.dot(t) * t);
            u = u.norm() > 1e-6f ? Eigen::Vector3f(u.normalized()) : AnyPerpendicular(t);
            n1[i] = u;
            n2[i] = t.cross(u);
          }
        }
        std::vector<uint32_t> pn;
        std::vector<float> pd2;
        std::vector<float> w(o.parents);
        for (int64_t j = 0; j < per; ++j) {
          Rng rng(seed, {5, static_cast<uint64_t>(g), static_cast<uint64_t>(j)});
          // 1. Root between the guide's root and its neighbours'.
          Eigen::Vector3f root = rg;
          float target_sd = root_sd[g];
          if (k > 1) {
            // A uniform point of the triangle (g, a, b) for two of the other
            // nearest guides, scaled toward g by root_mix: the triangle fans
            // around g cover the scalp between it and its neighbours.
            const uint64_t others = k - 1;
            const uint64_t ia = 1 + rng.UniformInt(others);
            uint64_t ib = ia;
            if (others > 1) ib = 1 + (ia - 1 + 1 + rng.UniformInt(others - 1)) % others;
            const float r1 = std::sqrt(static_cast<float>(rng.Uniform()));
            const float r2 = static_cast<float>(rng.Uniform());
            const float wa = mix * r1 * (1 - r2), wb = mix * r1 * r2;
            const int64_t ga = l.guides[nn[ia]], gb = l.guides[nn[ib]];
            root = rg + wa * (guides.Strand(ga)[0] - rg) + wb * (guides.Strand(gb)[0] - rg);
            target_sd = root_sd[g] + wa * (root_sd[ga] - root_sd[g]) + wb * (root_sd[gb] - root_sd[g]);
          }
          root = ToDistance(head, root, std::max(target_sd, clearance));
          const float na = noise * static_cast<float>(rng.Uniform(-1, 1));
          const float nb = noise * static_cast<float>(rng.Uniform(-1, 1));
          // 2. Interpolation weights over the nearest guide roots.
          l.tree->Nearest(root, static_cast<int>(k), &pn, &pd2);
          const size_t kp = pn.size();
          float wsum = 0;
          for (size_t q = 0; q < kp; ++q) {
            w[q] = 1.0f / (pd2[q] + kEps2);
            wsum += w[q];
          }
          Eigen::Vector3f* dst = out.points.data() + out.offsets[g * per + j];
          for (size_t i = 0; i < m; ++i) {
            const float t = arc[g].length() > 0 ? arc[g].ArcAt(i) / arc[g].length() : 0.0f;
            Eigen::Vector3f p = root;
            for (size_t q = 0; q < kp; ++q) {
              const int64_t h = l.guides[pn[q]];
              p += (w[q] / wsum) * (arc[h].At(t) - guides.Strand(h)[0]);
            }
            // 3. Clumping toward the parent; 4. per-child noise.
            if (clump > 0) p += clump * std::pow(t, shape) * (guide[i] - p);
            p += t * (na * n1[i] + nb * n2[i]);
            // 5. Out of the head.
            dst[i] = PushOutFully(head, p, clearance);
          }
        }
      },
      8);
  return out;
}

}  // namespace hairlab
