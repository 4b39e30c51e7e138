// A bounding-volume hierarchy over a fixed set of 3D points for the exact
// neighbour queries of the strand metrics (eval/point_matcher.h).
//
// The points are sorted along a Morton (Z-order) curve; a node holds a run of
// that order and splits it where the highest differing Morton bit changes
// (an octree cell cut in two, so the children are spatially apart), down to
// runs of at most `leaf_size` points (a run inside one cell is halved);
// every node holds the tight box of its
// points. The sort (by code, ties in index order: a counting sort of the
// codes' top bits, then each bucket alone) and the leaf boxes are parallel,
// and the result does not depend on the thread count; the 9M samples of the
// default scene's truth are indexed in about half the CPU time of a
// sequential KD-tree build (bench_eval_matching).
//
// SearchBox serves the queries of one box together (a leaf of the query
// set's own index): it visits the nodes nearest first and hands every leaf
// within the batch's current radius to it; the batch may shrink the radius
// as it learns (nearest-neighbour bounds, tests that passed). A node is
// skipped only when its float box-to-box distance, squared as
// (gx*gx + gy*gy) + gz*gz, exceeds the radius: rounding is monotone, so that
// distance never exceeds the float distance of any two points inside the
// boxes computed the same way, and no point within the radius is skipped.
#pragma once

#include <algorithm>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include <Eigen/Core>

namespace hairlab {

class PointIndex {
 public:
  // Keeps no reference to `points` (it stores only their order and the
  // boxes); index(slot) maps the order back to them.
  explicit PointIndex(std::span<const Eigen::Vector3f> points, int leaf_size = 8);

  int64_t size() const { return static_cast<int64_t>(index_.size()); }

  // The leaves, in Morton order: each a run of the sorted points, with its
  // box. Sorted point `slot` is input point index(slot).
  int64_t num_leaves() const { return static_cast<int64_t>(leaves_.size()); }
  uint32_t leaf_begin(int64_t l) const { return nodes_[leaves_[l]].begin; }
  uint32_t leaf_end(int64_t l) const { return nodes_[leaves_[l]].end; }
  const float* leaf_lo(int64_t l) const { return nodes_[leaves_[l]].lo; }
  const float* leaf_hi(int64_t l) const { return nodes_[leaves_[l]].hi; }
  uint32_t index(uint32_t slot) const { return index_[slot]; }

  // Many queries at once: the queries of one box [lo, hi] (a leaf of
  // another index). Visits, nearest box first, every leaf whose box lies
  // within sqrt(batch.Radius2()) of [lo, hi] and calls
  // batch.Leaf(*this, leaf, begin, end, leaf_lo, leaf_hi) on its sorted
  // points (`leaf`: its number, as num_leaves() counts them).
  // Batch::Radius2() is the largest squared radius any of its queries still
  // needs; a leaf it skips holds no point within that radius of any point
  // of the box (see above).
  template <class Batch>
  void SearchBox(const float lo[3], const float hi[3], Batch& batch) const;

 private:
  // Pre-order: an inner node's first child follows it, `second` is the other.
  struct Node {
    float lo[3], hi[3];
    uint32_t begin, end;  // run of the sorted points
    uint32_t second;      // 0: a leaf
    uint32_t leaf;        // a leaf's number
  };
  std::vector<uint32_t> index_;   // input index of each sorted point
  std::vector<Node> nodes_;       // 0 = root
  std::vector<uint32_t> leaves_;  // node of each leaf, in Morton order

  float BoxBoxDistance2(uint32_t node, const float lo[3], const float hi[3]) const {
    const Node& b = nodes_[node];
    float d2 = 0;
    for (int k = 0; k < 3; ++k) {
      const float g = std::max(std::max(b.lo[k] - hi[k], lo[k] - b.hi[k]), 0.0f);
      d2 += g * g;
    }
    return d2;
  }

};

template <class Batch>
void PointIndex::SearchBox(const float lo[3], const float hi[3], Batch& batch) const {
  if (index_.empty()) return;
  struct Pending {
    uint32_t node;
    float d2;
  };
  Pending stack[130];
  int top = 0;
  uint32_t node = 0;
  float node_d2 = BoxBoxDistance2(0, lo, hi);
  for (;;) {
    if (node_d2 <= batch.Radius2()) {
      const Node& nd = nodes_[node];
      if (nd.second != 0) {
        const uint32_t a = node + 1, b = nd.second;
        const float da = BoxBoxDistance2(a, lo, hi), db = BoxBoxDistance2(b, lo, hi);
        const bool a_first = da <= db;
        stack[top++] = a_first ? Pending{b, db} : Pending{a, da};
        node = a_first ? a : b;
        node_d2 = a_first ? da : db;
        continue;
      }
      batch.Leaf(*this, nd.leaf, nd.begin, nd.end, nd.lo, nd.hi);
    }
    if (top == 0) return;
    --top;
    node = stack[top].node;
    node_d2 = stack[top].d2;
  }
}

}  // namespace hairlab
