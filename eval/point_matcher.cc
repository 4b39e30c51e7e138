#include "eval/point_matcher.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/error.h"
#include "core/math.h"
#include "core/parallel.h"
#include "eval/point_index.h"

namespace hairlab {
namespace {

// The tests one query runs, squared radii and cosines precomputed.
struct Tests {
  std::array<float, kNumThresholds> r2;
  std::array<float, kNumThresholds> cos_undirected;  // -2: distance-only
  std::array<float, kNumThresholds> cos_directed;
  float coverage_r2;
  int consistency;  // threshold index
};

Tests MakeTests(const SampleMatcherOptions& options) {
  Tests t;
  for (int k = 0; k < kNumThresholds; ++k) {
    const double d = kMatchThresholds[k].distance_mm * 1e-3;
    const double a = kMatchThresholds[k].angle_deg;
    t.r2[k] = static_cast<float>(d * d);
    // Angle below a: |cos| > cos(a) undirected, cos > cos(a) directed. At
    // 90 degrees exactly, cos is 0 (not 6e-17), and undirected is distance-only.
    const double c = a == 90.0 ? 0.0 : std::cos(Radians(a));
    t.cos_undirected[k] = a >= 90.0 ? -2.0f : static_cast<float>(c);
    t.cos_directed[k] = static_cast<float>(c);
  }
  t.coverage_r2 = static_cast<float>(options.coverage_distance_m * options.coverage_distance_m);
  t.consistency = options.consistency_threshold;
  return t;
}

constexpr uint16_t kAllTests = (1u << (2 * kNumThresholds + 1)) - 1;

// Four floats and four lanes of a comparison (GCC/Clang vector extensions:
// plain IEEE arithmetic lane by lane, so every lane computes exactly what the
// scalar expression would, on any instruction set).
typedef float F4 __attribute__((vector_size(16)));
typedef int32_t I4 __attribute__((vector_size(16)));
constexpr int kLeaf = 16;  // the leaf size of both indices
constexpr int kChunks = kLeaf / 4;
constexpr int kMaxBatch = 2 * kLeaf;  // queries searched together, at most
constexpr float kInf = std::numeric_limits<float>::infinity();

F4 Load4(const float* p) {
  F4 v;
  std::memcpy(&v, p, sizeof(v));
  return v;
}
F4 Splat(float v) { return F4{v, v, v, v}; }
F4 Max4(F4 a, F4 b) { return a > b ? a : b; }
F4 Min4(F4 a, F4 b) { return a < b ? a : b; }
// Bit j set when lane j of `m` is (all ones).
int Mask(I4 m) {
#if defined(__SSE2__)
  return _mm_movemask_ps(reinterpret_cast<__m128>(m));
#else
  return (m[0] & 1) | (m[1] & 2) | (m[2] & 4) | (m[3] & 8);
#endif
}
bool Any(I4 m) { return Mask(m) != 0; }
float HorizontalMin(F4 v) { return std::min(std::min(v[0], v[1]), std::min(v[2], v[3])); }

}  // namespace

// The points and tangents copied into the index's order, coordinates apart
// (structure of arrays), padded by a leaf so a leaf's four-lane chunks never
// read past the end: a leaf is scanned a chunk at a time. Strand ids stay
// with the caller (only the consistency test reads them, by input index).
struct StrandSampleIndex::Impl {
  PointIndex tree;
  std::vector<float> x, y, z, tx, ty, tz;
  std::vector<float> tangent_box;  // per leaf: the tangents' lo x y z, hi x y z
  const std::vector<int32_t>& strand;  // by input index

  Impl(const std::vector<Eigen::Vector3f>& p, const std::vector<Eigen::Vector3f>& t,
       const std::vector<int32_t>& s)
      : tree(p, kLeaf), strand(s) {
    HAIRLAB_CHECK(t.size() == p.size() && s.size() == p.size(), "StrandSampleIndex: ", p.size(),
                  " points, ", t.size(), " tangents, ", s.size(), " strand ids");
  }

