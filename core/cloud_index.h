#pragma once
/// @file
/// A uniform-grid spatial index over a point cloud, built once per cloud and shared by every
/// candidate grasp: a query visits only the grid cells that overlap a box.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "core/geometry.h"

namespace binpick::core {

/// Points of one cloud in the world frame W, bucketed into cubic cells.
/// Non-finite points (the holes of an organised cloud) are not indexed.
class CloudIndex {
 public:
  /// Builds the index with cells of `cell_size` metres (grown if the cloud's extent would
  /// need more than 2^24 cells). @throws std::invalid_argument if cell_size <= 0.
  explicit CloudIndex(std::span<const Eigen::Vector3f> points_W, double cell_size = 0.0075);

  /// Number of points given to the constructor.
  std::size_t size() const { return input_size_; }
  /// Number of finite (indexed) points.
  std::size_t indexed_size() const { return sorted_.size(); }
  /// The edge length of a cell [m].
  double cell_size() const { return 1.0 / inv_cell_; }

  /// Calls f(index, p_W) for every indexed point in the cells overlapping `box_W`, where index
  /// is the point's position in the constructor's input. Points in those cells but outside the
  /// box are visited too: callers test membership themselves.
  template <typename F>
  void ForEachInCells(const Box& box_W, F&& f) const;

  /// Like ForEachInCells for the box `box_B` given in frame B at pose X_WB, but visits only
  /// the cells that may overlap the oriented box (cells separated from it along one of the
  /// box's axes are skipped). Every point inside the box is visited.
  template <typename F>
  void ForEachNearOrientedBox(const Pose& X_WB, const Box& box_B, F&& f) const;

 private:
  int CellCoord(double v, int axis) const {
    const double c = std::floor((v - origin_[axis]) * inv_cell_);
    return static_cast<int>(std::clamp(c, -1.0, static_cast<double>(dims_[axis])));
  }

  std::size_t input_size_ = 0;
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  double inv_cell_ = 1.0;
  std::array<int, 3> dims_{0, 0, 0};
  std::vector<uint32_t> cell_start_;     // size cells + 1, offsets into sorted_
  std::vector<uint32_t> order_;          // input index of each sorted point
  std::vector<Eigen::Vector3f> sorted_;  // points ordered by cell
};

template <typename F>
void CloudIndex::ForEachInCells(const Box& box_W, F&& f) const {
  if (sorted_.empty()) return;
  std::array<int, 3> lo{};
  std::array<int, 3> hi{};
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::max(0, CellCoord(box_W.lo[a], a));
    hi[a] = std::min(dims_[a] - 1, CellCoord(box_W.hi[a], a));
    if (lo[a] > hi[a]) return;
  }
  for (int z = lo[2]; z <= hi[2]; ++z) {
    for (int y = lo[1]; y <= hi[1]; ++y) {
      // cells along x are contiguous, so one run of points covers the whole x range
      const std::size_t row = (static_cast<std::size_t>(z) * dims_[1] + y) * dims_[0];
      const uint32_t begin = cell_start_[row + lo[0]];
      const uint32_t end = cell_start_[row + hi[0] + 1];
      for (uint32_t i = begin; i < end; ++i) f(order_[i], sorted_[i]);
    }
  }
}

template <typename F>
void CloudIndex::ForEachNearOrientedBox(const Pose& X_WB, const Box& box_B, F&& f) const {
  if (sorted_.empty()) return;
  const Box box_W = TransformedBounds(X_WB, box_B);
  std::array<int, 3> lo{};
  std::array<int, 3> hi{};
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::max(0, CellCoord(box_W.lo[a], a));
    hi[a] = std::min(dims_[a] - 1, CellCoord(box_W.hi[a], a));
    if (lo[a] > hi[a]) return;
  }
  // separating-axis test on the box's three axes: the cell's half extent projected on axis k
  // is half_cell * sum_j |R_BW(k, j)|
  const Eigen::Matrix3d R_BW = X_WB.linear().transpose();
  const Eigen::Vector3d centre_B = 0.5 * (box_B.lo + box_B.hi);
  const Eigen::Vector3d half_B = 0.5 * (box_B.hi - box_B.lo);
  const double half_cell = 0.5 / inv_cell_;
  const Eigen::Vector3d reach = half_B + half_cell * R_BW.cwiseAbs().rowwise().sum();
  // centre of cell (x, y, z) in B: c0 + x * step_x + y * step_y + z * step_z
  const Eigen::Vector3d c0 =
      R_BW * (origin_ + Eigen::Vector3d::Constant(half_cell) - X_WB.translation()) - centre_B;
  const Eigen::Vector3d step_x = R_BW.col(0) / inv_cell_;
  const Eigen::Vector3d step_y = R_BW.col(1) / inv_cell_;
  const Eigen::Vector3d step_z = R_BW.col(2) / inv_cell_;
  for (int z = lo[2]; z <= hi[2]; ++z) {
    for (int y = lo[1]; y <= hi[1]; ++y) {
      const std::size_t row = (static_cast<std::size_t>(z) * dims_[1] + y) * dims_[0];
      const Eigen::Vector3d row_c = c0 + y * step_y + z * step_z;
      for (int x = lo[0]; x <= hi[0]; ++x) {
        const std::size_t cell = row + x;
        const uint32_t begin = cell_start_[cell];
        const uint32_t end = cell_start_[cell + 1];
        if (begin == end) continue;
        const Eigen::Vector3d c = row_c + x * step_x;
        if ((c.array().abs() > reach.array()).any()) continue;
        for (uint32_t i = begin; i < end; ++i) f(order_[i], sorted_[i]);
      }
    }
  }
}

}  // namespace binpick::core
