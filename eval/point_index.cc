#include "eval/point_index.h"

#include <algorithm>
#include <bit>
#include <cmath>

#include "core/error.h"
#include "core/parallel.h"

namespace hairlab {
namespace {

// Spreads the low 21 bits of v to every third bit.
uint64_t Spread3(uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}

}  // namespace

PointIndex::PointIndex(std::span<const Eigen::Vector3f> points, int leaf_size) {
  HAIRLAB_CHECK(leaf_size >= 1 && leaf_size <= 1024, "PointIndex: leaf size must be in [1, 1024], got ",
                leaf_size);
  const int64_t n = static_cast<int64_t>(points.size());
  HAIRLAB_CHECK(n < (int64_t{1} << 32), "PointIndex: ", n, " points, at most 2^32 - 1 supported");
  if (n == 0) return;
  // A Morton code of 10 bits per axis (cells of a thousandth of the extent:
  // the leaves split finer cells by index) per point, the points ordered by
  // (code, index): a counting sort by the code's top bits (stable, chunks in
  // index order), then each bucket sorted alone. The order is fixed, and the
  // memory is three 32-bit arrays (a sort of 64-bit keys needed six).
  constexpr int axis_bits = 10;
  constexpr int top_bits = 16;
  constexpr int low_bits = 3 * axis_bits - top_bits;
  Eigen::Vector3f lo = points[0], hi = points[0];
  for (const Eigen::Vector3f& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const float cells = static_cast<float>((uint64_t{1} << axis_bits) - 1);
  Eigen::Vector3f scale;
  for (int k = 0; k < 3; ++k) scale[k] = hi[k] > lo[k] ? cells / (hi[k] - lo[k]) : 0.0f;
  std::vector<uint32_t> codes(n);
  // At most 16 chunks of at least 64k points: the per-chunk counts stay
  // small (4 MB), and the chunks depend on n only, not on the thread count.
  const int64_t kChunk = std::max<int64_t>(int64_t{1} << 16, (n + 15) / 16);
  const int64_t num_chunks = (n + kChunk - 1) / kChunk;
  constexpr size_t kBuckets = size_t{1} << top_bits;
  // Per chunk, its count of each bucket, then (in place) where its first
  // point of each bucket goes.
  std::vector<uint32_t> counts(static_cast<size_t>(num_chunks) * kBuckets, 0);
  ParallelForRange(0, num_chunks, 1, [&](int64_t cb, int64_t ce) {
    for (int64_t c = cb; c < ce; ++c) {
      uint32_t* count = &counts[static_cast<size_t>(c) * kBuckets];
      for (int64_t i = c * kChunk; i < std::min(n, (c + 1) * kChunk); ++i) {
        uint32_t code = 0;
        for (int k = 0; k < 3; ++k) {
          const float v = std::clamp((points[i][k] - lo[k]) * scale[k], 0.0f, cells);
          code |= static_cast<uint32_t>(Spread3(static_cast<uint64_t>(v)) << k);
        }
        codes[i] = code;
        ++count[code >> low_bits];
      }
    }
  });
  std::vector<uint32_t> bucket_begin(kBuckets + 1, 0);
  {
    uint32_t at = 0;
    for (size_t b = 0; b < kBuckets; ++b) {
      bucket_begin[b] = at;
      for (int64_t c = 0; c < num_chunks; ++c) {
        uint32_t& count = counts[static_cast<size_t>(c) * kBuckets + b];
        const uint32_t m = count;
        count = at;
        at += m;
      }
    }
    bucket_begin[kBuckets] = at;
  }
  index_.resize(n);
  ParallelForRange(0, num_chunks, 1, [&](int64_t cb, int64_t ce) {
    for (int64_t c = cb; c < ce; ++c) {
      uint32_t* next = &counts[static_cast<size_t>(c) * kBuckets];
      for (int64_t i = c * kChunk; i < std::min(n, (c + 1) * kChunk); ++i)
        index_[next[codes[i] >> low_bits]++] = static_cast<uint32_t>(i);
    }
  });
  std::vector<uint32_t>().swap(counts);
  // Each bucket holds its points in index order; sorted by (code, index).
  ParallelForRange(0, static_cast<int64_t>(kBuckets), 256, [&](int64_t bb, int64_t be) {
    std::vector<uint64_t> keys;
    for (int64_t b = bb; b < be; ++b) {
      const uint32_t first = bucket_begin[b], last = bucket_begin[b + 1];
      if (last - first < 2) continue;
      keys.clear();
      for (uint32_t k = first; k < last; ++k)
        keys.push_back(uint64_t{codes[index_[k]]} << 32 | index_[k]);
      std::sort(keys.begin(), keys.end());
      for (uint32_t k = first; k < last; ++k) index_[k] = static_cast<uint32_t>(keys[k - first]);
    }
  });
  // The codes in the sorted order, for the splits below.
  {
    std::vector<uint32_t> sorted(n);
    ParallelForRange(0, n, 1 << 16, [&](int64_t b, int64_t e) {
      for (int64_t i = b; i < e; ++i) sorted[i] = codes[index_[i]];
    });
    codes.swap(sorted);
  }
  // The nodes, in pre-order (sequential: a binary search per node, no data
  // moved), then the leaf boxes in parallel and the inner boxes bottom-up.
  struct Range {
    uint32_t begin, end, parent;
    bool second;  // the parent's second child (the first follows the parent)
  };
  std::vector<Range> todo = {{0, static_cast<uint32_t>(n), 0, false}};
  nodes_.reserve(static_cast<size_t>(4 * n / leaf_size + 1));
  leaves_.reserve(static_cast<size_t>(2 * n / leaf_size + 1));
  std::vector<uint32_t>& leaves = leaves_;
  while (!todo.empty()) {
    const Range r = todo.back();
    todo.pop_back();
    const uint32_t id = static_cast<uint32_t>(nodes_.size());
    if (r.second) nodes_[r.parent].second = id;
    nodes_.push_back(Node{{0, 0, 0}, {0, 0, 0}, r.begin, r.end, 0, 0});
    if (r.end - r.begin <= static_cast<uint32_t>(leaf_size)) {
      nodes_.back().leaf = static_cast<uint32_t>(leaves.size());
      leaves.push_back(id);
      continue;
    }
    // Split at the highest bit where the run's first and last codes differ:
    // the codes are sorted, so the run is those without it, then those with
    // it. A run within one Morton cell is halved (its points in index order).
    uint32_t split = r.begin + (r.end - r.begin) / 2;
    if (const uint32_t diff = codes[r.begin] ^ codes[r.end - 1]; diff != 0) {
      const uint32_t bit = uint32_t{1} << (31 - std::countl_zero(diff));
      split = static_cast<uint32_t>(
          std::partition_point(codes.begin() + r.begin, codes.begin() + r.end,
                               [&](uint32_t c) { return (c & bit) == 0; }) -
          codes.begin());
    }
    // Pre-order: the first child is handled next (pushed last).
    todo.push_back({split, r.end, id, true});
    todo.push_back({r.begin, split, id, false});
  }
  constexpr float kInf = std::numeric_limits<float>::infinity();
  ParallelForRange(0, static_cast<int64_t>(leaves.size()), 4096, [&](int64_t b, int64_t e) {
    for (int64_t l = b; l < e; ++l) {
      Node& nd = nodes_[leaves[l]];
      for (int k = 0; k < 3; ++k) {
        nd.lo[k] = kInf;
        nd.hi[k] = -kInf;
      }
      for (uint32_t i = nd.begin; i < nd.end; ++i) {
        const Eigen::Vector3f& p = points[index_[i]];
        for (int k = 0; k < 3; ++k) {
          nd.lo[k] = std::min(nd.lo[k], p[k]);
          nd.hi[k] = std::max(nd.hi[k], p[k]);
        }
      }
    }
  });
  // Children follow their parent in pre-order: reverse order sees them first.
  for (size_t i = nodes_.size(); i-- > 0;) {
    Node& nd = nodes_[i];
    if (nd.second == 0) continue;
    const Node& a = nodes_[i + 1];
    const Node& c = nodes_[nd.second];
    for (int k = 0; k < 3; ++k) {
      nd.lo[k] = std::min(a.lo[k], c.lo[k]);
      nd.hi[k] = std::max(a.hi[k], c.hi[k]);
    }
  }
}

}  // namespace hairlab
