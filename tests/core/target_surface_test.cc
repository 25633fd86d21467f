#include "core/target_surface.h"

#include <gtest/gtest.h>

namespace binpick::core {
namespace {

TEST(TargetSurface, DistancesToABoxAreExact) {
  const TargetSurface box(MakeBoxMesh({0.1, 0.2, 0.3}));
  EXPECT_NEAR(box.Distance({0, 0, 0.25}), 0.1, 1e-12);  // above the top face
  EXPECT_NEAR(box.Distance({0.08, 0.13, 0.15}), std::hypot(0.03, 0.03), 1e-12);  // off an edge
  EXPECT_NEAR(box.Distance({0, 0, 0}), 0.05, 1e-12);  // inside: to the nearest face
  EXPECT_TRUE(box.IsWithin({0, 0, 0.152}, 0.003));
  EXPECT_FALSE(box.IsWithin({0, 0, 0.154}, 0.003));
  EXPECT_FALSE(box.IsWithin({5, 5, 5}, 0.003));
}

TEST(TargetSurface, RejectsBadMeshes) {
  TriangleMesh mesh = MakeBoxMesh({1, 1, 1});
  mesh.faces[3] = Eigen::Vector3i(0, 1, 99);
  EXPECT_THROW(TargetSurface{mesh}, std::invalid_argument);
  EXPECT_THROW(TargetSurface{TriangleMesh{}}, std::invalid_argument);
}

}  // namespace
}  // namespace binpick::core
