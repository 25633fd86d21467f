#pragma once
/// @file
/// The pipeline's first perception step (paper III and VI-A): remove the box, split the rest of
/// the cloud into segments by Euclidean clustering on a KD-tree (PCL), and keep the segments whose
/// bounding box is similar in size to the part's. World frame W, metres. PCL stays in the .cc.

#include <functional>
#include <optional>
#include <span>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "core/camera.h"
#include "core/geometry.h"
#include "core/segment.h"

namespace binpick::core {

/// Parameters of segmentation.
struct SegmentationConfig {
  /// The inside of the box in W (its floor's top face at lo.z, its inner walls at lo/hi x, y);
  /// points outside it, or within `box_margin` of its floor or walls, are removed.
  Box box_inside;
  double box_margin = 0.003;         ///< [m]
  double cluster_tolerance = 0.003;  ///< neighbour distance of Euclidean clustering [m]
  int min_points = 100;              ///< smaller clusters are noise
  int max_points = 200000;
  /// The part's bounding-box extents, sorted largest first [m].
  Eigen::Vector3d part_extents = Eigen::Vector3d::Zero();
  /// A segment is part-sized when its largest extent (PrincipalExtents) lies in
  /// [min_fraction, max_fraction] × the part's largest and none of its others exceeds
  /// max_fraction × the part's corresponding extent.
  double min_fraction = 0.35;
  double max_fraction = 1.35;
  /// Of SegmentFrame (an organised depth frame): two neighbouring pixels belong together when
  /// their points are within `cluster_tolerance` and their normals either differ by at most
  /// `smooth_angle` or meet convexly (a ridge; parts are split where surfaces meet in a valley,
  /// as a part lying against another does). Normals are fitted over (2·normal_window + 1)²
  /// pixels.
  double smooth_angle = 0.45;  ///< [rad]
  /// Neighbours farther than this off each other's tangent plane are apart (a step) [m].
  double plane_tolerance = 0.0025;
  int normal_window = 2;  ///< [px]
  /// @throws std::invalid_argument naming the bad field.
  void Validate() const;
};

/// The extents of the points `indices` of `cloud_W`, sorted largest first [m], and their
/// centroid. The box is aligned with their least principal axis (a face's thickness), and turned
/// about it (in steps of 3°) to the least area: an L-shaped outline gets its legs' lengths, not
/// the larger box along its principal axes.
std::pair<Eigen::Vector3d, Eigen::Vector3d> PrincipalExtents(
    const std::vector<Eigen::Vector3f>& cloud_W, std::span<const int> indices);

/// The segment of the points `indices` of `cloud_W`: sorted indices, centroid, extents
/// (PrincipalExtents) and the part-sized test of `config` (only part_extents, min_fraction and
/// max_fraction are used). When the box along the least principal axis does not fit but the
/// largest extent does, boxes in other orientations (Euler angles in W in steps of 15°) are tried.
Segment SegmentOf(const std::vector<Eigen::Vector3f>& cloud_W, std::vector<int> indices,
                  const SegmentationConfig& config);

/// The segments of `cloud_W`, largest first. Deterministic.
/// @throws std::invalid_argument for an invalid config.
std::vector<Segment> SegmentCloud(const std::vector<Eigen::Vector3f>& cloud_W,
                                  const SegmentationConfig& config);

/// The segments of a depth frame, using its pixel grid: region growing over neighbouring
/// pixels (4-connected) with the smoothness and convexity rule of SegmentationConfig, then the
/// same box removal, size limits and part-sized test as SegmentCloud. Indices are into
/// DepthImageToCloud(frame). Touching parts, which Euclidean clustering merges, are mostly split
/// where they meet; a part may come in several pieces (faces seen across a depth step).
/// Deterministic. @throws std::invalid_argument for an invalid config or frame.
std::vector<Segment> SegmentFrame(const DepthImage& frame, const SegmentationConfig& config);

/// The most frequent value of `label_of(i)` over the points `indices` (a segment's ground truth:
/// the part most of its points belong to); the smallest such value on a tie, nullopt when
/// `indices` is empty.
std::optional<int> MajorityLabel(std::span<const int> indices,
                                 const std::function<int(int)>& label_of);

}  // namespace binpick::core
