// A k-d tree over a fixed set of 3D points (nanoflann), built once: nearest
// and radius queries for ICP's correspondences and 3D connection's search
// for strand ends.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace hairlab {

class CloudKdTree {
 public:
  // `points` must outlive the tree and stay unchanged.
  explicit CloudKdTree(const std::vector<Eigen::Vector3f>* points);
  ~CloudKdTree();
  CloudKdTree(const CloudKdTree&) = delete;
  CloudKdTree& operator=(const CloudKdTree&) = delete;
  // Nearest point index (-1 when empty) and its squared distance.
  int Nearest(const Eigen::Vector3f& query, float* dist_sq) const;
  // All points within `radius`, indices only.
  void Radius(const Eigen::Vector3f& query, float radius, std::vector<int>* out) const;

 private:
  struct Impl;
  Impl* impl_;
};

}  // namespace hairlab
