// A k-d tree over a fixed set of 3D points (nanoflann), built once: nearest,
// k-nearest and radius queries. It serves ICP's correspondences and the 3D
// connection's search for strand ends (recon), and the child strands' search
// for their guides (sim).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace hairlab {

class CloudKdTree {
 public:
  // `points` must outlive the tree and stay unchanged. `leaf_size` is the
  // most points a leaf holds (nanoflann's leaf_max_size): it trades build
  // against query time and never changes a query's answer.
  explicit CloudKdTree(const std::vector<Eigen::Vector3f>* points, int leaf_size = 12);
  ~CloudKdTree();
  CloudKdTree(const CloudKdTree&) = delete;
  CloudKdTree& operator=(const CloudKdTree&) = delete;
  // Nearest point index (-1 when empty) and its squared distance.
  int Nearest(const Eigen::Vector3f& query, float* dist_sq) const;
  // The nearest point closer than sqrt(max_dist_sq) (squared distance strictly
  // below it), or -1 when there is none. When it finds one it is the point
  // Nearest() returns (the same one of equally near points): the bound only
  // prunes branches that hold no point as near, so a query far from every
  // point (ICP's gated correspondences) stops early.
  int NearestWithin(const Eigen::Vector3f& query, float max_dist_sq, float* dist_sq) const;
  // The min(k, size) nearest points, nearest first: indices and squared
  // distances (both resized to the count found).
  void Nearest(const Eigen::Vector3f& query, int k, std::vector<uint32_t>* indices,
               std::vector<float>* dist_sq) const;
  // All points within `radius`, indices only.
  void Radius(const Eigen::Vector3f& query, float radius, std::vector<int>* out) const;

 private:
  struct Impl;
  Impl* impl_;
};

}  // namespace hairlab
