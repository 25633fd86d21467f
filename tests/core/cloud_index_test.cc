#include "core/cloud_index.h"

#include <set>

#include <gtest/gtest.h>

#include "core/random.h"

namespace binpick::core {
namespace {

TEST(CloudIndex, VisitsEveryPointInsideAQueryBox) {
  Rng rng(1);
  std::vector<Eigen::Vector3f> cloud;
  for (int i = 0; i < 5000; ++i)
    cloud.emplace_back(UniformReal(rng, -1, 1), UniformReal(rng, -1, 1), UniformReal(rng, 0, 0.5));
  const CloudIndex index(cloud, 0.05);
  for (int q = 0; q < 20; ++q) {
    const Eigen::Vector3d c(UniformReal(rng, -1, 1), UniformReal(rng, -1, 1),
                            UniformReal(rng, 0, 0.5));
    const Box box{c - Eigen::Vector3d::Constant(0.1), c + Eigen::Vector3d::Constant(0.13)};
    std::set<uint32_t> visited;
    index.ForEachInCells(box, [&](uint32_t i, const Eigen::Vector3f& p) {
      EXPECT_EQ(p, cloud[i]);
      visited.insert(i);
    });
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      if (box.Contains(cloud[i].cast<double>())) {
        EXPECT_TRUE(visited.contains(static_cast<uint32_t>(i))) << i;
      }
    }
  }
}

TEST(CloudIndex, SkipsNonFinitePoints) {
  const std::vector<Eigen::Vector3f> cloud = {{0, 0, 0}, {NAN, 0, 0}, {1, 1, 1}};
  const CloudIndex index(cloud);
  EXPECT_EQ(index.size(), 3u);
  EXPECT_EQ(index.indexed_size(), 2u);
  int count = 0;
  index.ForEachInCells(Box{Eigen::Vector3d::Constant(-5), Eigen::Vector3d::Constant(5)},
                       [&](uint32_t i, const Eigen::Vector3f&) {
                         EXPECT_NE(i, 1u);
                         ++count;
                       });
  EXPECT_EQ(count, 2);
}

TEST(CloudIndex, QueriesOutsideTheCloudVisitNothing) {
  const std::vector<Eigen::Vector3f> cloud = {{0, 0, 0}, {0.1f, 0.1f, 0.1f}};
  const CloudIndex index(cloud);
  int count = 0;
  index.ForEachInCells(Box{Eigen::Vector3d::Constant(2), Eigen::Vector3d::Constant(3)},
                       [&](uint32_t, const Eigen::Vector3f&) { ++count; });
  EXPECT_EQ(count, 0);
  EXPECT_THROW(CloudIndex(cloud, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace binpick::core
