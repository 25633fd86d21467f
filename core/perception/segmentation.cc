#include "core/perception/segmentation.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <numeric>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <Eigen/Eigenvalues>

#include "core/error.h"

namespace binpick::core {

void SegmentationConfig::Validate() const {
  BINPICK_THROW_UNLESS((box_inside.hi.array() > box_inside.lo.array()).all(),
                       "segmentation box_inside is empty");
  BINPICK_THROW_UNLESS(box_margin >= 0,
                       "segmentation box_margin " << box_margin << " must be >= 0");
  BINPICK_THROW_UNLESS(cluster_tolerance > 0,
                       "segmentation cluster_tolerance " << cluster_tolerance << " must be > 0");
  BINPICK_THROW_UNLESS(
      min_points >= 1 && max_points >= min_points,
      "segmentation point limits [" << min_points << ", " << max_points << "] are empty");
  BINPICK_THROW_UNLESS((part_extents.array() > 0).all() && part_extents.x() >= part_extents.y() &&
                           part_extents.y() >= part_extents.z(),
                       "segmentation part_extents must be positive and sorted largest first, got "
                           << part_extents.transpose());
  BINPICK_THROW_UNLESS(
      min_fraction > 0 && max_fraction >= min_fraction,
      "segmentation size fractions [" << min_fraction << ", " << max_fraction << "] are empty");
}

Segment SegmentOf(const std::vector<Eigen::Vector3f>& cloud_W, std::vector<int> indices,
                  const SegmentationConfig& config) {
  Segment s;
  s.indices = std::move(indices);
  std::sort(s.indices.begin(), s.indices.end());
  const auto [e, mean] = PrincipalExtents(cloud_W, s.indices);
  s.centroid = mean;
  s.extents = e;
  const Eigen::Vector3d& p = config.part_extents;
  auto fits = [&](const Eigen::Vector3d& ext) {
    return ext.x() <= config.max_fraction * p.x() && ext.y() <= config.max_fraction * p.y() &&
           ext.z() <= config.max_fraction * p.z();
  };
  s.part_sized = e.x() >= config.min_fraction * p.x() && fits(e);
  if (!s.part_sized && e.x() >= config.min_fraction * p.x() &&
      e.x() <= config.max_fraction * p.x()) {
    // the box along the principal axes is not the only one: a part seen from several sides (an
    // L-bracket's outline and its edges) has principal axes across its own. Boxes in other
    // orientations, a grid of Euler angles in W in steps of 15° (z and y over 180°, x over 90°),
    // until one fits
    const Eigen::Vector3d c = mean;
    // (of at most 1,000 of the points, evenly spread: a box is decided by its extremes, and
    // the 1.25 tolerance is far above what the others would add)
    std::vector<Eigen::Vector3d> q;
    const size_t stride = s.indices.size() / 1000 + 1;
    for (size_t k = 0; k < s.indices.size(); k += stride)
      q.push_back(cloud_W[static_cast<size_t>(s.indices[k])].cast<double>() - c);
    constexpr int kSteps = 12;  // 15° over 180°
    for (int a = 0; a < kSteps && !s.part_sized; ++a) {
      for (int b = 0; b < kSteps && !s.part_sized; ++b) {
        for (int g = 0; g < kSteps / 2 && !s.part_sized; ++g) {
          const Eigen::Matrix3d R =
              (Eigen::AngleAxisd(a * M_PI / kSteps, Eigen::Vector3d::UnitZ()) *
               Eigen::AngleAxisd(b * M_PI / kSteps, Eigen::Vector3d::UnitY()) *
               Eigen::AngleAxisd(g * M_PI / kSteps, Eigen::Vector3d::UnitX()))
                  .toRotationMatrix();
          Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
          for (const Eigen::Vector3d& v : q) {
            const Eigen::Vector3d r = R.transpose() * v;
            lo = lo.cwiseMin(r), hi = hi.cwiseMax(r);
          }
          Eigen::Vector3d ext = hi - lo;
          std::sort(ext.data(), ext.data() + 3, std::greater<>());
          s.part_sized = fits(ext);
        }
      }
    }
  }
  return s;
}

std::pair<Eigen::Vector3d, Eigen::Vector3d> PrincipalExtents(
    const std::vector<Eigen::Vector3f>& cloud_W, std::span<const int> indices) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  if (indices.empty()) return {Eigen::Vector3d::Zero(), mean};
  for (int i : indices) mean += cloud_W[static_cast<size_t>(i)].cast<double>();
  mean /= static_cast<double>(indices.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int i : indices) {
    const Eigen::Vector3d d = cloud_W[static_cast<size_t>(i)].cast<double>() - mean;
    cov += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pca(cov);
  // the extent along the least principal axis (the thickness of a face seen), and in the plane
  // of the other two the rectangle of least area over turns in steps of 3°: the principal axes
  // of an L-shaped outline run across its legs, and its box along them is too large
  std::vector<Eigen::Vector2d> plane;
  plane.reserve(indices.size());
  double lo0 = 1e300, hi0 = -1e300;
  for (int i : indices) {
    const Eigen::Vector3d q =
        pca.eigenvectors().transpose() * (cloud_W[static_cast<size_t>(i)].cast<double>() - mean);
    lo0 = std::min(lo0, q.x()), hi0 = std::max(hi0, q.x());
    plane.emplace_back(q.z(), q.y());
  }
  Eigen::Vector3d e(hi0 - lo0, 0, 0);
  double least = 1e300;
  for (int step = 0; step < 30; ++step) {
    const double a = step * M_PI / 60, c = std::cos(a), sn = std::sin(a);
    double lo1 = 1e300, hi1 = -1e300, lo2 = 1e300, hi2 = -1e300;
    for (const Eigen::Vector2d& q : plane) {
      const double u = c * q.x() + sn * q.y(), v = -sn * q.x() + c * q.y();
      lo1 = std::min(lo1, u), hi1 = std::max(hi1, u), lo2 = std::min(lo2, v),
      hi2 = std::max(hi2, v);
    }
    if ((hi1 - lo1) * (hi2 - lo2) < least) {
      least = (hi1 - lo1) * (hi2 - lo2);
      e.y() = hi1 - lo1;
      e.z() = hi2 - lo2;
    }
  }
  std::sort(e.data(), e.data() + 3, std::greater<>());
  return {e, mean};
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
    std::vector<int> indices;
    for (int k : c.indices) indices.push_back(original[k]);
    out.push_back(SegmentOf(cloud_W, std::move(indices), config));
  }
  std::stable_sort(out.begin(), out.end(), [](const Segment& a, const Segment& b) {
    return a.indices.size() > b.indices.size();
  });
  return out;
}

