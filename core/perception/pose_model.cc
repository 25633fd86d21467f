// The part's model as pose estimation uses it: surface samples, their lookup grid, the fit of
// points to them, ICP and polishing (core/perception/pose_internal.h). PCL for the KD-tree of
// queries off the grid only.
#include <algorithm>
#include <cmath>

#include <pcl/console/print.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <tbb/parallel_for.h>
#include <flann/flann.hpp>

#include "core/error.h"
#include "core/perception/pose_internal.h"
#include "core/random.h"
#include "core/ray_triangle.h"

namespace binpick::core::internal {

using Eigen::Vector3d;
using Eigen::Vector3f;

struct PoseModel::Tree {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud{new pcl::PointCloud<pcl::PointXYZ>};
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
};

PoseModel::PoseModel(const TriangleMesh& mesh_O, const PoseEstimationConfig& cfg)
    : config(cfg), mesh(mesh_O), bounds(mesh_O.Bounds()), tree_(std::make_unique<Tree>()) {
  // PCL reports runs of its algorithms on poor hypotheses on the console; they are expected
  // here and judged by the error norm instead
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  // the model surface: area-weighted samples
  std::vector<double> cumulative;
  double area = 0;
  for (const Eigen::Vector3i& f : mesh.faces) {
    const Vector3d& a = mesh.vertices[f[0]];
    area += 0.5 * (mesh.vertices[f[1]] - a).cross(mesh.vertices[f[2]] - a).norm();
    cumulative.push_back(area);
  }
  Rng rng(config.seed);
  for (int i = 0; i < config.model_points; ++i) {
    const double r = UniformUnit(rng) * area;
    const auto k = static_cast<size_t>(std::min<std::ptrdiff_t>(
        std::lower_bound(cumulative.begin(), cumulative.end(), r) - cumulative.begin(),
        static_cast<std::ptrdiff_t>(cumulative.size()) - 1));
    const Eigen::Vector3i& f = mesh.faces[k];
    const Vector3d& a = mesh.vertices[f[0]];
    const Vector3d& b = mesh.vertices[f[1]];
    const Vector3d& c = mesh.vertices[f[2]];
    double u = UniformUnit(rng);
    double v = UniformUnit(rng);
    if (u + v > 1) {
      u = 1 - u;
      v = 1 - v;
    }
    const Vector3d p = a + u * (b - a) + v * (c - a);
    sample_normals.push_back((b - a).cross(c - a).normalized().cast<float>());
    samples.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                         static_cast<float>(p.z()));
    tree_->cloud->push_back(
        pcl::PointXYZ(samples.back().x(), samples.back().y(), samples.back().z()));
  }
  tree_->tree.setInputCloud(tree_->cloud);
  BuildGrid();
  FindFaces();
  FindBands();
}

PoseModel::PoseModel(const PoseModel& built, const PoseEstimationConfig& cfg)
    : config(cfg),
      mesh(built.mesh),
      bounds(built.bounds),
      samples(built.samples),
      sample_normals(built.sample_normals),
      faces(built.faces),
      bands(built.bands),
      tree_(std::make_unique<Tree>()),
      grid_lo_(built.grid_lo_),
      grid_n_(built.grid_n_),
      grid_(built.grid_),
      near_begin_(built.near_begin_),
      near_count_(built.near_count_),
      near_(built.near_) {
  *tree_->cloud = *built.tree_->cloud;
  tree_->tree.setInputCloud(tree_->cloud);
}

PoseModel::PoseModel(const TriangleMesh& mesh_O, const PoseEstimationConfig& cfg, ByteReader& saved)
    : config(cfg), mesh(mesh_O), bounds(mesh_O.Bounds()), tree_(std::make_unique<Tree>()) {
  samples = GetVector<Vector3f>(saved, "the model samples");
  sample_normals = GetVector<Vector3f>(saved, "the sample normals");
  faces = GetVector<Face>(saved, "the faces");
  bands = GetVector<Band>(saved, "the bands");
  grid_lo_ = saved.Get<Vector3f>("the grid's corner");
  grid_n_ = saved.Get<Eigen::Vector3i>("the grid's size");
  grid_ = GetVector<int32_t>(saved, "the grid");
  near_begin_ = GetVector<uint32_t>(saved, "the grid's candidates");
  near_count_ = GetVector<uint8_t>(saved, "the grid's candidates");
  near_ = GetVector<int32_t>(saved, "the grid's candidates");
  // what Nearest indexes by must fit together: a corrupt file is an error, never a bad read
  const auto n = static_cast<int64_t>(samples.size());
  bool fits = n > 0 && sample_normals.size() == samples.size() && grid_n_.minCoeff() >= 3 &&
              grid_n_.maxCoeff() <= 100000;  // then the product below fits in 64 bits
  fits = fits &&
         static_cast<int64_t>(grid_.size()) == int64_t{grid_n_.x()} * grid_n_.y() * grid_n_.z() &&
         near_begin_.size() == grid_.size() && near_count_.size() == grid_.size();
  for (size_t c = 0; fits && c < near_begin_.size(); ++c) {
    fits = uint64_t{near_begin_[c]} + near_count_[c] <= near_.size();
  }
  for (const int32_t k : near_) fits = fits && k >= 0 && k < n;
  if (!fits) throw ModelFormatError("view database: its model's grid does not fit its samples");
  for (const Vector3f& p : samples) tree_->cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
  tree_->tree.setInputCloud(tree_->cloud);
}