  // The three coordinates of `v` (input order) in slot order.
  void Copy(const std::vector<Eigen::Vector3f>& v, std::vector<float>* a, std::vector<float>* b,
            std::vector<float>* c) const {
    const size_t n = v.size();
    for (auto* w : {a, b, c}) w->resize(n + kLeaf);
    ParallelForRange(0, static_cast<int64_t>(n), 1 << 15, [&](int64_t begin, int64_t end) {
      for (int64_t slot = begin; slot < end; ++slot) {
        const Eigen::Vector3f& e = v[tree.index(static_cast<uint32_t>(slot))];
        (*a)[slot] = e.x();
        (*b)[slot] = e.y();
        (*c)[slot] = e.z();
      }
    });
    for (auto* w : {a, b, c}) std::fill(w->begin() + n, w->end(), 0.0f);
  }

  void TangentBoxes() {
    tangent_box.resize(6 * tree.num_leaves());
    ParallelForRange(0, tree.num_leaves(), 4096, [&](int64_t begin, int64_t end) {
      for (int64_t l = begin; l < end; ++l) {
        float* box = &tangent_box[6 * l];
        const std::vector<float>* t[3] = {&tx, &ty, &tz};
        for (int k = 0; k < 3; ++k) {
          box[k] = kInf;
          box[3 + k] = -kInf;
          for (uint32_t s = tree.leaf_begin(l); s < tree.leaf_end(l); ++s) {
            box[k] = std::min(box[k], (*t[k])[s]);
            box[3 + k] = std::max(box[3 + k], (*t[k])[s]);
          }
        }
      }
    });
  }
};

StrandSampleIndex::StrandSampleIndex(const std::vector<Eigen::Vector3f>& points,
                                     const std::vector<Eigen::Vector3f>& tangents,
                                     const std::vector<int32_t>& strand)
    : impl_(std::make_unique<Impl>(points, tangents, strand)) {
  impl_->Copy(points, &impl_->x, &impl_->y, &impl_->z);
  impl_->Copy(tangents, &impl_->tx, &impl_->ty, &impl_->tz);
  impl_->TangentBoxes();
}

StrandSampleIndex::StrandSampleIndex(std::vector<Eigen::Vector3f>&& points,
                                     std::vector<Eigen::Vector3f>&& tangents,
                                     const std::vector<int32_t>& strand)
    : impl_(std::make_unique<Impl>(points, tangents, strand)) {
  // Each input released once copied: the peak holds one of them twice, not both.
  impl_->Copy(points, &impl_->x, &impl_->y, &impl_->z);
  std::vector<Eigen::Vector3f>().swap(points);
  impl_->Copy(tangents, &impl_->tx, &impl_->ty, &impl_->tz);
  std::vector<Eigen::Vector3f>().swap(tangents);
  impl_->TangentBoxes();
}

StrandSampleIndex::~StrandSampleIndex() = default;

namespace {

// The queries of one leaf of the query index, searched together: one
// traversal of the target index serves all of them (consecutive Morton
// points are close, so they need mostly the same target leaves). Each query
// keeps its search radius (squared): max(the largest radius a test it has
// not passed needs, its nearest distance so far); the batch's radius is the
// largest of them. A target leaf is first checked against the queries' radii
// four queries at a time (its box), then scanned against each query within
// reach four targets at a time; the tests run only on a chunk that holds a
// target within the radius a test still needs.
class QueryBatch {
 public:
  QueryBatch(const Tests& tests, const StrandSampleIndex::Impl& target, bool collect_strands,
             bool collect_nearest_index)
      : tests_(tests),
        target_(target),
        collect_(collect_strands),
        collect_index_(collect_nearest_index) {}

