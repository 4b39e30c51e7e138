#include "core/kd_tree.h"

#include <algorithm>
#include <numeric>

#include <gtest/gtest.h>

#include "core/rng.h"

namespace hairlab {
namespace {

std::vector<Eigen::Vector3f> RandomCloud(int n, uint64_t seed) {
  Rng rng(seed, {0});
  std::vector<Eigen::Vector3f> pts(n);
  for (auto& p : pts)
    p = Eigen::Vector3f(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
  return pts;
}

TEST(CloudKdTree, KNearestAgreeWithBruteForceNearestFirst) {
  const auto pts = RandomCloud(2000, 3);
  for (int leaf : {1, 10, 64}) {
    const CloudKdTree tree(&pts, leaf);
    const auto queries = RandomCloud(50, 4);
    for (const auto& q : queries) {
      std::vector<int> order(pts.size());
      std::iota(order.begin(), order.end(), 0);
      std::sort(order.begin(), order.end(), [&](int a, int b) {
        return (pts[a] - q).squaredNorm() < (pts[b] - q).squaredNorm();
      });
      std::vector<uint32_t> idx;
      std::vector<float> d2;
      tree.Nearest(q, 5, &idx, &d2);
      ASSERT_EQ(idx.size(), 5u);
      for (int i = 0; i < 5; ++i) {
        EXPECT_EQ(static_cast<int>(idx[i]), order[i]) << "leaf " << leaf;
        EXPECT_FLOAT_EQ(d2[i], (pts[order[i]] - q).squaredNorm());
      }
      float nd2 = 0;
      EXPECT_EQ(tree.Nearest(q, &nd2), order[0]);
    }
  }
}

TEST(CloudKdTree, AskingForMoreThanThereAreGivesEveryPointAndAnEmptyTreeNone) {
  const std::vector<Eigen::Vector3f> three = {{0, 0, 0}, {1, 0, 0}, {0, 2, 0}};
  const CloudKdTree tree(&three);
  std::vector<uint32_t> idx;
  std::vector<float> d2;
  tree.Nearest(Eigen::Vector3f(0.1f, 0, 0), 10, &idx, &d2);
  EXPECT_EQ(idx, (std::vector<uint32_t>{0, 1, 2}));
  std::vector<int> in;
  tree.Radius(Eigen::Vector3f(0, 0, 0), 1.5f, &in);
  std::sort(in.begin(), in.end());
  EXPECT_EQ(in, (std::vector<int>{0, 1}));

  const std::vector<Eigen::Vector3f> none;
  const CloudKdTree empty(&none);
  float nd2 = -1;
  EXPECT_EQ(empty.Nearest(Eigen::Vector3f::Zero(), &nd2), -1);
  empty.Nearest(Eigen::Vector3f::Zero(), 3, &idx, &d2);
  EXPECT_TRUE(idx.empty());
  empty.Radius(Eigen::Vector3f::Zero(), 1.0f, &in);
  EXPECT_TRUE(in.empty());
}

// Within a bound the nearest point is Nearest()'s (ties included: a grid of
// equally near points), and nothing is found when every point is at or
// beyond it.
TEST(CloudKdTree, NearestWithinABoundIsTheNearestOrNone) {
  std::vector<Eigen::Vector3f> pts = RandomCloud(3000, 5);
  for (int x = 0; x < 4; ++x)
    for (int y = 0; y < 4; ++y) pts.emplace_back(2.0f + 0.25f * x, 2.0f + 0.25f * y, 0.0f);
  for (int leaf : {1, 12}) {
    const CloudKdTree tree(&pts, leaf);
    std::vector<Eigen::Vector3f> queries = RandomCloud(200, 6);
    for (auto& q : RandomCloud(50, 7)) queries.push_back(q * 3.0f);
    queries.emplace_back(2.125f, 2.125f, 0.0f);  // four grid points equally near
    for (const auto& q : queries) {
      float d2 = 0;
      const int nearest = tree.Nearest(q, &d2);
      for (float bound : {1e-4f, 1e-3f, 0.01f, 0.1f, 1.0f}) {
        float bd2 = -1;
        const int within = tree.NearestWithin(q, bound, &bd2);
        if (d2 < bound) {
          EXPECT_EQ(within, nearest) << "leaf " << leaf << " bound " << bound;
          EXPECT_EQ(bd2, d2);
        } else {
          EXPECT_EQ(within, -1) << "leaf " << leaf << " bound " << bound;
        }
      }
      EXPECT_EQ(tree.NearestWithin(q, d2, nullptr), -1);  // strictly nearer only
    }
  }
  const std::vector<Eigen::Vector3f> none;
  EXPECT_EQ(CloudKdTree(&none).NearestWithin(Eigen::Vector3f::Zero(), 1.0f, nullptr), -1);
}

}  // namespace
}  // namespace hairlab
