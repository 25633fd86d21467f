#include "core/perception/pose_estimation.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <tuple>
#include <utility>

#include <pcl/console/print.h>
#include <pcl/features/cvfh.h>
#include <pcl/features/normal_3d.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>
#include <pcl/search/kdtree.h>
#include <tbb/parallel_for.h>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "core/depth_sensor.h"
#include "core/error.h"
#include "core/random.h"

namespace binpick::core {

using Eigen::Vector3d;
using Eigen::Vector3f;
using CloudXyz = pcl::PointCloud<pcl::PointXYZ>;

void PoseEstimationConfig::Validate() const {
  BINPICK_THROW_UNLESS(
      sphere_subdivisions >= 0 && sphere_subdivisions <= 4,
      "pose estimation sphere_subdivisions " << sphere_subdivisions << " must be in [0, 4]");
  BINPICK_THROW_UNLESS(view_distance > 0.1 && view_distance < 3, "pose estimation view_distance "
                                                                     << view_distance
                                                                     << " must be in (0.1, 3) m");
  BINPICK_THROW_UNLESS(voxel > 0 && voxel < 0.02,
                       "pose estimation voxel " << voxel << " must be in (0, 0.02) m");
  BINPICK_THROW_UNLESS(normal_radius > voxel, "pose estimation normal_radius "
                                                  << normal_radius << " must exceed voxel "
                                                  << voxel);
  BINPICK_THROW_UNLESS(cvfh_angle > 0 && cvfh_angle < 1.6,
                       "pose estimation cvfh_angle " << cvfh_angle << " must be in (0, 1.6) rad");
  BINPICK_THROW_UNLESS(cvfh_cluster_tolerance > 0, "pose estimation cvfh_cluster_tolerance "
                                                       << cvfh_cluster_tolerance << " must be > 0");
  BINPICK_THROW_UNLESS(nearest_views >= 1,
                       "pose estimation nearest_views " << nearest_views << " must be >= 1");
  BINPICK_THROW_UNLESS(refined >= 1, "pose estimation refined " << refined << " must be >= 1");
  BINPICK_THROW_UNLESS(icp_iterations >= 1,
                       "pose estimation icp_iterations " << icp_iterations << " must be >= 1");
  BINPICK_THROW_UNLESS(model_points >= 100,
                       "pose estimation model_points " << model_points << " must be >= 100");
  BINPICK_THROW_UNLESS(max_error > 0, "pose estimation max_error " << max_error << " must be > 0");
}

PoseError ComparePoses(const Pose& X_WO_estimate, const Pose& X_WO_true,
                       const PartSymmetry& symmetry) {
  PoseError e;
  if (symmetry.axis_O) {
    const Vector3d a = symmetry.axis_O->normalized();
    const Vector3d p_est = X_WO_estimate * symmetry.point_O;
    const Vector3d p_true = X_WO_true * symmetry.point_O;
    e.translation = (p_est - p_true).norm();
    const double c = (X_WO_estimate.linear() * a).dot(X_WO_true.linear() * a);
    e.rotation = std::acos(std::clamp(c, -1.0, 1.0));
  } else {
    e.translation = (X_WO_estimate.translation() - X_WO_true.translation()).norm();
    const Eigen::AngleAxisd d(X_WO_estimate.linear().transpose() * X_WO_true.linear());
    e.rotation = std::abs(d.angle());
  }
  return e;
}

std::vector<Vector3d> TessellatedSphere(int subdivisions) {
  BINPICK_THROW_UNLESS(subdivisions >= 0 && subdivisions <= 6,
                       "TessellatedSphere subdivisions " << subdivisions << " must be in [0, 6]");
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                             {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                             {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (Vector3d& p : v) p.normalize();
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      const auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return mid[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<Eigen::Vector3i> next;
    for (const Eigen::Vector3i& tri : f) {
      const int ab = midpoint(tri[0], tri[1]);
      const int bc = midpoint(tri[1], tri[2]);
      const int ca = midpoint(tri[2], tri[0]);
      next.emplace_back(tri[0], ab, ca);
      next.emplace_back(tri[1], bc, ab);
      next.emplace_back(tri[2], ca, bc);
      next.emplace_back(ab, bc, ca);
    }
    f = std::move(next);
  }
  return v;
}

namespace {

// What matching needs of one cloud (a rendered view or a scene segment), in the camera frame.
struct Described {
  CloudXyz::Ptr points{new CloudXyz};  // downsampled, in C
  pcl::PointCloud<pcl::Normal>::Ptr normals{new pcl::PointCloud<pcl::Normal>};
  std::vector<std::array<float, 308>> cvfh;            // one per smooth cluster
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();  // in C
};

CloudXyz::Ptr ToPcl(std::span<const Vector3f> points, const Eigen::Isometry3f& X_CW) {
  CloudXyz::Ptr cloud(new CloudXyz);
  cloud->reserve(points.size());
  for (const Vector3f& p : points) {
    const Vector3f q = X_CW * p;
    cloud->push_back(pcl::PointXYZ(q.x(), q.y(), q.z()));
  }
  return cloud;
}

// Downsamples, estimates normals (towards the camera at the origin), CVFH and CRH. false when
// too few points remain for a descriptor.
bool Describe(const CloudXyz::Ptr& raw, const PoseEstimationConfig& config, Described* out) {
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(raw);
  const auto leaf = static_cast<float>(config.voxel);
  grid.setLeafSize(leaf, leaf, leaf);
  grid.filter(*out->points);
  if (out->points->size() < 30) return false;

  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setInputCloud(out->points);
  ne.setSearchMethod(tree);
  ne.setRadiusSearch(config.normal_radius);
  ne.setViewPoint(0, 0, 0);
  ne.compute(*out->normals);
  // points without a normal (isolated) are dropped from both clouds
  CloudXyz::Ptr points(new CloudXyz);
  pcl::PointCloud<pcl::Normal>::Ptr normals(new pcl::PointCloud<pcl::Normal>);
  for (size_t i = 0; i < out->points->size(); ++i) {
    const pcl::Normal& n = (*out->normals)[i];
    if (!std::isfinite(n.normal_x) || !std::isfinite(n.normal_y) || !std::isfinite(n.normal_z)) {
      continue;
    }
    points->push_back((*out->points)[i]);
    normals->push_back(n);
  }
  if (points->size() < 30) return false;
  out->points = points;
  out->normals = normals;

  pcl::CVFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::VFHSignature308> cvfh;
  cvfh.setInputCloud(out->points);
  cvfh.setInputNormals(out->normals);
  cvfh.setSearchMethod(tree);
  tree->setInputCloud(out->points);
  cvfh.setEPSAngleThreshold(static_cast<float>(config.cvfh_angle));
  cvfh.setCurvatureThreshold(1.0f);
  cvfh.setClusterTolerance(static_cast<float>(config.cvfh_cluster_tolerance));
  cvfh.setMinPoints(20);
  cvfh.setNormalizeBins(false);
  pcl::PointCloud<pcl::VFHSignature308> descriptors;
  cvfh.compute(descriptors);
  for (const pcl::VFHSignature308& d : descriptors) {
    std::array<float, 308> h{};
    std::copy(std::begin(d.histogram), std::end(d.histogram), h.begin());
    out->cvfh.push_back(h);
  }
  if (out->cvfh.empty()) return false;

  Eigen::Vector4f c4;
  pcl::compute3DCentroid(*out->points, c4);
  out->centroid = c4.head<3>();
  return true;
}

// The rotation about the camera's origin taking direction `from` onto direction `to`.
Pose AlignDirections(const Eigen::Vector3f& from, const Eigen::Vector3f& to) {
  Pose R = Pose::Identity();
  R.linear() =
      Eigen::Quaterniond::FromTwoVectors(from.cast<double>(), to.cast<double>()).toRotationMatrix();
  return R;
}

// A rotation by `phi` about the ray through `centroid`, then nothing else: the centroid stays.
Pose RollAbout(const Eigen::Vector3f& centroid, double phi) {
  const Vector3d c = centroid.cast<double>();
  Pose R = Pose::Identity();
  R.linear() = Eigen::AngleAxisd(phi, c.normalized()).toRotationMatrix();
  return R;
}

// The angle of the points' principal axis (after X) in the plane perpendicular to the ray
// through `centroid`, measured from a fixed in-plane reference [rad].
double PrincipalAngle(const CloudXyz& points, const Pose& X, const Eigen::Vector3f& centroid) {
  const Vector3d a = centroid.cast<double>().normalized();
  const Vector3d ref = (Vector3d::UnitX() - a.x() * a).normalized();
  const Vector3d ref2 = a.cross(ref);
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  std::vector<Eigen::Vector2d> q;
  q.reserve(points.size());
  for (const pcl::PointXYZ& p : points) {
    const Vector3d v = X * Vector3d(p.x, p.y, p.z);
    q.emplace_back(v.dot(ref), v.dot(ref2));
    mean += q.back();
  }
  mean /= static_cast<double>(std::max<size_t>(1, q.size()));
  for (const auto& v : q) cov += (v - mean) * (v - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  const Eigen::Vector2d major = eig.eigenvectors().col(1);
  return std::atan2(major.y(), major.x());
}

// The camera roll histogram of Aldoma et al. (CRH, ICCV 2011 3dRR): the normals (after X)
// projected onto the plane perpendicular to the ray through `centroid`, binned by their angle
// from the fixed in-plane reference of PrincipalAngle, weighted by their in-plane length.
// (PCL's CRHAlignment reads uninitialised memory in its peak search, measured with valgrind:
// its rolls changed from call to call, so the correlation is done here.)
constexpr int kRollBins = 90;
std::array<double, kRollBins> RollHistogram(const pcl::PointCloud<pcl::Normal>& normals,
                                            const Pose& X, const Eigen::Vector3f& centroid) {
  const Vector3d a = centroid.cast<double>().normalized();
  const Vector3d ref = (Vector3d::UnitX() - a.x() * a).normalized();
  const Vector3d ref2 = a.cross(ref);
  std::array<double, kRollBins> h{};
  for (const pcl::Normal& n0 : normals) {
    const Vector3d n = X.linear() * Vector3d(n0.normal_x, n0.normal_y, n0.normal_z);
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

// The rolls [rad] that carry `view` onto `scene`: the peaks of their circular correlation at
// least 0.8 of the highest, at most 5, at least 5 bins apart.
std::vector<double> RollPeaks(const std::array<double, kRollBins>& scene,
                              const std::array<double, kRollBins>& view) {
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
    if (c[static_cast<size_t>(k)] < 0.8 * top || peaks.size() >= 5) break;
    bool apart = true;
    for (const int t : taken) {
      const int d = std::abs(t - k);
      if (std::min(d, kRollBins - d) < 5) apart = false;
    }
    if (!apart) continue;
    taken.push_back(k);
    peaks.push_back((k + 0.5) * 2 * M_PI / kRollBins);
  }
  return peaks;
}

// About `n` of the points, evenly spread through their order (all of them when fewer).
std::vector<Vector3f> EvenlySpread(const std::vector<Vector3f>& points, int n) {
  if (static_cast<int>(points.size()) <= n) return points;
  std::vector<Vector3f> out;
  out.reserve(static_cast<size_t>(n));
  const double step = static_cast<double>(points.size()) / n;
  for (int i = 0; i < n; ++i) out.push_back(points[static_cast<size_t>(i * step)]);
  return out;
}

// the fraction of the model's pixels, rendered at X_WO into the segment's region of the
// frame, where the camera saw more than see_through behind the model's surface
double Violations(const TriangleMesh& mesh, const PoseEstimationConfig& cfg,
                  const DepthImage& image, const Pose& X_WO, std::span<const Vector3f> seen_W) {
  const PinholeCamera& cam = image.camera;
  const Eigen::Isometry3d X_CW_d = image.X_WC.inverse();
  double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
  for (const Vector3f& p : seen_W) {
    const Vector3d q = X_CW_d * p.cast<double>();
    const double u = cam.fx * q.x() / q.z() + cam.cx, v = cam.fy * q.y() / q.z() + cam.cy;
    u0 = std::min(u0, u);
    u1 = std::max(u1, u);
    v0 = std::min(v0, v);
    v1 = std::max(v1, v);
  }
  const int margin = 25;  // px: room for parts of the model the segment does not show
  const int iu0 = std::clamp(static_cast<int>(std::floor(u0)) - margin, 0, cam.width - 1);
  const int iv0 = std::clamp(static_cast<int>(std::floor(v0)) - margin, 0, cam.height - 1);
  const int iu1 = std::clamp(static_cast<int>(std::ceil(u1)) + margin, 0, cam.width - 1);
  const int iv1 = std::clamp(static_cast<int>(std::ceil(v1)) + margin, 0, cam.height - 1);
  DepthSensorModel roi;
  roi.camera = cam;
  roi.camera.width = iu1 - iu0 + 1;
  roi.camera.height = iv1 - iv0 + 1;
  roi.camera.cx = cam.cx - iu0;
  roi.camera.cy = cam.cy - iv0;
  roi.depth_unit = image.depth_unit;
  const PlacedMesh placed{&mesh, X_WO, 0};
  const DepthFrame model = RenderDepth(roi, image.X_WC, {&placed, 1}, nullptr);
  int seen = 0, through = 0;
  for (int v = 0; v < roi.camera.height; ++v) {
    for (int u = 0; u < roi.camera.width; ++u) {
      const uint16_t zm = model.image.depth[static_cast<size_t>(v * roi.camera.width + u)];
      if (zm == 0) continue;
      ++seen;
      const uint16_t zo = image.depth[static_cast<size_t>((v + iv0) * cam.width + u + iu0)];
      if (zo != 0 && (zo - zm) * image.depth_unit > cfg.see_through) ++through;
    }
  }
  return seen > 0 ? through / static_cast<double>(seen) : 1.0;
}

float L1(const std::array<float, 308>& a, const std::array<float, 308>& b) {
  float s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += std::abs(a[i] - b[i]);
  return s;
}

}  // namespace

struct PoseEstimator::Impl {
  PoseEstimationConfig config;
  TriangleMesh mesh;
  struct View {
    Pose X_CO;  // the model in the view's camera frame
    Described described;
  };
  std::vector<View> views;
  CloudXyz::Ptr model_xyz{new CloudXyz};  // samples of the model surface in O (ICP's target)
  pcl::KdTreeFLANN<pcl::PointXYZ> model_tree;

  // the RMS distance of the points (moved by X_OP into O) to the model surface [m], and the
  // fraction of them within 3 mm of it
  std::pair<double, double> Fit(std::span<const Vector3f> points,
                                const Eigen::Isometry3f& X_OP) const {
    double sum = 0;
    int inliers = 0;
    for (const Vector3f& p : points) {
      const float d2 = NearestSq(X_OP * p);
      sum += d2;
      inliers += d2 <= 0.003f * 0.003f;
    }
    const auto n = static_cast<double>(std::max<size_t>(1, points.size()));
    return {std::sqrt(sum / n), inliers / n};
  }

  // squared distance of p_O to the nearest model sample
  float NearestSq(const Vector3f& p_O) const {
    const pcl::PointXYZ q(p_O.x(), p_O.y(), p_O.z());
    pcl::Indices idx(1);
    std::vector<float> d2(1);
    model_tree.nearestKSearch(q, 1, idx, d2);
    return d2[0];
  }
};

PoseEstimator::PoseEstimator(const TriangleMesh& mesh_O, const PoseEstimationConfig& config)
    : impl_(std::make_unique<Impl>()) {
  config.Validate();
  // PCL reports ICP runs without enough correspondences on the console; they are expected
  // here (poor hypotheses) and judged by the error norm instead
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  BINPICK_THROW_UNLESS(!mesh_O.faces.empty(), "PoseEstimator: the mesh has no faces");
  mesh_O.Validate();
  Impl& m = *impl_;
  m.config = config;
  m.mesh = mesh_O;

  // the model surface: area-weighted samples
  std::vector<double> cumulative;
  double area = 0;
  for (const Eigen::Vector3i& f : mesh_O.faces) {
    const Vector3d& a = mesh_O.vertices[f[0]];
    area += 0.5 * (mesh_O.vertices[f[1]] - a).cross(mesh_O.vertices[f[2]] - a).norm();
    cumulative.push_back(area);
  }
  Rng rng(config.seed);
  for (int i = 0; i < config.model_points; ++i) {
    const double r = UniformUnit(rng) * area;
    const auto k = static_cast<size_t>(std::min<std::ptrdiff_t>(
        std::lower_bound(cumulative.begin(), cumulative.end(), r) - cumulative.begin(),
        static_cast<std::ptrdiff_t>(cumulative.size()) - 1));
    const Eigen::Vector3i& f = mesh_O.faces[k];
    const Vector3d& a = mesh_O.vertices[f[0]];
    const Vector3d& b = mesh_O.vertices[f[1]];
    const Vector3d& c = mesh_O.vertices[f[2]];
    double u = UniformUnit(rng);
    double v = UniformUnit(rng);
    if (u + v > 1) {
      u = 1 - u;
      v = 1 - v;
    }
    const Vector3d p = a + u * (b - a) + v * (c - a);
    m.model_xyz->push_back(
        pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())));
  }
  m.model_tree.setInputCloud(m.model_xyz);

  // the views: an exact (noise-free, 1 mm quantised) sensor looking at the part's centre
  const Box bounds = mesh_O.Bounds();
  const Vector3d centre = 0.5 * (bounds.lo + bounds.hi);
  DepthSensorModel sensor;
  sensor.camera.width = 200;
  sensor.camera.height = 200;
  sensor.camera.cx = 99.5;
  sensor.camera.cy = 99.5;
  const PlacedMesh placed{&m.mesh, Pose::Identity(), 0};
  const std::vector<Vector3d> directions = TessellatedSphere(config.sphere_subdivisions);
  std::vector<std::optional<Impl::View>> views(directions.size());
  tbb::parallel_for(size_t{0}, directions.size(), [&](size_t i) {
    const Vector3d& dir = directions[i];
    const Vector3d z = -dir;
    const Vector3d helper = std::abs(z.z()) < 0.9 ? Vector3d::UnitZ() : Vector3d::UnitX();
    const Vector3d x = helper.cross(z).normalized();
    const Vector3d y = z.cross(x);
    Pose X_OC = Pose::Identity();
    X_OC.linear().col(0) = x;
    X_OC.linear().col(1) = y;
    X_OC.linear().col(2) = z;
    X_OC.translation() = centre + config.view_distance * dir;
    const DepthFrame frame = RenderDepth(sensor, X_OC, {&placed, 1}, nullptr);
    const std::vector<Vector3f> points_O = DepthImageToCloud(frame.image);
    Impl::View view;
    view.X_CO = X_OC.inverse();
    if (Describe(ToPcl(points_O, view.X_CO.cast<float>()), config, &view.described)) {
      views[i] = std::move(view);
    }
  });
  for (auto& v : views) {
    if (v) m.views.push_back(std::move(*v));
  }
  BINPICK_THROW_UNLESS(!m.views.empty(), "PoseEstimator: no view of the part gave a descriptor");
}

PoseEstimator::~PoseEstimator() = default;

const PoseEstimationConfig& PoseEstimator::config() const { return impl_->config; }

int PoseEstimator::num_views() const { return static_cast<int>(impl_->views.size()); }

std::optional<PoseEstimate> PoseEstimator::Estimate(std::span<const Vector3f> points_W,
                                                    const Pose& X_WC,
                                                    const DepthImage* frame) const {
  const Impl& m = *impl_;
  const PoseEstimationConfig& cfg = m.config;
  const Eigen::Isometry3f X_CW = X_WC.inverse().cast<float>();
  Described scene;
  if (!Describe(ToPcl(points_W, X_CW), cfg, &scene)) return std::nullopt;

  // the nearest views in CVFH space (the smallest distance over pairs of cluster descriptors)
  std::vector<std::pair<float, int>> ranked;
  for (size_t v = 0; v < m.views.size(); ++v) {
    float best = std::numeric_limits<float>::max();
    for (const auto& a : scene.cvfh) {
      for (const auto& b : m.views[v].described.cvfh) best = std::min(best, L1(a, b));
    }
    ranked.emplace_back(best, static_cast<int>(v));
  }
  const size_t k = std::min<size_t>(ranked.size(), static_cast<size_t>(cfg.nearest_views));
  std::partial_sort(ranked.begin(), ranked.begin() + static_cast<std::ptrdiff_t>(k), ranked.end());

  // hypotheses: each near view at each CRH roll peak, scored by the clipped mean squared
  // distance of the scene's points to the model
  struct Hypothesis {
    double score;
    int view;
    Pose X_CO;
  };
  std::vector<Hypothesis> hypotheses;
  const float clip2 = 0.01f * 0.01f;
  std::vector<Vector3f> scene_C;
  scene_C.reserve(scene.points->size());
  for (const pcl::PointXYZ& p : *scene.points) scene_C.emplace_back(p.x, p.y, p.z);
  const std::vector<Vector3f> score_C = EvenlySpread(scene_C, cfg.score_points);
  const std::vector<Vector3f> icp_C = EvenlySpread(scene_C, cfg.icp_points);
  auto score = [&](const Pose& X_CO) {
    if (!X_CO.matrix().allFinite()) return std::numeric_limits<double>::infinity();
    const Eigen::Isometry3f X_OC = X_CO.inverse().cast<float>();
    double s = 0;
    for (const Vector3f& p : score_C) s += std::min(m.NearestSq(X_OC * p), clip2);
    return s / static_cast<double>(score_C.size());
  };
  const double scene_axis = PrincipalAngle(*scene.points, Pose::Identity(), scene.centroid);
  const std::array<double, kRollBins> scene_roll =
      RollHistogram(*scene.normals, Pose::Identity(), scene.centroid);
  for (size_t r = 0; r < k; ++r) {
    const Impl::View& view = m.views[static_cast<size_t>(ranked[r].second)];
    // the camera roll (CRH): the view's roll histogram, turned onto the scene's ray, correlated
    // with the scene's; each strong peak is a roll
    const Pose R_align = AlignDirections(view.described.centroid, scene.centroid);
    const std::array<double, kRollBins> view_roll =
        RollHistogram(*view.described.normals, R_align, scene.centroid);
    for (const double phi : RollPeaks(scene_roll, view_roll)) {
      Pose T = RollAbout(scene.centroid, phi) * R_align;
      T.translation() =
          (scene.centroid.cast<double>() - T * view.described.centroid.cast<double>());
      const Pose X_CO = T * view.X_CO;
      hypotheses.push_back({score(X_CO), ranked[r].second, X_CO});
    }
    // a roll from the segments' principal axes too (both ways): CRH has nothing to go on where
    // the visible surface is one plane facing the camera
    const double view_axis = PrincipalAngle(*view.described.points, R_align, scene.centroid);
    for (const double phi : {scene_axis - view_axis, scene_axis - view_axis + M_PI}) {
      Pose T = RollAbout(scene.centroid, phi) * R_align;  // about the camera's origin
      T.translation() =
          (scene.centroid - (T * view.described.centroid.cast<double>()).cast<float>())
              .cast<double>();  // then the centroids coincide
      const Pose X_CO = T * view.X_CO;
      hypotheses.push_back({score(X_CO), ranked[r].second, X_CO});
    }
  }
  if (hypotheses.empty()) return std::nullopt;
  // each hypothesis turned half a turn about each of the segment's principal axes (through its
  // centroid): partial views of flat parts fit such turns almost as well, and ICP does not
  // leave that basin, so they are scored alongside
  {
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    const Vector3d c = scene.centroid.cast<double>();
    for (const Vector3f& p : scene_C)
      cov += (p.cast<double>() - c) * (p.cast<double>() - c).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    const size_t n = hypotheses.size();
    for (int axis = 0; axis < 3; ++axis) {
      Pose turn = Pose::Identity();
      turn.linear() = Eigen::AngleAxisd(M_PI, eig.eigenvectors().col(axis)).toRotationMatrix();
      turn.translation() = c - turn.linear() * c;
      for (size_t h = 0; h < n; ++h) {
        const Pose X_CO = turn * hypotheses[h].X_CO;
        hypotheses.push_back({score(X_CO), hypotheses[h].view, X_CO});
      }
    }
  }
  std::stable_sort(hypotheses.begin(), hypotheses.end(),
                   [](const Hypothesis& a, const Hypothesis& b) { return a.score < b.score; });

  // ICP, point to point, in the model frame: the scene's points moved onto the model surface.
  // (Point-to-plane diverges to NaN where the visible surface is one plane: PCL then aborts.)
  pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
  icp.setInputTarget(m.model_xyz);
  icp.setMaximumIterations(cfg.icp_iterations);
  icp.setTransformationEpsilon(1e-9);
  icp.setEuclideanFitnessEpsilon(1e-10);
  PoseEstimate best;
  best.error = std::numeric_limits<double>::infinity();
  double best_cost = std::numeric_limits<double>::infinity();
  std::vector<std::pair<double, Pose>> refined;  // cost and pose of each refined hypothesis
  best.hypotheses = static_cast<int>(hypotheses.size());
  // the best hypotheses that differ from each other (10° or 5 mm apart) are refined
  std::vector<size_t> chosen;
  for (size_t h = 0; h < hypotheses.size() && static_cast<int>(chosen.size()) < cfg.refined; ++h) {
    if (!std::isfinite(hypotheses[h].score)) break;
    bool distinct = true;
    for (const size_t c : chosen) {
      const PoseError d = ComparePoses(hypotheses[h].X_CO, hypotheses[c].X_CO, PartSymmetry{});
      if (d.rotation < 10 * M_PI / 180 && d.translation < 0.005) distinct = false;
    }
    if (distinct) chosen.push_back(h);
  }
  for (const size_t h : chosen) {
    Pose X_OC = hypotheses[h].X_CO.inverse();
    for (const double corr : {0.01, 0.004}) {
      const Eigen::Isometry3f X_OCf = X_OC.cast<float>();
      CloudXyz::Ptr source(new CloudXyz);
      source->reserve(icp_C.size());
      for (const Vector3f& p_C : icp_C) {
        const Vector3f p = X_OCf * p_C;
        source->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
      }
      icp.setInputSource(source);
      icp.setMaxCorrespondenceDistance(corr);
      CloudXyz aligned;
      icp.align(aligned);
      const Eigen::Matrix4f T = icp.getFinalTransformation();
      if (!T.allFinite()) break;  // a degenerate ICP step: keep the pose before it
      Pose T_d = Pose::Identity();
      T_d.matrix() = T.cast<double>();
      X_OC = T_d * X_OC;
    }
    // the error norm over every point of the segment
    const auto [error, inlier_fraction] = m.Fit(scene_C, X_OC.cast<float>());
    const Pose X_WO = X_WC * X_OC.inverse();
    const double violations =
        frame != nullptr ? Violations(m.mesh, cfg, *frame, X_WO, points_W) : 0.0;
    const double cost = error + cfg.visibility_weight * violations;
    refined.push_back({cost, X_WO});
    if (cost < best_cost) {
      best_cost = cost;
      best.error = error;
      best.violations = violations;
      best.inlier_fraction = inlier_fraction;
      best.view = hypotheses[h].view;
      best.X_WO = X_WO;
    }
  }
  // ambiguous: another refined pose, distinct modulo the part's symmetry, explains the points
  // about as well (a flat face seen alone fits a half turn of the part, for instance)
  for (const auto& [cost, X_WO] : refined) {
    const PoseError d = ComparePoses(X_WO, best.X_WO, cfg.symmetry);
    if ((d.rotation > 5 * M_PI / 180 || d.translation > 0.005) &&
        cost - best_cost < cfg.ambiguity_margin) {
      best.ambiguous = true;
    }
  }
  best.accepted =
      best.error <= cfg.max_error && best.violations <= cfg.max_violations && !best.ambiguous;
  return best;
}

PoseEstimate PoseEstimator::Evaluate(std::span<const Vector3f> points_W, const Pose& X_WO,
                                     const DepthImage* frame) const {
  const Impl& m = *impl_;
  PoseEstimate e;
  e.X_WO = X_WO;
  if (points_W.empty()) return e;
  std::tie(e.error, e.inlier_fraction) = m.Fit(points_W, X_WO.inverse().cast<float>());
  if (frame != nullptr) e.violations = Violations(m.mesh, m.config, *frame, X_WO, points_W);
  e.accepted = e.error <= m.config.max_error && e.violations <= m.config.max_violations;
  return e;
}

std::vector<std::optional<PoseEstimate>> PoseEstimator::EstimateSegments(
    const DepthImage& frame, const std::vector<Vector3f>& cloud_W,
    std::span<const Segment> segments) const {
  std::vector<std::optional<PoseEstimate>> out(segments.size());
  tbb::parallel_for(size_t{0}, segments.size(), [&](size_t s) {
    if (!segments[s].part_sized) return;
    std::vector<Vector3f> points;
    points.reserve(segments[s].indices.size());
    for (const int i : segments[s].indices) {
      BINPICK_THROW_UNLESS(i >= 0 && static_cast<size_t>(i) < cloud_W.size(),
                           "EstimateSegments: segment " << s << " has point index " << i
                                                        << " outside the cloud of "
                                                        << cloud_W.size());
      points.push_back(cloud_W[static_cast<size_t>(i)]);
    }
    out[s] = Estimate(points, frame.X_WC, &frame);
  });
  return out;
}

}  // namespace binpick::core