void PoseModel::Save(ByteWriter& out) const {
  PutVector(out, samples);
  PutVector(out, sample_normals);
  PutVector(out, faces);
  PutVector(out, bands);
  out.Put(grid_lo_);
  out.Put(grid_n_);
  PutVector(out, grid_);
  PutVector(out, near_begin_);
  PutVector(out, near_count_);
  PutVector(out, near_);
}

PoseModel::~PoseModel() = default;

std::pair<int, float> PoseModel::NearestByTree(const Vector3f& p_O) const {
  if (!p_O.allFinite()) return {-1, std::numeric_limits<float>::infinity()};
  const pcl::PointXYZ q(p_O.x(), p_O.y(), p_O.z());
  pcl::Indices idx(1);
  std::vector<float> d2(1);
  if (tree_->tree.nearestKSearch(q, 1, idx, d2) < 1) {
    return {-1, std::numeric_limits<float>::infinity()};
  }
  return {idx[0], d2[0]};
}

void PoseModel::BuildGrid() {
  grid_lo_ = bounds.lo.cast<float>() - Vector3f::Constant(kGridMargin);
  const Vector3f size = (bounds.hi - bounds.lo).cast<float>() + Vector3f::Constant(2 * kGridMargin);
  for (int a = 0; a < 3; ++a) grid_n_[a] = static_cast<int>(std::ceil(size[a] / kGridCell)) + 1;
  grid_.assign(static_cast<size_t>(grid_n_.prod()), -1);
  // each cell's nearest sample, a slice of cells to a query: the KD-tree PCL builds (leaf size
  // 15, exact search), without the OpenMP region PCL opens for each single query (1.3 s of CPU
  // of every process's start)
  const flann::Matrix<float> points(const_cast<float*>(samples.front().data()), samples.size(), 3);
  flann::Index<flann::L2_Simple<float>> index(points, flann::KDTreeSingleIndexParams(15));
  index.buildIndex();
  const flann::SearchParams params(-1, 0.0f);
  tbb::parallel_for(0, grid_n_.z(), [&](int z) {
    const auto slice = static_cast<size_t>(grid_n_.x()) * static_cast<size_t>(grid_n_.y());
    std::vector<float> centres(3 * slice);
    for (int y = 0; y < grid_n_.y(); ++y) {
      for (int x = 0; x < grid_n_.x(); ++x) {
        const Vector3f c = grid_lo_ + kGridCell * Vector3f(x + 0.5f, y + 0.5f, z + 0.5f);
        std::copy(c.data(), c.data() + 3,
                  centres.begin() + 3 * (static_cast<std::ptrdiff_t>(y) * grid_n_.x() + x));
      }
    }
    std::vector<size_t> nearest(slice);
    std::vector<float> d2(slice);
    flann::Matrix<size_t> nearest_m(nearest.data(), slice, 1);
    flann::Matrix<float> d2_m(d2.data(), slice, 1);
    index.knnSearch(flann::Matrix<float>(centres.data(), slice, 3), nearest_m, d2_m, 1, params);
    for (size_t i = 0; i < slice; ++i)
      grid_[static_cast<size_t>(z) * slice + i] = static_cast<int32_t>(nearest[i]);
  });
  // per inner cell, the distinct samples of its cell and the 26 around it, in the order a
  // query met them when it looked at all 27
  near_begin_.assign(grid_.size(), 0);
  near_count_.assign(grid_.size(), 0);
  near_.clear();
  for (int z = 1; z < grid_n_.z() - 1; ++z) {
    for (int y = 1; y < grid_n_.y() - 1; ++y) {
      for (int x = 1; x < grid_n_.x() - 1; ++x) {
        const size_t cell = static_cast<size_t>((z * grid_n_.y() + y) * grid_n_.x() + x);
        const size_t first = near_.size();
        near_begin_[cell] = static_cast<uint32_t>(first);
        for (int dz = -1; dz <= 1; ++dz) {
          for (int dy = -1; dy <= 1; ++dy) {
            for (int dx = -1; dx <= 1; ++dx) {
              const int32_t k = grid_[static_cast<size_t>(
                  ((z + dz) * grid_n_.y() + y + dy) * grid_n_.x() + x + dx)];
              if (std::find(near_.begin() + static_cast<std::ptrdiff_t>(first), near_.end(), k) ==
                  near_.end()) {
                near_.push_back(k);
              }
            }
          }
        }
        near_count_[cell] = static_cast<uint8_t>(near_.size() - first);
      }
    }
  }
}

