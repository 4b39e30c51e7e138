#include "core/kd_tree.h"

#include <algorithm>
#include <memory>

#include <nanoflann.hpp>

namespace hairlab {

namespace {

struct CloudAdaptor {
  const std::vector<Eigen::Vector3f>* pts;
  size_t kdtree_get_point_count() const { return pts->size(); }
  float kdtree_get_pt(size_t i, size_t d) const { return (*pts)[i][d]; }
  template <class B>
  bool kdtree_get_bbox(B&) const { return false; }
};

using KdTree = nanoflann::KDTreeSingleIndexAdaptor<
    nanoflann::L2_Simple_Adaptor<float, CloudAdaptor>, CloudAdaptor, 3, uint32_t>;

}  // namespace

struct CloudKdTree::Impl {
  CloudAdaptor adaptor;
  std::unique_ptr<KdTree> tree;
};

CloudKdTree::CloudKdTree(const std::vector<Eigen::Vector3f>* points, int leaf_size)
    : impl_(new Impl) {
  impl_->adaptor.pts = points;
  impl_->tree = std::make_unique<KdTree>(3, impl_->adaptor,
                                         nanoflann::KDTreeSingleIndexAdaptorParams(leaf_size));
  if (!points->empty()) impl_->tree->buildIndex();
}

CloudKdTree::~CloudKdTree() { delete impl_; }

int CloudKdTree::Nearest(const Eigen::Vector3f& query, float* dist_sq) const {
  if (impl_->adaptor.pts->empty()) return -1;
  uint32_t index = 0;
  float d2 = 0;
  nanoflann::KNNResultSet<float, uint32_t> result(1);
  result.init(&index, &d2);
  impl_->tree->findNeighbors(result, query.data(), nanoflann::SearchParams());
  if (dist_sq) *dist_sq = d2;
  return static_cast<int>(index);
}

int CloudKdTree::NearestWithin(const Eigen::Vector3f& query, float max_dist_sq,
                               float* dist_sq) const {
  if (impl_->adaptor.pts->empty()) return -1;
  uint32_t index = 0;
  float d2 = 0;
  nanoflann::KNNResultSet<float, uint32_t> result(1);
  result.init(&index, &d2);
  d2 = max_dist_sq;  // the result's worst distance: a point must be nearer to be kept
  impl_->tree->findNeighbors(result, query.data(), nanoflann::SearchParams());
  if (result.size() == 0) return -1;
  if (dist_sq) *dist_sq = d2;
  return static_cast<int>(index);
}

void CloudKdTree::Nearest(const Eigen::Vector3f& query, int k, std::vector<uint32_t>* indices,
                          std::vector<float>* dist_sq) const {
  const size_t want = std::min<size_t>(static_cast<size_t>(std::max(k, 0)), impl_->adaptor.pts->size());
  indices->resize(want);
  dist_sq->resize(want);
  if (want == 0) return;
  const size_t found = impl_->tree->knnSearch(query.data(), want, indices->data(), dist_sq->data());
  indices->resize(found);
  dist_sq->resize(found);
}

void CloudKdTree::Radius(const Eigen::Vector3f& query, float radius, std::vector<int>* out) const {
  out->clear();
  if (impl_->adaptor.pts->empty()) return;
  std::vector<std::pair<uint32_t, float>> found;
  impl_->tree->radiusSearch(query.data(), radius * radius, found, nanoflann::SearchParams(32, 0, false));
  for (const auto& f : found) out->push_back(static_cast<int>(f.first));
}

}  // namespace hairlab