  void Reset(const StrandSampleIndex::Impl& queries, uint32_t begin, uint32_t end) {
    n_ = static_cast<int>(end - begin);
    chunks_ = (n_ + 3) / 4;
    for (int i = 0; i < 4 * chunks_; ++i) {
      const uint32_t s = begin + std::min(i, n_ - 1);  // lanes past the leaf: never within reach
      qx_[i] = queries.x[s];
      qy_[i] = queries.y[s];
      qz_[i] = queries.z[s];
      qtx_[i] = queries.tx[s];
      qty_[i] = queries.ty[s];
      qtz_[i] = queries.tz[s];
      flags_[i] = 0;
      best_[i] = kInf;
      best_index_[i] = 0;
      best_slot_[i] = 0;
      match_d2_[i] = kInf;
      match_strand_[i] = -1;
      UpdateNeeded(i);
    }
    for (int i = n_; i < 4 * chunks_; ++i) radius_[i] = -1.0f;
    UpdateRadius();
  }

  float Radius2() const { return radius2_; }

  void Leaf(const PointIndex&, int64_t leaf, uint32_t begin, uint32_t end, const float* lo,
            const float* hi) {
    // The queries within reach of the leaf's box (the box-to-point distance
    // never exceeds the float distance of a point inside, see point_index.h).
    const F4 lx = Splat(lo[0]), ly = Splat(lo[1]), lz = Splat(lo[2]);
    const F4 hx = Splat(hi[0]), hy = Splat(hi[1]), hz = Splat(hi[2]);
    const F4 zero = Splat(0.0f);
    uint32_t reach = 0;
    float box2s[kMaxBatch];
    for (int c = 0; c < chunks_; ++c) {
      const F4 qx = Load4(qx_ + 4 * c), qy = Load4(qy_ + 4 * c), qz = Load4(qz_ + 4 * c);
      const F4 gx = Max4(Max4(lx - qx, qx - hx), zero);
      const F4 gy = Max4(Max4(ly - qy, qy - hy), zero);
      const F4 gz = Max4(Max4(lz - qz, qz - hz), zero);
      F4 box2 = gx * gx;
      box2 += gy * gy;
      box2 += gz * gz;
      std::memcpy(box2s + 4 * c, &box2, sizeof(box2));
      reach |= static_cast<uint32_t>(Mask(box2 <= Load4(radius_ + 4 * c))) << (4 * c);
    }
    if (reach == 0) return;
    const StrandSampleIndex::Impl& T = target_;
    const int m = static_cast<int>(end - begin);
    const int chunks = (m + 3) / 4;
    F4 px[kChunks], py[kChunks], pz[kChunks];
    for (int c = 0; c < chunks; ++c) {
      px[c] = Load4(&T.x[begin + 4 * c]);
      py[c] = Load4(&T.y[begin + 4 * c]);
      pz[c] = Load4(&T.z[begin + 4 * c]);
    }
    const I4 lane = {0, 1, 2, 3};
    for (; reach != 0; reach &= reach - 1) {
      const int i = std::countr_zero(reach);
      // Beyond the nearest, only the tests this leaf's tangents can pass.
      float need = needed_[i];
      if (need > best_[i]) {
        need = LeafNeed(i, &T.tangent_box[6 * leaf]);
        if (box2s[i] > std::max(need, best_[i])) continue;
      }
      const F4 qx = Splat(qx_[i]), qy = Splat(qy_[i]), qz = Splat(qz_[i]);
      const F4 radius = Splat(radius_[i]);
      F4 d2[kChunks];
      I4 within[kChunks];
      int any = 0;
      F4 nearest = Splat(kInf);
      for (int c = 0; c < chunks; ++c) {
        // The squared distance as the scalar code forms it: (dx² + dy²) + dz².
        const F4 dx = px[c] - qx, dy = py[c] - qy, dz = pz[c] - qz;
        d2[c] = dx * dx;
        d2[c] += dy * dy;
        d2[c] += dz * dz;
        within[c] = (lane < (m - 4 * c)) & (d2[c] <= radius);
        any |= Mask(within[c]);
        nearest = Min4(nearest, within[c] ? d2[c] : Splat(kInf));
      }
      if (any == 0) continue;
      bool update = false;
      // The nearest: ties go to the lower target index, so the answer does
      // not depend on the order the index visits its points in.
      const float mn = HorizontalMin(nearest);
      if (mn < best_[i]) {
        best_[i] = mn;
        best_index_[i] = std::numeric_limits<uint32_t>::max();
        update = true;
      }
      if (collect_index_ && mn == best_[i]) {
        for (int c = 0; c < chunks; ++c)
          for (int j = 0; j < 4; ++j) {
            const uint32_t slot = begin + 4 * c + j;
            if (within[c][j] && d2[c][j] == mn && T.tree.index(slot) < best_index_[i]) {
              best_index_[i] = T.tree.index(slot);
              best_slot_[i] = slot;
            }
          }
      }
      const F4 needed = Splat(need);
      for (int c = 0; c < chunks; ++c) {
        const I4 tested = within[c] & (d2[c] <= needed);
        if (Any(tested)) update = Tests4(i, begin + 4 * c, d2[c], tested) || update;
      }
      if (update) UpdateNeeded(i);
    }
    UpdateRadius();
  }

