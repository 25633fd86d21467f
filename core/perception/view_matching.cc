// The view database's descriptors and the coarse hypotheses' rolls: normals and CVFH on PCL,
// the camera roll histogram (CRH) of our own (core/perception/pose_internal.h).
#include <algorithm>
#include <cmath>
#include <numeric>

#include <pcl/features/cvfh.h>
#include <pcl/features/normal_3d.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <Eigen/Eigenvalues>

#include "core/perception/pose_internal.h"

namespace binpick::core::internal {

using Eigen::Vector3d;
using Eigen::Vector3f;
using CloudXyz = pcl::PointCloud<pcl::PointXYZ>;

namespace {

CloudXyz::Ptr ToPcl(std::span<const Vector3f> points, const Eigen::Isometry3f& X_CW) {
  CloudXyz::Ptr cloud(new CloudXyz);
  cloud->reserve(points.size());
  for (const Vector3f& p : points) {
    const Vector3f q = X_CW * p;
    cloud->push_back(pcl::PointXYZ(q.x(), q.y(), q.z()));
  }
  return cloud;
}

// The fixed in-plane reference of the plane perpendicular to the ray through `centroid`.
std::pair<Vector3d, Vector3d> RollReference(const Vector3f& centroid) {
  const Vector3d a = centroid.cast<double>().normalized();
  const Vector3d ref = (Vector3d::UnitX() - a.x() * a).normalized();
  return {ref, a.cross(ref)};
}

}  // namespace

std::optional<Described> Describe(std::span<const Vector3f> points_W, const Eigen::Isometry3f& X_CW,
                                  const PoseEstimationConfig& config) {
  // a CVFH cluster needs this many points, and so does a descriptor
  constexpr int kMinPoints = 30, kMinClusterPoints = 20;
  const CloudXyz::Ptr raw = ToPcl(points_W, X_CW);
  CloudXyz::Ptr down(new CloudXyz);
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(raw);
  const auto leaf = static_cast<float>(config.voxel);
  grid.setLeafSize(leaf, leaf, leaf);
  grid.filter(*down);
  if (down->size() < kMinPoints) return std::nullopt;

  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  pcl::PointCloud<pcl::Normal> all_normals;
  ne.setInputCloud(down);
  ne.setSearchMethod(tree);
  ne.setRadiusSearch(config.normal_radius);
  ne.setViewPoint(0, 0, 0);
  ne.compute(all_normals);
  // points without a normal (isolated) are dropped from both clouds
  CloudXyz::Ptr points(new CloudXyz);
  pcl::PointCloud<pcl::Normal>::Ptr normals(new pcl::PointCloud<pcl::Normal>);
  for (size_t i = 0; i < down->size(); ++i) {
    const pcl::Normal& n = all_normals[i];
    if (!std::isfinite(n.normal_x) || !std::isfinite(n.normal_y) || !std::isfinite(n.normal_z)) {
      continue;
    }
    points->push_back((*down)[i]);
    normals->push_back(n);
  }
  if (points->size() < kMinPoints) return std::nullopt;

  Described out;
  pcl::CVFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::VFHSignature308> cvfh;
  cvfh.setInputCloud(points);
  cvfh.setInputNormals(normals);
  cvfh.setSearchMethod(tree);
  tree->setInputCloud(points);
  cvfh.setEPSAngleThreshold(static_cast<float>(config.cvfh_angle));
  cvfh.setCurvatureThreshold(1.0f);
  cvfh.setClusterTolerance(static_cast<float>(config.cvfh_cluster_tolerance));
  cvfh.setMinPoints(kMinClusterPoints);
  cvfh.setNormalizeBins(false);
  pcl::PointCloud<pcl::VFHSignature308> descriptors;
  cvfh.compute(descriptors);
  for (const pcl::VFHSignature308& d : descriptors) {
    std::array<float, 308> h{};
    std::copy(std::begin(d.histogram), std::end(d.histogram), h.begin());
    out.cvfh.push_back(h);
  }
  if (out.cvfh.empty()) return std::nullopt;

  Eigen::Vector4f c4;
  pcl::compute3DCentroid(*points, c4);
  out.centroid = c4.head<3>();
  out.points.reserve(points->size());
  out.normals.reserve(normals->size());
  for (const pcl::PointXYZ& p : *points) out.points.emplace_back(p.x, p.y, p.z);
  for (const pcl::Normal& n : *normals)
    out.normals.emplace_back(n.normal_x, n.normal_y, n.normal_z);
  return out;
}

float L1(const std::array<float, 308>& a, const std::array<float, 308>& b) {
  float s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += std::abs(a[i] - b[i]);
  return s;
}

Pose AlignDirections(const Vector3f& from, const Vector3f& to) {
  Pose R = Pose::Identity();
  R.linear() =
      Eigen::Quaterniond::FromTwoVectors(from.cast<double>(), to.cast<double>()).toRotationMatrix();
  return R;
}

Pose TurnAbout(const Vector3d& direction, double angle, const Vector3d& centre) {
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(angle, direction).toRotationMatrix();
  T.translation() = centre - T.linear() * centre;
  return T;
}

Pose RollAbout(const Vector3f& centroid, double phi) {
  const Vector3d c = centroid.cast<double>();
  Pose R = Pose::Identity();
  R.linear() = Eigen::AngleAxisd(phi, c.normalized()).toRotationMatrix();
  return R;
}

double PrincipalAngle(std::span<const Vector3f> points, const Pose& X, const Vector3f& centroid) {
  const auto [ref, ref2] = RollReference(centroid);
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  std::vector<Eigen::Vector2d> q;
  q.reserve(points.size());
  for (const Vector3f& p : points) {
    const Vector3d v = X * p.cast<double>();
    q.emplace_back(v.dot(ref), v.dot(ref2));
    mean += q.back();
  }
  mean /= static_cast<double>(std::max<size_t>(1, q.size()));
  for (const auto& v : q) cov += (v - mean) * (v - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  const Eigen::Vector2d major = eig.eigenvectors().col(1);
  return std::atan2(major.y(), major.x());
}

// (PCL's CRHAlignment reads uninitialised memory in its peak search, measured with valgrind:
// its rolls changed from call to call, so the correlation is done here.)
std::array<double, kRollBins> RollHistogram(std::span<const Vector3f> normals, const Pose& X,
                                            const Vector3f& centroid) {
  const auto [ref, ref2] = RollReference(centroid);
  std::array<double, kRollBins> h{};
  for (const Vector3f& n0 : normals) {
    const Vector3d n = X.linear() * n0.cast<double>();
    const double x = n.dot(ref), y = n.dot(ref2);
    const double w = std::hypot(x, y);
    if (w < 1e-6) continue;
    double t = std::atan2(y, x);
    if (t < 0) t += 2 * M_PI;
    const int bin = std::min(kRollBins - 1, static_cast<int>(t / (2 * M_PI) * kRollBins));
    h[static_cast<size_t>(bin)] += w;
  }
  return h;
}

std::vector<double> RollPeaks(const std::array<double, kRollBins>& scene,
                              const std::array<double, kRollBins>& view) {
  constexpr double kPeakFraction = 0.8;
  constexpr size_t kMaxPeaks = 5;
  constexpr int kPeakSpacing = 5;  // [bins]
  std::array<double, kRollBins> c{};
  for (int k = 0; k < kRollBins; ++k) {
    for (int i = 0; i < kRollBins; ++i) {
      c[static_cast<size_t>(k)] += scene[static_cast<size_t>(i)] *
                                   view[static_cast<size_t>((i - k + kRollBins) % kRollBins)];
    }
  }
  std::vector<int> order(kRollBins);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return c[static_cast<size_t>(a)] > c[static_cast<size_t>(b)];
  });
  std::vector<double> peaks;
  std::vector<int> taken;
  const double top = c[static_cast<size_t>(order[0])];
  if (top <= 0) return peaks;
  for (const int k : order) {
    if (c[static_cast<size_t>(k)] < kPeakFraction * top || peaks.size() >= kMaxPeaks) break;
    bool apart = true;
    for (const int t : taken) {
      const int d = std::abs(t - k);
      if (std::min(d, kRollBins - d) < kPeakSpacing) apart = false;
    }
    if (!apart) continue;
    taken.push_back(k);
    peaks.push_back((k + 0.5) * 2 * M_PI / kRollBins);
  }
  return peaks;
}

std::vector<Vector3f> EvenlySpread(const std::vector<Vector3f>& points, int n) {
  if (static_cast<int>(points.size()) <= n) return points;
  std::vector<Vector3f> out;
  out.reserve(static_cast<size_t>(n));
  const double step = static_cast<double>(points.size()) / n;
  for (int i = 0; i < n; ++i) out.push_back(points[static_cast<size_t>(i * step)]);
  return out;
}

}  // namespace binpick::core::internal