std::optional<Vector3d> PoseModel::MidPointUnder(const Vector3f& p_O) const {
  const auto [k, d2] = Nearest(p_O);
  if (k < 0) return std::nullopt;
  const Vector3d n = sample_normals[static_cast<size_t>(k)].cast<double>();
  const Vector3d from = samples[static_cast<size_t>(k)].cast<double>() - 1e-5 * n;
  double nearest = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3i& f : mesh.faces) {  // the ray along −n
    const Vector3d& a = mesh.vertices[static_cast<size_t>(f[0])];
    const double t = RayTriangle(from, -n, a, mesh.vertices[static_cast<size_t>(f[1])] - a,
                                 mesh.vertices[static_cast<size_t>(f[2])] - a);
    if (t > 1e-6) nearest = std::min(nearest, t);
  }
  if (!std::isfinite(nearest)) return std::nullopt;
  return from - 0.5 * nearest * n;
}

double PoseModel::Outside(const Pose& X_WO) const {
  if (!config.container_W) return 0;
  const Box& c = *config.container_W;
  double worst = 0;
  for (const Vector3d& v : mesh.vertices) {
    const Vector3d w = X_WO * v;
    worst = std::max(worst, c.lo.z() - w.z());  // through the floor
    if (w.z() < c.hi.z()) {                     // through a wall (above them, anywhere)
      worst =
          std::max({worst, c.lo.x() - w.x(), w.x() - c.hi.x(), c.lo.y() - w.y(), w.y() - c.hi.y()});
    }
  }
  return worst;
}

std::pair<double, double> PoseModel::Fit(std::span<const Vector3f> points,
                                         const Eigen::Isometry3f& X_OP) const {
  double sum = 0;
  int inliers = 0;
  for (const Vector3f& p : points) {
    const float d2 = NearestSq(X_OP * p);
    sum += d2;
    inliers += d2 <= kInlierRadius * kInlierRadius;
  }
  const auto n = static_cast<double>(std::max<size_t>(1, points.size()));
  return {std::sqrt(sum / n), inliers / n};
}

Pose PoseModel::Icp(Pose X_OC, std::span<const Vector3f> points_C, double distance,
                    int iterations) const {
  BINPICK_DEMAND(distance <= kGridMargin - kGridCell);  // correspondences on the grid
  Eigen::Matrix3Xf from(3, static_cast<Eigen::Index>(points_C.size()));
  Eigen::Matrix3Xf to(3, static_cast<Eigen::Index>(points_C.size()));
  const auto max_d2 = static_cast<float>(distance * distance);
  for (int it = 0; it < iterations; ++it) {
    const Eigen::Isometry3f X = X_OC.cast<float>();
    Eigen::Index n = 0;
    for (const Vector3f& p_C : points_C) {
      const Vector3f p = X * p_C;
      const auto [k, d2] = Nearest(p, false);  // distance <= 10 mm: on the grid
      if (k < 0 || d2 > max_d2) continue;
      from.col(n) = p;
      to.col(n) = samples[static_cast<size_t>(k)];
      ++n;
    }
    if (n < 6) break;
    const Eigen::Matrix4d T =
        Eigen::umeyama(from.leftCols(n), to.leftCols(n), false).cast<double>();
    if (!T.allFinite()) break;  // degenerate correspondences: keep the pose before
    Pose step = Pose::Identity();
    step.matrix() = T;
    X_OC = step * X_OC;
    if (step.translation().norm() < 1e-6 && Eigen::AngleAxisd(step.linear()).angle() < 1e-6) {
      break;
    }
  }
  return X_OC;
}
Pose PoseModel::Align(Pose X_OC, std::span<const Vector3f> points_C,
                      std::span<const double> stages) const {
  for (const double corr : stages) X_OC = Icp(X_OC, points_C, corr, config.icp_iterations);
  return X_OC;
}

Pose PoseModel::Polish(const DepthImage& frame, Pose X_WO) const {
  auto score = [&](const Pose& X) {
    return Explain(mesh, bounds, config, frame, X, 1.0, false).SoftScore(config.through_weight);
  };
  double best = score(X_WO);
  const Vector3d c = 0.5 * (bounds.lo + bounds.hi);
  for (const double step : {0.001, 0.0005, 0.00025}) {
    const double turn = step / 0.03;
    for (int round = 0; round < kPolishRounds; ++round) {
      bool moved = false;
      int moved_along = -1;
      for (int d = 0; d < 12; ++d) {
        if (d % 2 == 1 && moved_along == d - 1) continue;  // the other way went up
        const int axis = (d / 2) % 3;
        const double sign = d % 2 == 0 ? 1.0 : -1.0;
        if (d >= 6 && OnSymmetryAxis(axis)) continue;  // such turns change nothing
        Pose delta = Pose::Identity();
        if (d < 6) {
          delta.translation()[axis] = sign * step;
        } else {
          delta = TurnAbout(Vector3d::Unit(axis), sign * turn, c);
        }
        const Pose X = X_WO * delta;
        const double s = score(X);
        if (s > best) {
          best = s;
          X_WO = X;
          moved = true;
          moved_along = d;
        }
      }
      if (!moved) break;
    }
  }
  return X_WO;
}

}  // namespace binpick::core::internal