  uint16_t flags(int i) const { return flags_[i]; }
  float nearest(int i) const { return std::sqrt(best_[i]); }
  uint32_t nearest_index(int i) const { return best_index_[i]; }
  uint32_t nearest_slot(int i) const { return best_slot_[i]; }
  int32_t match_strand(int i) const { return match_strand_[i]; }

 private:
  // The squared radius within which a target of a leaf whose tangents lie
  // in `box` (lo x y z, hi x y z) could still change query i's answers: the
  // tests not passed yet that some tangent in the box could pass (a bound
  // of the dot product over the box, with a margin far above the float
  // rounding of either), the coverage test, the consistency match.
  float LeafNeed(int i, const float* box) const {
    const float q[3] = {qtx_[i], qty_[i], qtz_[i]};
    float ub = 0, lb = 0;
    for (int k = 0; k < 3; ++k) {
      const float a = q[k] * box[k], b = q[k] * box[3 + k];
      ub += std::max(a, b);
      lb += std::min(a, b);
    }
    constexpr float kMargin = 1e-5f;
    const float max_abs = std::max(ub, -lb) + kMargin, max_dot = ub + kMargin;
    const uint16_t f = flags_[i];
    float need = f & kCoverageBit ? 0.0f : tests_.coverage_r2;
    for (int k = 0; k < kNumThresholds; ++k) {
      if ((!(f >> k & 1) && max_abs > tests_.cos_undirected[k]) ||
          (!(f >> (kNumThresholds + k) & 1) && max_dot > tests_.cos_directed[k]))
        need = std::max(need, tests_.r2[k]);
    }
    if (collect_ && max_abs > tests_.cos_undirected[tests_.consistency])
      need = std::max(need, std::min(tests_.r2[tests_.consistency], match_d2_[i]));
    return std::min(need, needed_[i]);
  }

  // The tests of query i on the four targets from `slot`, `tested` the lanes
  // within the radius a test still needs. True when a flag or the
  // consistency match changed.
  bool Tests4(int i, uint32_t slot, F4 d2, I4 tested) {
    const StrandSampleIndex::Impl& T = target_;
    const F4 dot = Load4(&T.tx[slot]) * Splat(qtx_[i]) + Load4(&T.ty[slot]) * Splat(qty_[i]) +
                   Load4(&T.tz[slot]) * Splat(qtz_[i]);
    const F4 adot = dot < 0.0f ? -dot : dot;
    uint16_t f = flags_[i];
    for (int k = 0; k < kNumThresholds; ++k) {
      const I4 near = tested & (d2 <= Splat(tests_.r2[k]));
      if (Any(near & (adot > Splat(tests_.cos_undirected[k])))) f |= 1u << k;
      if (Any(near & (dot > Splat(tests_.cos_directed[k])))) f |= 1u << (kNumThresholds + k);
    }
    if (Any(tested & (d2 <= Splat(tests_.coverage_r2)))) f |= kCoverageBit;
    bool update = f != flags_[i];
    flags_[i] = f;
    if (!collect_) return update;
    // The nearest target passing the consistency test; ties go to the lower
    // strand index, so the answer does not depend on the tree order.
    const int c = tests_.consistency;
    const int passes =
        Mask(tested & (d2 <= Splat(tests_.r2[c])) & (adot > Splat(tests_.cos_undirected[c])));
    for (int j = 0; j < 4; ++j) {
      if (!(passes >> j & 1)) continue;
      const int32_t s = T.strand[T.tree.index(slot + j)];
      if (d2[j] < match_d2_[i] || (d2[j] == match_d2_[i] && s < match_strand_[i])) {
        match_d2_[i] = d2[j];
        match_strand_[i] = s;
        update = true;
      }
    }
    return update;
  }

