// Helpers for the tests that segment and estimate simulated piles.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "core/depth_sensor.h"
#include "core/perception/segmentation.h"
#include "core/sim/simulated_cell.h"

namespace binpick::core::testing {

/// Segmentation of the simulated cell's bin: its inside, from the floor to 1 m up, for a part of
/// the given bounding-box extents [m], largest first.
inline SegmentationConfig BinSegmentation(const sim::BinModel& bin,
                                          const Eigen::Vector3d& part_extents) {
  SegmentationConfig c;
  c.box_inside = {{-bin.inner_x / 2, -bin.inner_y / 2, 0}, {bin.inner_x / 2, bin.inner_y / 2, 1}};
  c.part_extents = part_extents;
  return c;
}

/// The L-bracket's bounding box [m], largest extent first.
inline const Eigen::Vector3d kBracketExtents(0.060, 0.040, 0.030);

/// The bin of the simulated cell: 170 × 140 mm inside, walls 80 mm high, floor at z = 0.
inline Box BinInside() { return {{-0.085, -0.07, 0}, {0.085, 0.07, 0.08}}; }

/// The ground-truth part id of each point of DepthImageToCloud(image): the cloud holds the
/// pixels with a return, in row order.
inline std::vector<int> TruthOfEachPoint(const sim::SimulatedCell& cell, const DepthImage& image) {
  std::vector<int> truth;
  for (size_t i = 0; i < image.depth.size(); ++i) {
    if (image.depth[i] > 0) truth.push_back(cell.last_frame().object[i]);
  }
  return truth;
}

}  // namespace binpick::core::testing