namespace {

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int Find(int a) {
    while (parent[static_cast<size_t>(a)] != a) {
      parent[static_cast<size_t>(a)] = parent[static_cast<size_t>(parent[static_cast<size_t>(a)])];
      a = parent[static_cast<size_t>(a)];
    }
    return a;
  }
  void Join(int a, int b) {
    a = Find(a), b = Find(b);
    if (a != b) parent[static_cast<size_t>(std::max(a, b))] = std::min(a, b);
  }
};

}  // namespace

std::vector<Segment> SegmentFrame(const DepthImage& frame, const SegmentationConfig& config) {
  config.Validate();
  BINPICK_THROW_UNLESS(
      config.smooth_angle > 0 && config.smooth_angle < M_PI / 2,
      "segmentation smooth_angle " << config.smooth_angle << " must be in (0, pi/2) rad");
  BINPICK_THROW_UNLESS(
      config.normal_window >= 1 && config.normal_window <= 5,
      "segmentation normal_window " << config.normal_window << " must be in [1, 5] px");
  const std::vector<Eigen::Vector3f> cloud_W = DepthImageToCloud(frame);  // validates the frame
  const PinholeCamera& cam = frame.camera;
  const int w = cam.width, h = cam.height;
  const size_t n = static_cast<size_t>(w) * static_cast<size_t>(h);
  const Box keep{config.box_inside.lo + Eigen::Vector3d::Constant(config.box_margin),
                 {config.box_inside.hi.x() - config.box_margin,
                  config.box_inside.hi.y() - config.box_margin, 1e9}};
  // per pixel: its cloud index (-1: no return or outside the box)
  std::vector<int> index(n, -1);
  for (size_t i = 0, k = 0; i < n; ++i) {
    if (frame.depth[i] == 0) continue;
    if (keep.Contains(cloud_W[k].cast<double>())) index[i] = static_cast<int>(k);
    ++k;
  }
  auto point = [&](size_t pixel) { return cloud_W[static_cast<size_t>(index[pixel])]; };
  // normals by PCA over the window, of the neighbours within 4 windows' worth of depth
  const int r = config.normal_window;
  const Eigen::Vector3f towards_camera_W =
      -frame.X_WC.linear().col(2).cast<float>();  // the camera looks along +z_C
  std::vector<Eigen::Vector3f> normal(n, Eigen::Vector3f::Zero());
  for (int v = r; v < h - r; ++v) {
    for (int u = r; u < w - r; ++u) {
      const size_t i = static_cast<size_t>(v) * w + u;
      if (index[i] < 0) continue;
      const Eigen::Vector3f c = point(i);
      Eigen::Vector3f mean = Eigen::Vector3f::Zero();
      Eigen::Matrix3f outer = Eigen::Matrix3f::Zero();
      int count = 0;
      for (int dv = -r; dv <= r; ++dv) {
        for (int du = -r; du <= r; ++du) {
          const size_t j = static_cast<size_t>(v + dv) * w + (u + du);
          if (index[j] < 0) continue;
          const Eigen::Vector3f q = point(j) - c;  // centred: float sums keep their precision
          if (q.norm() > config.cluster_tolerance * (r + 1)) continue;
          mean += q;
          outer += q * q.transpose();
          ++count;
        }
      }
      if (count < 5) continue;
      mean /= static_cast<float>(count);
      const Eigen::Matrix3f cov = outer / static_cast<float>(count) - mean * mean.transpose();
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> pca(cov);
      Eigen::Vector3f nrm = pca.eigenvectors().col(0);
      if (nrm.dot(towards_camera_W) < 0) nrm = -nrm;
      normal[i] = nrm;
    }
  }
  const float cos_smooth = static_cast<float>(std::cos(config.smooth_angle));
  const auto tol = static_cast<float>(config.cluster_tolerance);
  const auto plane_tol = static_cast<float>(config.plane_tolerance);
  auto together = [&](size_t a, size_t b) {
    if (index[a] < 0 || index[b] < 0) return false;
    const Eigen::Vector3f pa = point(a), pb = point(b);
    const Eigen::Vector3f d = pb - pa;
    const Eigen::Vector3f& na = normal[a];
    const Eigen::Vector3f& nb = normal[b];
    // without normals (near the frame's edge): distance alone
    if (na.isZero() || nb.isZero()) return d.norm() <= tol;
    // off each other's tangent plane by more than the tolerance: a step between surfaces (on
    // a steep face neighbours are far apart, but on its plane)
    if (std::abs(na.dot(d)) > plane_tol || std::abs(nb.dot(d)) > plane_tol) return false;
    if (d.norm() > 3 * tol) return false;
    if (na.dot(nb) >= cos_smooth) return true;
    return -d.dot(na - nb) > 0;  // convex: a ridge of one part
  };
  // core pixels: together with each of their 8 neighbours. Growing regions over core pixels
  // only cuts the bridges, a pixel or two wide, where touching parts meet; the other pixels are
  // then given to the region of a neighbour they belong with
  std::vector<uint8_t> core(n, 0);
  for (int v = 1; v + 1 < h; ++v) {
    for (int u = 1; u + 1 < w; ++u) {
      const size_t i = static_cast<size_t>(v) * w + u;
      if (index[i] < 0) continue;
      bool all = true;
      for (int dv = -1; dv <= 1 && all; ++dv) {
        for (int du = -1; du <= 1 && all; ++du) {
          if (du == 0 && dv == 0) continue;
          all = together(i, static_cast<size_t>(v + dv) * w + (u + du));
        }
      }
      core[i] = all ? 1 : 0;
    }
  }
  UnionFind sets(n);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const size_t i = static_cast<size_t>(v) * w + u;
      if (!core[i]) continue;
      if (u + 1 < w && core[i + 1] && together(i, i + 1)) {
        sets.Join(static_cast<int>(i), static_cast<int>(i + 1));
      }
      const size_t below = i + static_cast<size_t>(w);
      if (v + 1 < h && core[below] && together(i, below)) {
        sets.Join(static_cast<int>(i), static_cast<int>(below));
      }
    }
  }
  // the other pixels join a region they are together with, in up to two rounds (nearest first)
  std::vector<int> region(n, -1);
  for (size_t i = 0; i < n; ++i) {
    if (core[i]) region[i] = sets.Find(static_cast<int>(i));
  }
  for (int round = 0; round < 2; ++round) {
    std::vector<int> next = region;
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        const size_t i = static_cast<size_t>(v) * w + u;
        if (index[i] < 0 || region[i] >= 0) continue;
        float best = std::numeric_limits<float>::max();
        for (int dv = -1; dv <= 1; ++dv) {
          for (int du = -1; du <= 1; ++du) {
            if (u + du < 0 || u + du >= w || v + dv < 0 || v + dv >= h) continue;
            const size_t j = static_cast<size_t>(v + dv) * w + (u + du);
            if (region[j] < 0 || !together(i, j)) continue;
            const float d = (point(i) - point(j)).norm();
            if (d < best) best = d, next[i] = region[j];
          }
        }
      }
    }
    region = std::move(next);
  }
  std::map<int, std::vector<int>> regions;
  for (size_t i = 0; i < n; ++i) {
    if (index[i] >= 0 && region[i] >= 0) regions[region[i]].push_back(index[i]);
  }
  std::vector<Segment> out;
  for (auto& [root, indices] : regions) {
    const int size = static_cast<int>(indices.size());
    if (size < config.min_points || size > config.max_points) continue;
    out.push_back(SegmentOf(cloud_W, std::move(indices), config));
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
