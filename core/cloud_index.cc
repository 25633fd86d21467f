#include "core/cloud_index.h"

#include <algorithm>

#include "core/error.h"

namespace binpick::core {

CloudIndex::CloudIndex(std::span<const Eigen::Vector3f> points_W, double cell_size)
    : input_size_(points_W.size()) {
  BINPICK_THROW_UNLESS(std::isfinite(cell_size) && cell_size > 0,
                       "cloud index cell size must be > 0, got " << cell_size);
  BINPICK_THROW_UNLESS(
      points_W.size() < UINT32_MAX,
      "cloud has " << points_W.size() << " points; at most 2^32 - 1 are supported");
  // bounds of the finite points
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY);
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-INFINITY);
  std::size_t finite = 0;
  for (const Eigen::Vector3f& p : points_W) {
    if (!p.allFinite()) continue;
    lo = lo.cwiseMin(p.cast<double>());
    hi = hi.cwiseMax(p.cast<double>());
    ++finite;
  }
  if (finite == 0) return;
  // grow the cell until the grid has at most 2^24 cells
  double cell = cell_size;
  const Eigen::Vector3d extent = hi - lo;
  auto cells_for = [&extent](double c) {
    double n = 1;
    for (int a = 0; a < 3; ++a) n *= std::floor(extent[a] / c) + 1;
    return n;
  };
  while (cells_for(cell) > static_cast<double>(1 << 24)) cell *= 1.5;
  inv_cell_ = 1.0 / cell;
  origin_ = lo;
  for (int a = 0; a < 3; ++a) dims_[a] = static_cast<int>(std::floor(extent[a] * inv_cell_)) + 1;
  const std::size_t cells = static_cast<std::size_t>(dims_[0]) * dims_[1] * dims_[2];

  // counting sort of the points by cell (x fastest)
  std::vector<uint32_t> cell_of(points_W.size(), UINT32_MAX);
  cell_start_.assign(cells + 1, 0);
  for (std::size_t i = 0; i < points_W.size(); ++i) {
    const Eigen::Vector3f& p = points_W[i];
    if (!p.allFinite()) continue;
    std::array<int, 3> c{};
    // inside the bounds the offset is >= 0, so truncation is the floor (and cheaper)
    for (int a = 0; a < 3; ++a) {
      c[a] = std::min(dims_[a] - 1, static_cast<int>((p[a] - origin_[a]) * inv_cell_));
    }
    const std::size_t id = (static_cast<std::size_t>(c[2]) * dims_[1] + c[1]) * dims_[0] + c[0];
    cell_of[i] = static_cast<uint32_t>(id);
    ++cell_start_[id + 1];
  }
  for (std::size_t c = 0; c < cells; ++c) cell_start_[c + 1] += cell_start_[c];
  std::vector<uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
  order_.resize(finite);
  sorted_.resize(finite);
  for (std::size_t i = 0; i < points_W.size(); ++i) {
    if (cell_of[i] == UINT32_MAX) continue;
    const uint32_t slot = fill[cell_of[i]]++;
    order_[slot] = static_cast<uint32_t>(i);
    sorted_[slot] = points_W[i];
  }
}

}  // namespace binpick::core
