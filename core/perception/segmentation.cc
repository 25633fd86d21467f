#include "core/perception/segmentation.h"

#include <map>
#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>

#include "core/error.h"

namespace binpick::core {

void SegmentationConfig::Validate() const {
  BINPICK_THROW_UNLESS((box_inside.hi.array() > box_inside.lo.array()).all(),
                       "segmentation box_inside is empty");
  BINPICK_THROW_UNLESS(box_margin >= 0, "segmentation box_margin " << box_margin << " must be >= 0");
  BINPICK_THROW_UNLESS(cluster_tolerance > 0,
                       "segmentation cluster_tolerance " << cluster_tolerance << " must be > 0");
  BINPICK_THROW_UNLESS(min_points >= 1 && max_points >= min_points,
                       "segmentation point limits [" << min_points << ", " << max_points
                                                     << "] are empty");
  BINPICK_THROW_UNLESS((part_extents.array() > 0).all() && part_extents.x() >= part_extents.y() &&
                           part_extents.y() >= part_extents.z(),
                       "segmentation part_extents must be positive and sorted largest first, got "
                           << part_extents.transpose());
  BINPICK_THROW_UNLESS(min_fraction > 0 && max_fraction >= min_fraction,
                       "segmentation size fractions [" << min_fraction << ", " << max_fraction
                                                       << "] are empty");
}

std::vector<Segment> SegmentCloud(const std::vector<Eigen::Vector3f>& cloud_W,
                                  const SegmentationConfig& config) {
  config.Validate();
  // remove the box: keep what lies inside it, clear of its floor and walls
  const Box keep{config.box_inside.lo + Eigen::Vector3d::Constant(config.box_margin),
                 {config.box_inside.hi.x() - config.box_margin,
                  config.box_inside.hi.y() - config.box_margin, 1e9}};
  auto inside = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  std::vector<int> original;
  for (size_t i = 0; i < cloud_W.size(); ++i) {
    const Eigen::Vector3f& p = cloud_W[i];
    if (!p.allFinite() || !keep.Contains(p.cast<double>())) continue;
    inside->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    original.push_back(static_cast<int>(i));
  }
  std::vector<Segment> out;
  if (inside->empty()) return out;
  auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  tree->setInputCloud(inside);
  std::vector<pcl::PointIndices> clusters;
  pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
  ec.setClusterTolerance(config.cluster_tolerance);
  ec.setMinClusterSize(config.min_points);
  ec.setMaxClusterSize(config.max_points);
  ec.setSearchMethod(tree);
  ec.setInputCloud(inside);
  ec.extract(clusters);
  for (const pcl::PointIndices& c : clusters) {
    Segment s;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int k : c.indices) {
      s.indices.push_back(original[k]);
      mean += cloud_W[original[k]].cast<double>();
    }
    std::sort(s.indices.begin(), s.indices.end());
    mean /= static_cast<double>(c.indices.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (int i : s.indices) {
      const Eigen::Vector3d d = cloud_W[i].cast<double>() - mean;
      cov += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pca(cov);
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
    for (int i : s.indices) {
      const Eigen::Vector3d q = pca.eigenvectors().transpose() * (cloud_W[i].cast<double>() - mean);
      lo = lo.cwiseMin(q), hi = hi.cwiseMax(q);
    }
    Eigen::Vector3d e = hi - lo;
    std::sort(e.data(), e.data() + 3, std::greater<>());
    s.centroid = mean;
    s.extents = e;
    const Eigen::Vector3d& p = config.part_extents;
    s.part_sized = e.x() >= config.min_fraction * p.x() && e.x() <= config.max_fraction * p.x() &&
                   e.y() <= config.max_fraction * p.y() && e.z() <= config.max_fraction * p.z();
    out.push_back(std::move(s));
  }
  std::stable_sort(out.begin(), out.end(), [](const Segment& a, const Segment& b) {
    return a.indices.size() > b.indices.size();
  });
  return out;
}

std::optional<int> MajorityLabel(std::span<const int> indices,
                                 const std::function<int(int)>& label_of) {
  std::map<int, int> votes;
  for (const int i : indices) ++votes[label_of(i)];
  std::optional<int> best;
  int most = 0;
  for (const auto& [label, n] : votes)
    if (n > most) most = n, best = label;
  return best;
}

}  // namespace binpick::core