  void UpdateNeeded(int i) {
    const uint16_t flags = flags_[i];
    float need = 0;
    for (int k = 0; k < kNumThresholds; ++k) {
      const uint16_t both = (1u << k) | (1u << (kNumThresholds + k));
      if ((flags & both) != both) need = std::max(need, tests_.r2[k]);
    }
    if (!(flags & kCoverageBit)) need = std::max(need, tests_.coverage_r2);
    if (collect_) need = std::max(need, std::min(tests_.r2[tests_.consistency], match_d2_[i]));
    // The index visits d2 <= Radius2(): a target exactly at a radius counts.
    needed_[i] = flags == kAllTests && !collect_ ? -1.0f : need;
    radius_[i] = std::max(needed_[i], best_[i]);
  }

  void UpdateRadius() {
    F4 r = Load4(radius_);
    for (int c = 1; c < chunks_; ++c) r = Max4(r, Load4(radius_ + 4 * c));
    radius2_ = std::max(std::max(r[0], r[1]), std::max(r[2], r[3]));
  }

  const Tests& tests_;
  const StrandSampleIndex::Impl& target_;
  bool collect_, collect_index_;
  int n_ = 0, chunks_ = 0;  // queries, and their four-lane chunks
  float qx_[kMaxBatch], qy_[kMaxBatch], qz_[kMaxBatch], qtx_[kMaxBatch], qty_[kMaxBatch], qtz_[kMaxBatch];
  uint16_t flags_[kMaxBatch];
  float best_[kMaxBatch];  // nearest squared distance so far
  uint32_t best_index_[kMaxBatch];  // the nearest's input index (collect_nearest_index)
  uint32_t best_slot_[kMaxBatch];   // and its slot in the target index
  float match_d2_[kMaxBatch];  // the consistency match's squared distance
  int32_t match_strand_[kMaxBatch];
  float needed_[kMaxBatch];  // the largest squared radius a test not yet passed needs; -1: none
  float radius_[kMaxBatch];  // max(needed_, best_); -1 past the leaf's queries
  float radius2_ = -1.0f;
};

}  // namespace

const PointIndex& StrandSampleIndex::points_index() const { return impl_->tree; }

SampleMatches MatchStrandSamples(const StrandSamples& query, const StrandSampleIndex& target,
                                 const SampleMatcherOptions& options, bool collect_strands) {
  const StrandSampleIndex query_index(query.points, query.tangents, query.strand);
  return MatchStrandSamples(query, query_index, target, options, collect_strands);
}

SampleMatches MatchStrandSamples(const StrandSamples& query, const StrandSampleIndex& query_index,
                                 const StrandSampleIndex& target,
                                 const SampleMatcherOptions& options, bool collect_strands) {
  const StrandSampleIndex::Impl& index = target.impl();
  const StrandSampleIndex::Impl& qindex = query_index.impl();
  const PointIndex& queries = qindex.tree;
  HAIRLAB_CHECK(queries.size() == query.NumPoints(), "MatchStrandSamples: the query index has ",
                queries.size(), " points, the query ", query.NumPoints());
  const Tests tests = MakeTests(options);
  SampleMatches out;
  const int64_t n = query.NumPoints();
  out.flags.assign(n, 0);
  out.nearest_m.assign(n, std::numeric_limits<float>::infinity());
  if (options.collect_nearest_index) {
    out.nearest_index.assign(n, 0);
    out.nearest_tangent.assign(n, Eigen::Vector3f::Zero());
  }
  if (collect_strands) out.best_strand_share.assign(query.NumStrands(), 0.0f);
  if (index.tree.size() == 0 || n == 0) return out;
  std::vector<int32_t> match(collect_strands ? n : 0, -1);
  // A batch is one query leaf, or two consecutive ones when the target is
  // the sparser set (truth against a prediction): its searches are driven
  // by the nearest distance, and one traversal for two leaves costs less
  // than the wider batch radius. Against a denser target the tests' radii
  // drive them, and a wider batch reaches many more target leaves.
  const int64_t per_batch = index.tree.size() < queries.size() ? 2 : 1;
  const int64_t num_batches = (queries.num_leaves() + per_batch - 1) / per_batch;
  ParallelForRange(0, num_batches, 16 / per_batch, [&](int64_t b_begin, int64_t b_end) {
    QueryBatch batch(tests, index, collect_strands, options.collect_nearest_index);
    for (int64_t b = b_begin; b < b_end; ++b) {
      // Consecutive leaves: a run of slots, within the union of their boxes.
      const int64_t l0 = b * per_batch, l1 = std::min(l0 + per_batch, queries.num_leaves());
      float lo[3], hi[3];
      for (int k = 0; k < 3; ++k) {
        lo[k] = queries.leaf_lo(l0)[k];
        hi[k] = queries.leaf_hi(l0)[k];
        for (int64_t l = l0 + 1; l < l1; ++l) {
          lo[k] = std::min(lo[k], queries.leaf_lo(l)[k]);
          hi[k] = std::max(hi[k], queries.leaf_hi(l)[k]);
        }
      }
      const uint32_t begin = queries.leaf_begin(l0), end = queries.leaf_end(l1 - 1);
      batch.Reset(qindex, begin, end);
      index.tree.SearchBox(lo, hi, batch);
      for (uint32_t slot = begin; slot < end; ++slot) {
        const int q = static_cast<int>(slot - begin);
        const uint32_t i = queries.index(slot);
        out.flags[i] = batch.flags(q);
        out.nearest_m[i] = batch.nearest(q);
        if (options.collect_nearest_index && batch.nearest(q) < kInf) {
          const uint32_t t = batch.nearest_slot(q);
          out.nearest_index[i] = batch.nearest_index(q);
          out.nearest_tangent[i] = Eigen::Vector3f(index.tx[t], index.ty[t], index.tz[t]);
        }
        if (collect_strands) match[i] = batch.match_strand(q);
      }
    }
  });
  if (!collect_strands) return out;
  ParallelForRange(0, query.NumStrands(), 64, [&](int64_t s_begin, int64_t s_end) {
    std::vector<int32_t> strand_hits;
    for (int64_t s = s_begin; s < s_end; ++s) {
      strand_hits.clear();
      for (int64_t i = query.offsets[s]; i < query.offsets[s + 1]; ++i)
        if (match[i] >= 0) strand_hits.push_back(match[i]);
      if (strand_hits.empty()) continue;
      std::sort(strand_hits.begin(), strand_hits.end());
      int64_t best = 0;
      for (size_t a = 0; a < strand_hits.size();) {
        size_t b = a;
        while (b < strand_hits.size() && strand_hits[b] == strand_hits[a]) ++b;
        best = std::max<int64_t>(best, b - a);
        a = b;
      }
      out.best_strand_share[s] =
          static_cast<float>(static_cast<double>(best) / (query.offsets[s + 1] - query.offsets[s]));
    }
  });
  return out;
}

}  // namespace hairlab
