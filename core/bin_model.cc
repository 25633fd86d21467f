#include "core/bin_model.h"

#include <cmath>
#include <utility>

#include "core/error.h"

namespace binpick::core {

std::vector<Box> BinModel::Pieces() const {
  const double hx = inner_x / 2, hy = inner_y / 2, t = wall_thickness, f = floor_thickness;
  const double top = wall_height;
  return {
      {{-hx - t, -hy - t, -f}, {hx + t, hy + t, 0}},  // floor
      {{-hx - t, -hy - t, 0}, {-hx, hy + t, top}},    // −x wall
      {{hx, -hy - t, 0}, {hx + t, hy + t, top}},      // +x wall
      {{-hx, -hy - t, 0}, {hx, -hy, top}},            // −y wall
      {{-hx, hy, 0}, {hx, hy + t, top}},              // +y wall
  };
}

TriangleMesh BinModel::Mesh() const {
  TriangleMesh mesh;
  for (const Box& b : Pieces()) {
    Append(mesh, Transformed(MakeBoxMesh(b.Size()), Pose(Eigen::Translation3d((b.lo + b.hi) / 2))));
  }
  return mesh;
}

Eigen::Vector2d BinModel::OuterHalfSize() const {
  return {inner_x / 2 + wall_thickness, inner_y / 2 + wall_thickness};
}

bool BinModel::Inside(const Eigen::Vector3d& p) const {
  // a part heaped above the rim is still in the bin; one carried high above it is not
  return std::abs(p.x()) < inner_x / 2 && std::abs(p.y()) < inner_y / 2 && p.z() > -1e-3 &&
         p.z() < wall_height + 0.1;
}

void BinModel::Validate() const {
  for (auto [v, name] : {std::pair{inner_x, "inner_x"},
                         {inner_y, "inner_y"},
                         {wall_height, "wall_height"},
                         {wall_thickness, "wall_thickness"},
                         {floor_thickness, "floor_thickness"}}) {
    BINPICK_THROW_UNLESS(std::isfinite(v) && v > 0, "bin " << name << " " << v << " must be > 0");
  }
}

}  // namespace binpick::core
