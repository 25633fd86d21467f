#include "core/perception/pose_estimation.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <mutex>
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
#include <pcl/search/kdtree.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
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
  BINPICK_THROW_UNLESS(explain_tolerance > 0,
                       "pose estimation explain_tolerance " << explain_tolerance << " must be > 0");
  for (const auto& [name, value] : {std::pair<const char*, int>{"frame_ranked", frame_ranked},
                                    {"frame_refined", frame_refined},
                                    {"frame_nearest_views", frame_nearest_views}}) {
    BINPICK_THROW_UNLESS(value >= 1, "pose estimation " << name << " " << value << " must be >= 1");
  }
  for (const auto& [name, value] : {std::pair<const char*, int>{"scene_rounds", scene_rounds},
                                    {"flipped", flipped},
                                    {"frame_winner_turns", frame_winner_turns},
                                    {"frame_planes", frame_planes},
                                    {"frame_polished", frame_polished}}) {
    BINPICK_THROW_UNLESS(value >= 0, "pose estimation " << name << " " << value << " must be >= 0");
  }
  if (container_W) {
    BINPICK_THROW_UNLESS((container_W->hi.array() > container_W->lo.array()).all(),
                         "pose estimation container_W is empty");
  }
  BINPICK_THROW_UNLESS(pair_fraction > 0,
                       "pose estimation pair_fraction " << pair_fraction << " must be > 0");
  BINPICK_THROW_UNLESS(container_margin >= 0,
                       "pose estimation container_margin " << container_margin << " must be >= 0");
  BINPICK_THROW_UNLESS(
      frame_min_inliers >= 0 && frame_min_inliers <= 1,
      "pose estimation frame_min_inliers " << frame_min_inliers << " must be in [0, 1]");
  BINPICK_THROW_UNLESS(
      frame_max_violations >= 0 && frame_max_violations <= 1,
      "pose estimation frame_max_violations " << frame_max_violations << " must be in [0, 1]");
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
// The rigid motion that turns by `angle` [rad] about the axis along `direction` through
// `centre` (both in the frame the motion acts in).
Pose TurnAbout(const Vector3d& direction, double angle, const Vector3d& centre) {
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(angle, direction).toRotationMatrix();
  T.translation() = centre - T.linear() * centre;
  return T;
}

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

// How the model at X_WO accounts for the frame: rendered into the pixels its bounding box
// projects onto, each of its pixels is explained (the camera saw its surface, within
// `explain_tolerance`), seen through (the camera saw more than see_through behind it: the part
// cannot be there), or occluded / without a return (neutral).
struct Explanation {
  int footprint = 0;               // pixels the model covers
  int through = 0;                 // of them, seen through
  std::vector<int> pixels;         // explained pixels (row-major index into the frame)
  std::vector<Vector3f> points_W;  // their points
  double soft = 0;  // the explained pixels weighted by 1 − (depth difference / tolerance)²
  double Violations() const {
    return footprint > 0 ? through / static_cast<double>(footprint) : 1.0;
  }
  // explained pixels less the seen-through ones, weighted: what a pose is ranked by
  double Score(double through_weight) const {
    return static_cast<double>(pixels.size()) - through_weight * through;
  }
  // the same with the explained pixels weighted by how close they are: smooth in the pose
  double SoftScore(double through_weight) const { return soft - through_weight * through; }
};

Explanation Explain(const TriangleMesh& mesh, const Box& bounds_O, const PoseEstimationConfig& cfg,
                    const DepthImage& image, const Pose& X_WO, double tolerance_scale = 1.0,
                    bool collect = true) {
  Explanation e;
  const PinholeCamera& cam = image.camera;
  const Pose X_CO = image.X_WC.inverse() * X_WO;
  double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
  for (int c = 0; c < 8; ++c) {
    const Vector3d corner((c & 1) ? bounds_O.hi.x() : bounds_O.lo.x(),
                          (c & 2) ? bounds_O.hi.y() : bounds_O.lo.y(),
                          (c & 4) ? bounds_O.hi.z() : bounds_O.lo.z());
    const Vector3d q = X_CO * corner;
    if (q.z() < 0.05) return e;  // behind or at the camera: nothing sensible to explain
    const double u = cam.fx * q.x() / q.z() + cam.cx, v = cam.fy * q.y() / q.z() + cam.cy;
    u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, v), v1 = std::max(v1, v);
  }
  const int iu0 = std::clamp(static_cast<int>(std::floor(u0)) - 1, 0, cam.width - 1);
  const int iv0 = std::clamp(static_cast<int>(std::floor(v0)) - 1, 0, cam.height - 1);
  const int iu1 = std::clamp(static_cast<int>(std::ceil(u1)) + 1, 0, cam.width - 1);
  const int iv1 = std::clamp(static_cast<int>(std::ceil(v1)) + 1, 0, cam.height - 1);
  if (iu1 <= iu0 || iv1 <= iv0) return e;
  // the model's depth over the pixels [iu0, iu1] × [iv0, iv1]: its front faces rasterised
  // (closed mesh, outward normals), pixel centres at integer coordinates as RenderDepth has
  // them, without the faces the sensor sees beyond its grazing limit
  const int rw = iu1 - iu0 + 1, rh = iv1 - iv0 + 1;
  // per pixel the inverse depth of the nearest front face so far (0: none), negative where that
  // face is beyond the sensor's grazing limit (it returns nothing and hides what is behind it)
  thread_local std::vector<float> ibuf;
  ibuf.assign(static_cast<size_t>(rw * rh), 0.0f);
  const DepthSensorModel sensor;
  const double cos_limit = std::cos(sensor.grazing_limit);
  // the vertices in C, and projected: pixel coordinates in the region, inverse depth
  struct Projected {
    Vector3d p_C;
    double u, v, iz;
  };
  thread_local std::vector<Projected> vertex;
  vertex.resize(mesh.vertices.size());
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    Projected& q = vertex[i];
    q.p_C = X_CO * mesh.vertices[i];
    q.iz = q.p_C.z() > 1e-3 ? 1.0 / q.p_C.z() : 0.0;  // 0: at or behind the camera
    q.u = cam.fx * q.p_C.x() * q.iz + cam.cx - iu0;
    q.v = cam.fy * q.p_C.y() * q.iz + cam.cy - iv0;
  }
  // whether the sensor sees a face of `normal` along the ray `dir` (within its grazing limit)
  auto within_limit = [&](const Vector3d& normal, const Vector3d& dir) {
    const double nd = normal.dot(dir);
    return nd * nd >= cos_limit * cos_limit * normal.squaredNorm() * dir.squaredNorm();
  };
  for (const Eigen::Vector3i& f : mesh.faces) {
    const Projected* q[3] = {&vertex[static_cast<size_t>(f[0])], &vertex[static_cast<size_t>(f[1])],
                             &vertex[static_cast<size_t>(f[2])]};
    if (q[0]->iz == 0 || q[1]->iz == 0 || q[2]->iz == 0) continue;
    double pu[3], pv[3], iz[3];
    for (int i = 0; i < 3; ++i) pu[i] = q[i]->u, pv[i] = q[i]->v, iz[i] = q[i]->iz;
    // The projected area's sign is the sign of normal · a over the three depths (the triple
    // product of the vertices): positive for a back face
    const double area = (pu[1] - pu[0]) * (pv[2] - pv[0]) - (pu[2] - pu[0]) * (pv[1] - pv[0]);
    if (area >= -1e-12) continue;  // a back face, or edge on
    const double inv_area = 1.0 / area;
    const Vector3d& a = q[0]->p_C;
    const Vector3d normal = (q[1]->p_C - a).cross(q[2]->p_C - a);
    // The rays the sensor sees the face along form a convex cone: when the rays to all three
    // vertices are in it, so is every ray through the face
    const bool all_within = within_limit(normal, a) && within_limit(normal, q[1]->p_C) &&
                            within_limit(normal, q[2]->p_C);
    const int fu0 = std::max(0, static_cast<int>(std::ceil(std::min({pu[0], pu[1], pu[2]}))));
    const int fu1 = std::min(rw - 1, static_cast<int>(std::floor(std::max({pu[0], pu[1], pu[2]}))));
    const int fv0 = std::max(0, static_cast<int>(std::ceil(std::min({pv[0], pv[1], pv[2]}))));
    const int fv1 = std::min(rh - 1, static_cast<int>(std::floor(std::max({pv[0], pv[1], pv[2]}))));
    // Each weight is linear in u and v (w_e = (c_e(v) + k_e u) / area, c_e(v) = c_e0 + dc_e v),
    // so its sign bounds a row's u on one side, at an intercept linear in v; the exact test
    // below stays for the span's ends
    const double k[3] = {pv[1] - pv[2], pv[2] - pv[0], pv[0] - pv[1]};
    const double c0[3] = {pu[1] * pv[2] - pu[2] * pv[1], pu[2] * pv[0] - pu[0] * pv[2],
                          area - (pu[1] * pv[2] - pu[2] * pv[1]) - (pu[2] * pv[0] - pu[0] * pv[2])};
    const double dc[3] = {pu[2] - pu[1], pu[0] - pu[2], pu[1] - pu[0]};
    // per edge: 0 none (constant sign), 1 a lower bound, 2 an upper bound on u; intercept a + b v
    int kind[3];
    double u_at0[3], u_per_v[3], slack[3];
    for (int edge = 0; edge < 3; ++edge) {
      const double slope = k[edge] * inv_area;
      kind[edge] = std::abs(slope) < 1e-12 ? 0 : slope > 0 ? 1 : 2;
      u_at0[edge] = kind[edge] == 0 ? 0 : -c0[edge] / k[edge];
      u_per_v[edge] = kind[edge] == 0 ? 0 : -dc[edge] / k[edge];
      slack[edge] = kind[edge] == 0 ? 0 : 1e-9 / std::abs(slope) + 1e-6;
    }
    for (int v = fv0; v <= fv1; ++v) {
      double lo = fu0, hi = fu1;
      bool empty = false;
      for (int edge = 0; edge < 3; ++edge) {
        // (c_e + k_e u) / area >= -1e-9, as the test below, and a margin for rounding
        if (kind[edge] == 0) {
          if ((c0[edge] + dc[edge] * v) * inv_area < -1e-9) empty = true;
        } else if (kind[edge] == 1) {
          lo = std::max(lo, u_at0[edge] + u_per_v[edge] * v - slack[edge]);
        } else {
          hi = std::min(hi, u_at0[edge] + u_per_v[edge] * v + slack[edge]);
        }
      }
      const double c0v = c0[0] + dc[0] * v, c1v = c0[1] + dc[1] * v, k0 = k[0], k1 = k[1];
      if (empty || lo > hi) continue;
      const int su0 = std::max(fu0, static_cast<int>(std::ceil(lo)));
      const int su1 = std::min(fu1, static_cast<int>(std::floor(hi)));
      // the barycentric weights of the pixel centres, and the inverse depth, are linear along
      // the row
      const double dw0 = k0 * inv_area, dw1 = k1 * inv_area;
      double w0 = (c0v + k0 * su0) * inv_area, w1 = (c1v + k1 * su0) * inv_area;
      for (int u = su0; u <= su1; ++u, w0 += dw0, w1 += dw1) {
        const double w2 = 1 - w0 - w1;
        if (w0 < -1e-9 || w1 < -1e-9 || w2 < -1e-9) continue;
        const auto inverse =
            static_cast<float>(iz[2] + w0 * (iz[0] - iz[2]) + w1 * (iz[1] - iz[2]));
        float& ib = ibuf[static_cast<size_t>(v * rw + u)];
        if (inverse <= std::abs(ib)) continue;  // behind the nearest face so far
        ib = all_within || within_limit(normal, Vector3d((u + iu0 - cam.cx) / cam.fx,
                                                         (v + iv0 - cam.cy) / cam.fy, 1.0))
                 ? inverse
                 : -inverse;
      }
    }
  }
  const Eigen::Matrix3f R = image.X_WC.linear().cast<float>();
  const Vector3f t = image.X_WC.translation().cast<float>();
  for (int v = 0; v < rh; ++v) {
    for (int u = 0; u < rw; ++u) {
      const float ib = ibuf[static_cast<size_t>(v * rw + u)];
      if (ib <= 0) continue;  // no face, or the nearest beyond the grazing limit
      const double zb = 1.0 / ib;
      // quantised as the sensor's depth
      const double zm = std::floor(zb / image.depth_unit + 0.5) * image.depth_unit;
      ++e.footprint;
      const int pixel = (v + iv0) * cam.width + u + iu0;
      const uint16_t zo = image.depth[static_cast<size_t>(pixel)];
      if (zo == 0) continue;
      const double z = zo * image.depth_unit;
      const double dz = z - zm;
      if (dz > tolerance_scale * cfg.see_through) {
        ++e.through;
      } else if (std::abs(dz) <= tolerance_scale * cfg.explain_tolerance) {
        const double r = dz / (tolerance_scale * cfg.explain_tolerance);
        e.soft += 1 - r * r;
        if (!collect) {
          e.pixels.push_back(pixel);  // counted only: Score needs the number
          continue;
        }
        const Vector3f p_C(static_cast<float>((u + iu0 - cam.cx) / cam.fx * z),
                           static_cast<float>((v + iv0 - cam.cy) / cam.fy * z),
                           static_cast<float>(z));
        e.pixels.push_back(pixel);
        e.points_W.push_back(R * p_C + t);
      }
    }
  }
  return e;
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
  Box bounds;  // of the mesh, in O
  struct View {
    Pose X_CO;  // the model in the view's camera frame
    Described described;
  };
  std::vector<View> views;
  CloudXyz::Ptr model_xyz{new CloudXyz};  // samples of the model surface in O (ICP's target)
  pcl::KdTreeFLANN<pcl::PointXYZ> model_tree;

  // whether O's `axis` (0, 1, 2: x, y, z) is the part's symmetry axis
  bool OnSymmetryAxis(int axis) const {
    return config.symmetry.axis_O && std::abs(config.symmetry.axis_O->normalized()[axis]) > 0.999;
  }

  // The point midway through the part under p_O: from the model sample nearest p_O, along its
  // inward normal to where that ray leaves the part. A half turn through it about an axis
  // across that normal maps the plate under p_O onto itself, its near face onto its far face.
  std::optional<Vector3d> MidPointUnder(const Vector3f& p_O) const {
    const auto [k, d2] = Nearest(p_O);
    if (k < 0) return std::nullopt;
    const Vector3d n = sample_normals[static_cast<size_t>(k)].cast<double>();
    const Vector3d from = samples[static_cast<size_t>(k)].cast<double>() - 1e-5 * n;
    double nearest = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3i& f : mesh.faces) {  // Möller–Trumbore, the ray along −n
      const Vector3d& a = mesh.vertices[static_cast<size_t>(f[0])];
      const Vector3d e1 = mesh.vertices[static_cast<size_t>(f[1])] - a;
      const Vector3d e2 = mesh.vertices[static_cast<size_t>(f[2])] - a;
      const Vector3d p = (-n).cross(e2);
      const double det = e1.dot(p);
      if (std::abs(det) < 1e-15) continue;
      const Vector3d s = from - a;
      const double u = s.dot(p) / det;
      if (u < 0 || u > 1) continue;
      const Vector3d q = s.cross(e1);
      const double v = (-n).dot(q) / det;
      if (v < 0 || u + v > 1) continue;
      const double t = e2.dot(q) / det;
      if (t > 1e-6) nearest = std::min(nearest, t);
    }
    if (!std::isfinite(nearest)) return std::nullopt;
    return from - 0.5 * nearest * n;
  }

  // how far the model's vertices at X_WO reach outside the container [m]; 0 without one
  double Outside(const Pose& X_WO) const {
    if (!config.container_W) return 0;
    const Box& c = *config.container_W;
    double worst = 0;
    for (const Vector3d& v : mesh.vertices) {
      const Vector3d w = X_WO * v;
      worst = std::max(worst, c.lo.z() - w.z());  // through the floor
      if (w.z() < c.hi.z()) {                     // through a wall (above them, anywhere)
        worst = std::max(
            {worst, c.lo.x() - w.x(), w.x() - c.hi.x(), c.lo.y() - w.y(), w.y() - c.hi.y()});
      }
    }
    return worst;
  }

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

  // The nearest model sample by lookup: a grid over the model's bounding box and kGridMargin
  // around it, each cell holding the sample nearest its centre; a query takes the nearest of
  // the samples of its cell and the 26 around it, kept per cell without repeats (4.4 for the
  // L-bracket, 4.8 for the shaft, on average). (PCL's KD-tree opens an OpenMP region per
  // query, which cost 40 % of the estimation's time.) Outside the grid: the KD-tree.
  static constexpr float kGridCell = 0.001f;
  static constexpr float kGridMargin = 0.012f;
  std::vector<Vector3f> samples;         // model_xyz as Eigen
  std::vector<Vector3f> sample_normals;  // the outward normal of each sample's face, in O

  // A planar face of the model (coplanar triangles of at least kMinFaceArea), in O: its
  // outward normal, its principal in-plane axes and the extent of its samples along them.
  struct Face {
    Vector3d normal, axis1, axis2, centre;  // centre: of the extents' box
    double extent1 = 0, extent2 = 0;        // [m], extent1 >= extent2
  };
  static constexpr double kMinFaceArea = 1e-4;  // [m²]
  std::vector<Face> faces;

  void FindFaces() {
    struct Group {
      Vector3d normal;
      double offset = 0, area = 0;
    };
    std::vector<Group> groups;
    for (size_t f = 0; f < mesh.faces.size(); ++f) {
      const Vector3d& a = mesh.vertices[static_cast<size_t>(mesh.faces[f][0])];
      const Vector3d cr = (mesh.vertices[static_cast<size_t>(mesh.faces[f][1])] - a)
                              .cross(mesh.vertices[static_cast<size_t>(mesh.faces[f][2])] - a);
      if (cr.norm() < 1e-12) continue;
      const Vector3d n = cr.normalized();
      const double offset = n.dot(a);
      int g = 0;
      for (; g < static_cast<int>(groups.size()); ++g) {
        if (groups[static_cast<size_t>(g)].normal.dot(n) > std::cos(0.02) &&
            std::abs(groups[static_cast<size_t>(g)].offset - offset) < 2e-4)
          break;
      }
      if (g == static_cast<int>(groups.size())) groups.push_back({n, offset, 0});
      groups[static_cast<size_t>(g)].area += 0.5 * cr.norm();
    }
    for (const Group& g : groups) {
      if (g.area < kMinFaceArea) continue;
      // the samples on the face: their principal axes in its plane, and their extents
      std::vector<Vector3d> on;
      for (size_t k = 0; k < samples.size(); ++k) {
        const Vector3d p = samples[k].cast<double>();
        if (sample_normals[k].cast<double>().dot(g.normal) > std::cos(0.02) &&
            std::abs(g.normal.dot(p) - g.offset) < 2e-4)
          on.push_back(p);
      }
      if (on.size() < 10) continue;
      Vector3d mean = Vector3d::Zero();
      for (const Vector3d& p : on) mean += p;
      mean /= static_cast<double>(on.size());
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (const Vector3d& p : on) cov += (p - mean) * (p - mean).transpose();
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
      Face face;
      face.normal = g.normal;
      face.axis1 = eig.eigenvectors().col(2);
      face.axis1 = (face.axis1 - face.axis1.dot(g.normal) * g.normal).normalized();
      face.axis2 = g.normal.cross(face.axis1);
      double lo1 = 1e9, hi1 = -1e9, lo2 = 1e9, hi2 = -1e9;
      for (const Vector3d& p : on) {
        lo1 = std::min(lo1, face.axis1.dot(p)), hi1 = std::max(hi1, face.axis1.dot(p));
        lo2 = std::min(lo2, face.axis2.dot(p)), hi2 = std::max(hi2, face.axis2.dot(p));
      }
      face.extent1 = hi1 - lo1;
      face.extent2 = hi2 - lo2;
      face.centre =
          g.offset * g.normal + 0.5 * (lo1 + hi1) * face.axis1 + 0.5 * (lo2 + hi2) * face.axis2;
      faces.push_back(face);
    }
  }

  // X_WO moved by steps of 1, 0.5 and 0.25 mm along O's axes and of those over 30 mm about
  // them (through the bounding box's centre), each taken while it raises the frame's smooth
  // score (Explanation::SoftScore): a pattern search, at most kPolishRounds rounds a step.
  static constexpr int kPolishRounds = 8;
  Pose Polish(const DepthImage& frame, Pose X_WO) const {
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

  // The poses X_CO that lay a model face onto the points (in C, seen by a camera at C's
  // origin), when they are one plane (RMS off their plane at most kPlanar): the face's normal
  // onto theirs (turned to the camera), its major axis onto that of their least box either
  // way, its centre onto the box's, or slid to either end of the face along each axis the
  // points are shorter on.
  // Faces the points do not fit on (longer, by more than kFit) give none.
  static constexpr double kPlanar = 0.0015, kFit = 0.004, kSlide = 0.003;  // [m]
  static constexpr double kBoxStep = 2 * M_PI / 180;                       // [rad]

  // The planes of points_C when they are not one: up to `planes` sets of points, largest
  // first, each within kPlanar of one plane and with normals within kPlaneTurn of its normal
  // (a bracket seen from its side shows its base and its upright), of at least kPlanePoints
  // points and at most 90 % of them (else PlaceFaces takes the whole). The plane's normal is the
  // direction of the 162-direction sphere with the most normals within kPlaneTurn, refined as
  // their mean; its offset is their median.
  static constexpr int kPlanePoints = 30;
  static constexpr double kPlaneTurn = 12 * M_PI / 180;
  std::vector<std::vector<Vector3f>> Planes(const std::vector<Vector3f>& points_C,
                                            const pcl::PointCloud<pcl::Normal>& normals,
                                            int planes) const {
    std::vector<std::vector<Vector3f>> out;
    if (points_C.size() != normals.size() || faces.empty()) return out;
    const double cos_turn = std::cos(kPlaneTurn);
    std::vector<uint8_t> taken(points_C.size(), 0);
    static const std::vector<Vector3d> directions = TessellatedSphere(2);
    for (int plane = 0; plane < planes; ++plane) {
      auto normal_of = [&](size_t i) {
        return Vector3d(normals[i].normal_x, normals[i].normal_y, normals[i].normal_z);
      };
      size_t best_count = 0;
      Vector3d best_direction = Vector3d::Zero();
      for (const Vector3d& d : directions) {
        size_t count = 0;
        for (size_t i = 0; i < points_C.size(); ++i)
          count += !taken[i] && normal_of(i).allFinite() && normal_of(i).dot(d) >= cos_turn;
        if (count > best_count) best_count = count, best_direction = d;
      }
      if (best_count < static_cast<size_t>(kPlanePoints)) break;
      Vector3d n = Vector3d::Zero();
      std::vector<double> offsets;
      std::vector<size_t> along;  // the points with normals near n
      for (size_t i = 0; i < points_C.size(); ++i) {
        if (!taken[i] && normal_of(i).allFinite() && normal_of(i).dot(best_direction) >= cos_turn)
          n += normal_of(i);
      }
      n.normalize();
      for (size_t i = 0; i < points_C.size(); ++i) {
        if (!taken[i] && normal_of(i).allFinite() && normal_of(i).dot(n) >= cos_turn) {
          along.push_back(i);
          offsets.push_back(n.dot(points_C[i].cast<double>()));
        }
      }
      if (offsets.size() < static_cast<size_t>(kPlanePoints)) break;
      std::nth_element(offsets.begin(),
                       offsets.begin() + static_cast<std::ptrdiff_t>(offsets.size() / 2),
                       offsets.end());
      const double offset = offsets[offsets.size() / 2];
      std::vector<Vector3f> in;
      for (const size_t i : along) {
        if (std::abs(n.dot(points_C[i].cast<double>()) - offset) > kPlanar) continue;
        in.push_back(points_C[i]);
        taken[i] = 1;
      }
      if (in.size() < static_cast<size_t>(kPlanePoints)) break;
      if (in.size() > 0.9 * static_cast<double>(points_C.size())) break;
      out.push_back(std::move(in));
    }
    return out;
  }

  std::vector<Pose> PlaceFaces(const std::vector<Vector3f>& points_C) const {
    std::vector<Pose> out;
    if (points_C.size() < 30 || faces.empty()) return out;
    Vector3d mean = Vector3d::Zero();
    for (const Vector3f& p : points_C) mean += p.cast<double>();
    mean /= static_cast<double>(points_C.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const Vector3f& p : points_C)
      cov += (p.cast<double>() - mean) * (p.cast<double>() - mean).transpose();
    cov /= static_cast<double>(points_C.size());
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    if (std::sqrt(std::max(0.0, eig.eigenvalues()[0])) > kPlanar) return out;
    Vector3d normal = eig.eigenvectors().col(0);
    if (normal.dot(mean) > 0) normal = -normal;  // towards the camera
    const Vector3d major = eig.eigenvectors().col(2);
    // the points' box along `axis1` (in the plane): extents, and the centre in C
    const auto box_along = [&](const Vector3d& axis1) {
      const Vector3d axis2 = normal.cross(axis1);
      double lo1 = 1e9, hi1 = -1e9, lo2 = 1e9, hi2 = -1e9;
      for (const Vector3f& p : points_C) {
        const Vector3d q = p.cast<double>();
        lo1 = std::min(lo1, axis1.dot(q)), hi1 = std::max(hi1, axis1.dot(q));
        lo2 = std::min(lo2, axis2.dot(q)), hi2 = std::max(hi2, axis2.dot(q));
      }
      const Vector3d centre = mean + (0.5 * (lo1 + hi1) - axis1.dot(mean)) * axis1 +
                              (0.5 * (lo2 + hi2) - axis2.dot(mean)) * axis2;
      return std::tuple{hi1 - lo1, hi2 - lo2, centre};
    };
    // the in-plane axes: those of the points' least box (turned from the principal ones in steps
    // of kBoxStep; its larger extent first). A face partly hidden is a rectangle with a piece
    // cut off: its principal axes turn, its least box stays along its edges (on the bench's
    // fifty bracket piles, 2 more found and 5 fewer accepted wrong; docs/performance.md)
    Vector3d axis1 = major;
    {
      const Vector3d minor = normal.cross(major);
      double least = std::numeric_limits<double>::infinity();
      for (double angle = 0; angle < M_PI / 2; angle += kBoxStep) {
        const Vector3d a = std::cos(angle) * major + std::sin(angle) * minor;
        const auto [l1, l2, centre] = box_along(a);
        if (l1 * l2 < least) least = l1 * l2, axis1 = l1 >= l2 ? a : normal.cross(a);
      }
    }
    const auto [l1, l2, centre] = box_along(axis1);
    Eigen::Matrix3d B_seen;
    B_seen << axis1, normal.cross(axis1), normal;
    for (const Face& f : faces) {
      // the segment's major axis along the face's major axis, or (a squarish patch, or a face
      // seen mostly across) along its minor axis
      for (int across = 0; across < 2; ++across) {
        const Vector3d& fa = across ? f.axis2 : f.axis1;
        const double fl1 = across ? f.extent2 : f.extent1, fl2 = across ? f.extent1 : f.extent2;
        if (l1 > fl1 + kFit || l2 > fl2 + kFit) continue;
        const Vector3d fb = f.normal.cross(fa);
        for (const double sign : {1.0, -1.0}) {
          Eigen::Matrix3d B_face;
          B_face << sign * fa, sign * fb, f.normal;
          const Eigen::Matrix3d R = B_seen * B_face.transpose();
          std::vector<double> slides1 = {0}, slides2 = {0};
          if (fl1 - l1 > kSlide) slides1 = {0, 0.5 * (fl1 - l1), -0.5 * (fl1 - l1)};
          if (fl2 - l2 > kSlide) slides2 = {0, 0.5 * (fl2 - l2), -0.5 * (fl2 - l2)};
          for (const double s1 : slides1) {
            for (const double s2 : slides2) {
              // the face's point that lands on the segment's centre, in O
              const Vector3d at = f.centre + sign * (s1 * fa + s2 * fb);
              Pose X_CO = Pose::Identity();
              X_CO.linear() = R;
              X_CO.translation() = centre - R * at;
              out.push_back(X_CO);
            }
          }
        }
      }
    }
    return out;
  }
  // The cylindrical bands of a part of revolution (PoseEstimationConfig::symmetry): its
  // triangles whose vertices all lie at one radius from the axis (within 0.1 mm), spanning
  // [z_lo, z_hi] along it from symmetry.point_O. One band per radius (the built-in shaft has
  // two: the shaft and the flange's rim).
  struct Band {
    double radius = 0, z_lo = 0, z_hi = 0;  // [m]
  };
  std::vector<Band> bands;

  void FindBands() {
    if (!config.symmetry.axis_O) return;
    const Vector3d a = config.symmetry.axis_O->normalized();
    const Vector3d& p0 = config.symmetry.point_O;
    for (const Eigen::Vector3i& f : mesh.faces) {
      double r_lo = 1e9, r_hi = 0, z_lo = 1e9, z_hi = -1e9;
      for (int k = 0; k < 3; ++k) {
        const Vector3d d = mesh.vertices[static_cast<size_t>(f[k])] - p0;
        const double z = d.dot(a), r = (d - z * a).norm();
        r_lo = std::min(r_lo, r), r_hi = std::max(r_hi, r);
        z_lo = std::min(z_lo, z), z_hi = std::max(z_hi, z);
      }
      if (r_hi - r_lo > 1e-4 || z_hi - z_lo < 1e-4 || r_lo < 1e-3) continue;
      const double r = 0.5 * (r_lo + r_hi);
      auto band = std::find_if(bands.begin(), bands.end(),
                               [&](const Band& b) { return std::abs(b.radius - r) < 1e-4; });
      if (band == bands.end()) {
        bands.push_back({r, z_lo, z_hi});
      } else {
        band->z_lo = std::min(band->z_lo, z_lo), band->z_hi = std::max(band->z_hi, z_hi);
      }
    }
    std::erase_if(bands, [](const Band& b) {
      return 2 * M_PI * b.radius * (b.z_hi - b.z_lo) < kMinFaceArea;
    });
  }

  // The poses X_CO that lay a band of the part onto the points (in C, with their normals
  // towards the camera at C's origin), when they are a piece of a cylinder: the normals all
  // lie across one axis (their scatter's least eigenvalue at most kAcross) and spread around it
  // (the middle one at least kSpread; a plane's do not, and PlaceFaces takes those). For each
  // band whose radius fits (each point moved by the radius against its normal lands within
  // kBandFit RMS of one line), the part's axis along that line either way, slid so that the
  // points' span lies within the band: at either end and in the middle. The roll about the
  // axis does not matter.
  static constexpr double kAcross = 0.02, kSpread = 0.03, kBandFit = 0.002;  // kBandFit [m]

  std::vector<Pose> PlaceBands(const std::vector<Vector3f>& points_C,
                               const pcl::PointCloud<pcl::Normal>& normals_C) const {
    std::vector<Pose> out;
    if (bands.empty() || points_C.size() < 30 || normals_C.size() != points_C.size()) return out;
    const auto normal = [&](size_t i) {
      const pcl::Normal& n = normals_C[i];
      return Vector3d(n.normal_x, n.normal_y, n.normal_z).normalized();
    };
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (size_t i = 0; i < points_C.size(); ++i) scatter += normal(i) * normal(i).transpose();
    scatter /= static_cast<double>(points_C.size());
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
    if (eig.eigenvalues()[0] > kAcross || eig.eigenvalues()[1] < kSpread) return out;
    const Vector3d axis = eig.eigenvectors().col(0);
    const Vector3d a_O = config.symmetry.axis_O->normalized();
    for (const Band& band : bands) {
      // the points moved onto the axis; their mean, and their scatter across the axis
      std::vector<Vector3d> on_axis(points_C.size());
      Vector3d c = Vector3d::Zero();
      for (size_t i = 0; i < points_C.size(); ++i) {
        on_axis[i] = points_C[i].cast<double>() - band.radius * normal(i);
        c += on_axis[i];
      }
      c /= static_cast<double>(points_C.size());
      double off = 0, t_lo = 1e9, t_hi = -1e9;
      for (size_t i = 0; i < points_C.size(); ++i) {
        const Vector3d d = on_axis[i] - c;
        off += (d - d.dot(axis) * axis).squaredNorm();
        const double t = (points_C[i].cast<double>() - c).dot(axis);
        t_lo = std::min(t_lo, t), t_hi = std::max(t_hi, t);
      }
      if (std::sqrt(off / static_cast<double>(points_C.size())) > kBandFit) continue;
      for (const double sign : {1.0, -1.0}) {
        // the point of O's axis at z (from point_O) lands at c + axis (tau + sign z); the points'
        // span [t_lo, t_hi] lies within the band for tau in [lo, hi]
        const double lo = sign > 0 ? t_hi - band.z_hi : band.z_lo + t_hi;
        const double hi = sign > 0 ? t_lo - band.z_lo : band.z_hi + t_lo;
        if (hi < lo - kFit) continue;  // longer than the band
        std::vector<double> taus = {0.5 * (lo + hi)};
        if (hi - lo > 2 * kSlide) taus = {lo, 0.5 * (lo + hi), hi};
        Pose X_CO = Pose::Identity();
        X_CO.linear() = Eigen::Quaterniond::FromTwoVectors(a_O, sign * axis).toRotationMatrix();
        for (const double tau : taus) {
          X_CO.translation() = c + tau * axis - X_CO.linear() * config.symmetry.point_O;
          out.push_back(X_CO);
        }
      }
    }
    return out;
  }

  Vector3f grid_lo = Vector3f::Zero();
  Eigen::Vector3i grid_n = Eigen::Vector3i::Zero();
  std::vector<int32_t> grid;  // per cell (x fastest), the sample nearest its centre
  // per inner cell, its candidates near[near_begin .. near_begin + near_count)
  std::vector<uint32_t> near_begin;
  std::vector<uint8_t> near_count;
  std::vector<int32_t> near;

  void BuildGrid() {
    samples.clear();
    for (const pcl::PointXYZ& p : *model_xyz) samples.emplace_back(p.x, p.y, p.z);
    grid_lo = bounds.lo.cast<float>() - Vector3f::Constant(kGridMargin);
    const Vector3f size =
        (bounds.hi - bounds.lo).cast<float>() + Vector3f::Constant(2 * kGridMargin);
    for (int a = 0; a < 3; ++a) grid_n[a] = static_cast<int>(std::ceil(size[a] / kGridCell)) + 1;
    grid.assign(static_cast<size_t>(grid_n.prod()), -1);
    tbb::parallel_for(0, grid_n.z(), [&](int z) {
      pcl::Indices idx(1);
      std::vector<float> d2(1);
      for (int y = 0; y < grid_n.y(); ++y) {
        for (int x = 0; x < grid_n.x(); ++x) {
          const Vector3f c = grid_lo + kGridCell * Vector3f(x + 0.5f, y + 0.5f, z + 0.5f);
          model_tree.nearestKSearch(pcl::PointXYZ(c.x(), c.y(), c.z()), 1, idx, d2);
          grid[static_cast<size_t>((z * grid_n.y() + y) * grid_n.x() + x)] = idx[0];
        }
      }
    });
    // per inner cell, the distinct samples of its cell and the 26 around it, in the order a
    // query met them when it looked at all 27
    near_begin.assign(grid.size(), 0);
    near_count.assign(grid.size(), 0);
    near.clear();
    for (int z = 1; z < grid_n.z() - 1; ++z) {
      for (int y = 1; y < grid_n.y() - 1; ++y) {
        for (int x = 1; x < grid_n.x() - 1; ++x) {
          const size_t cell = static_cast<size_t>((z * grid_n.y() + y) * grid_n.x() + x);
          const size_t first = near.size();
          near_begin[cell] = static_cast<uint32_t>(first);
          for (int dz = -1; dz <= 1; ++dz) {
            for (int dy = -1; dy <= 1; ++dy) {
              for (int dx = -1; dx <= 1; ++dx) {
                const int32_t k = grid[static_cast<size_t>(
                    ((z + dz) * grid_n.y() + y + dy) * grid_n.x() + x + dx)];
                if (std::find(near.begin() + static_cast<std::ptrdiff_t>(first), near.end(), k) ==
                    near.end()) {
                  near.push_back(k);
                }
              }
            }
          }
          near_count[cell] = static_cast<uint8_t>(near.size() - first);
        }
      }
    }
  }

  // the nearest model sample to p_O and its squared distance. Without `far`, a point off the
  // grid (at least kGridMargin − kGridCell = 11 mm from every sample) gets none: {−1, ∞}, for
  // callers that ignore or clip distances under that (a KD-tree query costs as much as a
  // thousand lookups)
  std::pair<int, float> Nearest(const Vector3f& p_O, bool far = true) const {
    const Vector3f g = (p_O - grid_lo) / kGridCell;
    const int x = static_cast<int>(std::floor(g.x())), y = static_cast<int>(std::floor(g.y())),
              z = static_cast<int>(std::floor(g.z()));
    if (x < 1 || y < 1 || z < 1 || x >= grid_n.x() - 1 || y >= grid_n.y() - 1 ||
        z >= grid_n.z() - 1 || !p_O.allFinite()) {
      if (!far) return {-1, std::numeric_limits<float>::infinity()};
      const pcl::PointXYZ q(p_O.x(), p_O.y(), p_O.z());
      pcl::Indices idx(1);
      std::vector<float> d2(1);
      if (!p_O.allFinite() || model_tree.nearestKSearch(q, 1, idx, d2) < 1) {
        return {-1, std::numeric_limits<float>::infinity()};
      }
      return {idx[0], d2[0]};
    }
    int best = -1;
    float best_d2 = std::numeric_limits<float>::infinity();
    const size_t cell = static_cast<size_t>((z * grid_n.y() + y) * grid_n.x() + x);
    const int32_t* k = near.data() + near_begin[cell];
    for (const int32_t* end = k + near_count[cell]; k != end; ++k) {
      const float d2 = (samples[static_cast<size_t>(*k)] - p_O).squaredNorm();
      if (d2 < best_d2) best_d2 = d2, best = *k;
    }
    return {best, best_d2};
  }

  // squared distance of p_O to the nearest model sample
  float NearestSq(const Vector3f& p_O) const { return Nearest(p_O).second; }

  // The gates an estimate is accepted by, but for frame ranking's inlier gate: the error norm,
  // the bin, the pixels seen through (frame ranking's limit, or the segment's), not ambiguous.
  bool PassesAllButInliers(const PoseEstimate& e, bool by_frame) const {
    return e.error <= config.max_error && e.outside <= config.container_margin &&
           e.violations <= (by_frame ? config.frame_max_violations : config.max_violations) &&
           !e.ambiguous;
  }

  // Point-to-point ICP of points_C (in C) onto the model samples from X_OC, at most
  // `iterations` steps with correspondences within `distance` [m]; stops when a step moves
  // less than 1 µm and 1 µrad, or has fewer than 6 correspondences.
  Pose Icp(Pose X_OC, std::span<const Vector3f> points_C, double distance, int iterations) const {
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
  m.bounds = mesh_O.Bounds();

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
    m.sample_normals.push_back((b - a).cross(c - a).normalized().cast<float>());
    m.model_xyz->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()),
                                         static_cast<float>(p.z())));
  }
  m.model_tree.setInputCloud(m.model_xyz);
  m.BuildGrid();
  m.FindFaces();
  m.FindBands();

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
  return Estimate(points_W, X_WC, frame, nullptr);
}

std::optional<PoseEstimate> PoseEstimator::Estimate(std::span<const Vector3f> points_W,
                                                    const Pose& X_WC, const DepthImage* frame,
                                                    std::vector<int>* pixels) const {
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
  const bool by_frame = frame != nullptr && cfg.frame_ranking;
  const size_t k = std::min<size_t>(
      ranked.size(), static_cast<size_t>(by_frame ? cfg.frame_nearest_views : cfg.nearest_views));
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
    // (clipped at 10 mm: a point off the model's grid needs no exact distance)
    for (const Vector3f& p : score_C) s += std::min(m.Nearest(X_OC * p, false).second, clip2);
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
      const Pose turn = TurnAbout(eig.eigenvectors().col(axis), M_PI, c);
      for (size_t h = 0; h < n; ++h) {
        const Pose X_CO = turn * hypotheses[h].X_CO;
        hypotheses.push_back({score(X_CO), hypotheses[h].view, X_CO});
      }
    }
  }
  std::stable_sort(hypotheses.begin(), hypotheses.end(),
                   [](const Hypothesis& a, const Hypothesis& b) { return a.score < b.score; });
  if (by_frame) {
    // the best by the segment's points ranked again by the frame: coarse poses, so with twice
    // the tolerances
    hypotheses.resize(std::min(hypotheses.size(), static_cast<size_t>(cfg.frame_ranked)));
    for (Hypothesis& h : hypotheses) {
      if (!std::isfinite(h.score)) continue;
      h.score =
          -Explain(m.mesh, m.bounds, cfg, *frame, X_WC * h.X_CO, 2.0).Score(cfg.through_weight);
    }
    // and, when the segment is one plane, the model's planar faces laid onto it: each face the
    // segment fits on, both ways round along its major axis, centred on the segment and slid
    // to either end of the face where the segment is shorter than it (a face seen partly, its
    // part occluded or cut off by the segmentation)
    std::vector<Pose> placed = m.PlaceFaces(scene_C);
    // and onto the segment's planes, when it is not one
    for (const std::vector<Vector3f>& plane : m.Planes(scene_C, *scene.normals, cfg.frame_planes)) {
      for (const Pose& X_CO : m.PlaceFaces(plane)) placed.push_back(X_CO);
    }
    for (const Pose& X_CO : m.PlaceBands(scene_C, *scene.normals)) placed.push_back(X_CO);
    for (const Pose& X_CO : placed) {
      const double s =
          -Explain(m.mesh, m.bounds, cfg, *frame, X_WC * X_CO, 2.0).Score(cfg.through_weight);
      hypotheses.push_back({s, -1, X_CO});
    }
    std::stable_sort(hypotheses.begin(), hypotheses.end(),
                     [](const Hypothesis& a, const Hypothesis& b) { return a.score < b.score; });
  }

  PoseEstimate best;
  best.error = std::numeric_limits<double>::infinity();
  double best_cost = std::numeric_limits<double>::infinity();
  best.hypotheses = static_cast<int>(hypotheses.size());
  // the best hypotheses that differ from each other (10° or 5 mm apart) are refined
  std::vector<size_t> chosen;
  for (size_t h = 0; h < hypotheses.size() &&
                     static_cast<int>(chosen.size()) < (by_frame ? cfg.frame_refined : cfg.refined);
       ++h) {
    if (!std::isfinite(hypotheses[h].score)) break;
    bool distinct = true;
    for (const size_t c : chosen) {
      const PoseError d = ComparePoses(hypotheses[h].X_CO, hypotheses[c].X_CO, PartSymmetry{});
      if (d.rotation < 10 * M_PI / 180 && d.translation < 0.005) distinct = false;
    }
    if (distinct) chosen.push_back(h);
  }
  // ICP, point to point, in the model frame: the scene's points moved onto the model surface,
  // one stage per correspondence distance. (Point to plane diverges where the visible surface
  // is a single plane.)
  auto align = [&](Pose X_OC, const std::vector<Vector3f>& points_C,
                   std::initializer_list<double> distances) {
    for (const double corr : distances) X_OC = m.Icp(X_OC, points_C, corr, cfg.icp_iterations);
    return X_OC;
  };
  const Eigen::Isometry3f X_CWf = X_WC.inverse().cast<float>();
  struct Refined {
    double cost;  // lower is better
    Pose X_WO;
  };
  std::vector<Refined> refined;
  Explanation best_explained;
  // the starting poses: the chosen hypotheses after ICP on the segment; with a frame, the best
  // of them also turned half a turn about each of the part's own axes (through its bounding
  // box's centre) and aligned again. A face seen alone fits several faces of the part; only
  // the whole frame can tell which (the rest of the part, seen across a depth step)
  std::vector<std::pair<Pose, int>> starts;  // X_OC, view
  for (const size_t h : chosen) {
    starts.emplace_back(align(hypotheses[h].X_CO.inverse(), icp_C, {0.01, 0.004}),
                        hypotheses[h].view);
  }
  if (by_frame) {
    std::vector<std::pair<double, size_t>> by_fit;
    for (size_t i = 0; i < starts.size(); ++i) {
      by_fit.emplace_back(m.Fit(score_C, starts[i].first.cast<float>()).first, i);
    }
    std::sort(by_fit.begin(), by_fit.end());
    const size_t n = std::min<size_t>(by_fit.size(), static_cast<size_t>(cfg.flipped));
    for (size_t f = 0; f < n; ++f) {
      const auto [X_OC, view] = starts[by_fit[f].second];
      // the segment's centroid in O stays where it is (its points stay on the face of the part
      // they were fitted to, turned), or the part's centre does (they move to another face)
      const Vector3d part_centre = 0.5 * (m.bounds.lo + m.bounds.hi);
      for (const Vector3d& centre : {Vector3d(X_OC * scene.centroid.cast<double>()), part_centre}) {
        for (int axis = 0; axis < 3; ++axis) {
          // a part of revolution turned about its own axis is the same pose
          if (centre == part_centre && m.OnSymmetryAxis(axis) &&
              (part_centre - cfg.symmetry.point_O).cross(Vector3d::Unit(axis)).norm() < 1e-6) {
            continue;
          }
          const Pose flip = TurnAbout(Vector3d::Unit(axis), M_PI, centre);  // in O
          starts.emplace_back(align(flip * X_OC, icp_C, {0.01, 0.004}), view);
        }
      }
    }
  }
  // each start aligned again to the frame, and ranked (by_frame), or judged by its segment
  struct Judged {
    double cost;
    Pose X_OC;
    int view;
    Explanation ex;         // by_frame
    double violations = 0;  // without by_frame
    double outside = 0;     // Impl::Outside
  };
  constexpr double kSettled = 0.0001;  // [m], and that over 30 mm [rad]
  auto judge = [&](const Pose& X_OC_start, int view) {
    Pose X_OC = X_OC_start;
    double cost = 0, violations = 0;
    Explanation ex;
    if (by_frame) {
      // the scene's view of the pose: refined again on every point of the frame it explains
      // (a part seen in several segments, across a depth step, is fitted to all of them), then
      // ranked by the pixels it explains less those the camera sees through
      ex = Explain(m.mesh, m.bounds, cfg, *frame, X_WC * X_OC.inverse());
      for (int round = 0; round < cfg.scene_rounds && ex.points_W.size() >= 30; ++round) {
        std::vector<Vector3f> explained_C;
        explained_C.reserve(ex.points_W.size());
        for (const Vector3f& p : ex.points_W) explained_C.push_back(X_CWf * p);
        const Pose before = X_OC;
        X_OC = align(X_OC, EvenlySpread(explained_C, cfg.icp_points), {0.004});
        ex = Explain(m.mesh, m.bounds, cfg, *frame, X_WC * X_OC.inverse());
        // a round that moved the pose by less than kSettled explains the same pixels: another
        // would align it to the same points again
        const Pose moved = before.inverse() * X_OC;
        if (moved.translation().norm() < kSettled &&
            Eigen::AngleAxisd(moved.linear()).angle() < kSettled / 0.03) {
          break;
        }
      }
      cost = -ex.Score(cfg.through_weight);
    } else {
      // the segment's fit, and with a frame its visibility (the model's pixels seen through)
      const double error = m.Fit(scene_C, X_OC.cast<float>()).first;
      if (frame != nullptr)
        violations = Violations(m.mesh, cfg, *frame, X_WC * X_OC.inverse(), points_W);
      cost = error + cfg.visibility_weight * violations;
    }
    return Judged{cost, X_OC, view, std::move(ex), violations, m.Outside(X_WC * X_OC.inverse())};
  };
  std::vector<Judged> judged;
  for (const auto& [X_OC_start, view] : starts) judged.push_back(judge(X_OC_start, view));
  // impossible poses (outside the container) are not chosen while a possible one exists
  const auto some_possible = [&] {
    return std::any_of(judged.begin(), judged.end(),
                       [&](const Judged& j) { return j.outside <= cfg.container_margin; });
  };
  bool any_possible = some_possible();
  const auto excluded = [&](const Judged& j) {
    return any_possible && j.outside > cfg.container_margin;
  };
  const auto polish = [&](Judged& j) {
    const Pose X_WO = m.Polish(*frame, X_WC * j.X_OC.inverse());
    j.X_OC = X_WO.inverse() * X_WC;
    j.ex = Explain(m.mesh, m.bounds, cfg, *frame, X_WO);
    j.cost = -j.ex.Score(cfg.through_weight);
    j.outside = m.Outside(X_WO);
  };
  if (by_frame && cfg.frame_polished > 0) {
    // the best few, distinct, polished: moved by small steps while that raises the frame's
    // smooth score (ICP aligns the explained points, not the pixels at the part's edges, which
    // tell a face from its neighbour)
    std::vector<size_t> order(judged.size());
    std::iota(order.begin(), order.end(), size_t{0});
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t a, size_t b) { return judged[a].cost < judged[b].cost; });
    std::vector<size_t> polished;
    for (const size_t i : order) {
      if (static_cast<int>(polished.size()) >= cfg.frame_polished) break;
      if (excluded(judged[i])) continue;
      bool distinct = true;
      for (const size_t j : polished) {
        const PoseError d =
            ComparePoses(judged[i].X_OC.inverse(), judged[j].X_OC.inverse(), cfg.symmetry);
        if (d.rotation < 5 * M_PI / 180 && d.translation < 0.005) distinct = false;
      }
      if (!distinct) continue;
      polished.push_back(i);
      polish(judged[i]);
    }
  }
  any_possible = some_possible();  // polishing may have moved a pose out
  if (by_frame) {
    // the winner turned half a turn about each of the part's axes through the point midway
    // through the part under the segment's centroid, each aligned to the segment and judged
    // by the frame. A face seen alone fits the far face of the plate it belongs to, turned, as
    // well as it fits the near one; the frame beyond the segment (the rest of the part, seen
    // across a depth step, or seen through) tells them apart. The starts' turns are about the
    // segment's centroid (on the face itself) and the part's centre, not through the plate.
    // A turn that explains the frame better is polished and is the winner of the next round.
    // the first judged pose from `first` on with the least cost that is not excluded (or none:
    // judged.size())
    const auto best_from = [&](size_t first) {
      size_t best_i = judged.size();
      for (size_t i = first; i < judged.size(); ++i) {
        if (!excluded(judged[i]) &&
            (best_i == judged.size() || judged[i].cost < judged[best_i].cost))
          best_i = i;
      }
      return best_i;
    };
    for (int round = 0; round < cfg.frame_winner_turns; ++round) {
      const size_t best_i = best_from(0);
      if (best_i == judged.size()) break;
      const Pose X_OC = judged[best_i].X_OC;
      const int view = judged[best_i].view;
      const double to_beat = judged[best_i].cost;
      const std::optional<Vector3d> centre = m.MidPointUnder(X_OC.cast<float>() * scene.centroid);
      if (!centre) break;
      const size_t first = judged.size();
      for (int axis = 0; axis < 3; ++axis) {
        if (m.OnSymmetryAxis(axis)) continue;  // such a turn changes nothing
        const Pose flip = TurnAbout(Vector3d::Unit(axis), M_PI, *centre);  // in O
        judged.push_back(judge(align(flip * X_OC, icp_C, {0.01, 0.004}), view));
      }
      any_possible = some_possible();
      const size_t turned = best_from(first);
      if (turned == judged.size() || judged[turned].cost >= to_beat) break;
      polish(judged[turned]);
      any_possible = some_possible();
    }
  }
  for (Judged& j : judged) {
    if (excluded(j)) continue;
    const double cost = j.cost;
    const Pose& X_OC = j.X_OC;
    const int view = j.view;
    Explanation& ex = j.ex;
    // the error norm over every point of the segment
    const auto [error, inlier_fraction] = m.Fit(scene_C, X_OC.cast<float>());
    const Pose X_WO = X_WC * X_OC.inverse();
    double violations = j.violations, explained = 0;
    if (by_frame) {
      violations = ex.Violations();
      explained = ex.footprint > 0 ? ex.pixels.size() / static_cast<double>(ex.footprint) : 0.0;
    }
    refined.push_back({cost, X_WO});
    if (cost < best_cost) {
      best_cost = cost;
      best.error = error;
      best.violations = violations;
      best.explained = explained;
      best.explained_pixels = static_cast<int>(ex.pixels.size());
      best.through_pixels = ex.through;
      best.inlier_fraction = inlier_fraction;
      best.view = view;
      best.X_WO = X_WO;
      best.outside = j.outside;
      best_explained = std::move(ex);
    }
  }
  // ambiguous: another refined pose, distinct modulo the part's symmetry, explains the points
  // about as well (a flat face seen alone fits a half turn of the part, for instance)
  const double margin =
      by_frame ? cfg.ambiguity_fraction * static_cast<double>(best_explained.pixels.size())
               : cfg.ambiguity_margin;
  for (const auto& [cost, X_WO] : refined) {
    const PoseError d = ComparePoses(X_WO, best.X_WO, cfg.symmetry);
    if ((d.rotation > 5 * M_PI / 180 || d.translation > 0.005) && cost - best_cost < margin) {
      best.ambiguous = true;
    }
  }
  best.accepted = m.PassesAllButInliers(best, by_frame) &&
                  (!by_frame || best.inlier_fraction >= cfg.frame_min_inliers);
  if (pixels != nullptr) *pixels = std::move(best_explained.pixels);
  return best;
}

PoseEstimate PoseEstimator::Evaluate(std::span<const Vector3f> points_W, const Pose& X_WO,
                                     const DepthImage* frame) const {
  const Impl& m = *impl_;
  PoseEstimate e;
  e.X_WO = X_WO;
  if (points_W.empty()) return e;
  std::tie(e.error, e.inlier_fraction) = m.Fit(points_W, X_WO.inverse().cast<float>());
  if (frame != nullptr) {
    const Explanation ex = Explain(m.mesh, m.bounds, m.config, *frame, X_WO);
    if (m.config.frame_ranking) {
      e.violations = ex.Violations();
    } else {
      e.violations = Violations(m.mesh, m.config, *frame, X_WO, points_W);
    }
    e.explained = ex.footprint > 0 ? ex.pixels.size() / static_cast<double>(ex.footprint) : 0.0;
    e.explained_pixels = static_cast<int>(ex.pixels.size());
    e.through_pixels = ex.through;
  }
  e.outside = m.Outside(X_WO);
  e.accepted = m.PassesAllButInliers(e, m.config.frame_ranking);  // (no violations without a frame)
  return e;
}

std::vector<std::optional<PoseEstimate>> PoseEstimator::EstimateSegments(
    const DepthImage& frame, const std::vector<Vector3f>& cloud_W,
    std::span<const Segment> segments) const {
  const Impl& m = *impl_;
  std::vector<std::optional<PoseEstimate>> out(segments.size());
  const std::vector<int> pixel_of = CloudPixels(frame);  // cloud index -> pixel
  BINPICK_THROW_UNLESS(pixel_of.size() == cloud_W.size(),
                       "EstimateSegments: the cloud has " << cloud_W.size() << " points, the frame "
                                                          << pixel_of.size() << " returns");
  for (size_t s = 0; s < segments.size(); ++s) {
    for (const int i : segments[s].indices) {
      BINPICK_THROW_UNLESS(i >= 0 && static_cast<size_t>(i) < cloud_W.size(),
                           "EstimateSegments: segment " << s << " has point index " << i
                                                        << " outside the cloud of "
                                                        << cloud_W.size());
    }
  }
  auto points_of = [&](const std::vector<int>& segs) {
    std::vector<Vector3f> points;
    for (const int s : segs) {
      for (const int i : segments[static_cast<size_t>(s)].indices) {
        points.push_back(cloud_W[static_cast<size_t>(i)]);
      }
    }
    return points;
  };
  if (!m.config.frame_ranking) {
    // every part-sized segment on its own, all in parallel
    tbb::parallel_for(size_t{0}, segments.size(), [&](size_t s) {
      if (segments[s].part_sized)
        out[s] = Estimate(points_of({static_cast<int>(s)}), frame.X_WC, &frame);
    });
    return out;
  }

  // Frame ranking. The candidates: each part-sized segment, and each pair of segments that
  // touch in the image and together are about the part's size (SegmentFrame cuts a part at a
  // depth step or a concave edge: its base and the top of its upright, say). Largest first, as if
  // one after another (below: in parallel, committed in order). The pixels an accepted estimate
  // explains are claimed: a later candidate mostly claimed is not estimated (a piece of a part
  // found), and a later estimate mostly on claimed pixels is not accepted (the same part again,
  // or a pose in conflict with it). A pair's estimate is recorded under its larger segment
  // (`joined` names the other).
  const double kClaimed = 0.5;
  Eigen::Vector3d part = m.bounds.Size();
  std::sort(part.data(), part.data() + 3, std::greater<>());
  // a pair is a candidate when its box, along its principal axes or turned, is at most
  // pair_fraction × the part's (a bracket seen from several sides is a 3-D L; its box along its
  // principal axes can be larger than the part's)
  SegmentationConfig pair_sized;
  pair_sized.part_extents = part;
  pair_sized.min_fraction = 0;
  pair_sized.max_fraction = m.config.pair_fraction;
  const int w = frame.camera.width, h = frame.camera.height;
  std::vector<int> label(frame.depth.size(), -1);
  for (size_t s = 0; s < segments.size(); ++s) {
    for (const int i : segments[s].indices)
      label[static_cast<size_t>(pixel_of[static_cast<size_t>(i)])] = static_cast<int>(s);
  }
  std::map<std::pair<int, int>, int> touching;  // pairs of segments: pixels within 3 px
  constexpr int kReach = 3;
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const int a = label[static_cast<size_t>(v * w + u)];
      if (a < 0) continue;
      for (int dv = 0; dv <= kReach; ++dv) {
        for (int du = -kReach; du <= kReach; ++du) {
          if ((dv == 0 && du <= 0) || u + du < 0 || u + du >= w || v + dv >= h) continue;
          const int b = label[static_cast<size_t>((v + dv) * w + u + du)];
          if (b >= 0 && b != a) ++touching[std::minmax(a, b)];
        }
      }
    }
  }
  struct Candidate {
    std::vector<int> segments;  // the first is the larger
    size_t points = 0;
  };
  std::vector<Candidate> candidates;
  for (size_t s = 0; s < segments.size(); ++s) {
    if (segments[s].part_sized)
      candidates.push_back({{static_cast<int>(s)}, segments[s].indices.size()});
  }
  for (const auto& [pair, contacts] : touching) {
    if (contacts < 5) continue;
    auto [a, b] = pair;
    if (segments[static_cast<size_t>(b)].indices.size() >
        segments[static_cast<size_t>(a)].indices.size()) {
      std::swap(a, b);
    }
    std::vector<int> indices = segments[static_cast<size_t>(a)].indices;
    indices.insert(indices.end(), segments[static_cast<size_t>(b)].indices.begin(),
                   segments[static_cast<size_t>(b)].indices.end());
    if (!SegmentOf(cloud_W, indices, pair_sized).part_sized) continue;
    candidates.push_back({{a, b}, indices.size()});
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& x, const Candidate& y) { return x.points > y.points; });

  std::vector<uint8_t> claimed(frame.depth.size(), 0);
  auto claimed_fraction = [&](const std::vector<int>& pixels) {
    if (pixels.empty()) return 0.0;
    size_t n = 0;
    for (const int p : pixels) n += claimed[static_cast<size_t>(p)];
    return n / static_cast<double>(pixels.size());
  };
  auto pixels_of = [&](const Candidate& c) {
    std::vector<int> pixels;
    for (const int s : c.segments) {
      for (const int i : segments[static_cast<size_t>(s)].indices)
        pixels.push_back(pixel_of[static_cast<size_t>(i)]);
    }
    return pixels;
  };
  std::vector<uint8_t> done(segments.size(), 0);  // has an accepted estimate recorded
  // Estimated in parallel, committed in order: candidate i is judged against the claims of
  // candidates 0..i-1 only, whatever the number of threads. Each thread takes the next
  // candidate and estimates it at once, unless the claims committed so far already rule it out
  // (claims only grow, so they still will at its turn). Whoever finishes the first candidate not
  // yet committed commits it and every finished one after it. A candidate estimated early and
  // then ruled out at its turn (a piece of a pair accepted meanwhile) is dropped; its time is the
  // price of never waiting for a slower estimate.
  auto skipped = [&](const Candidate& c) {
    return done[static_cast<size_t>(c.segments[0])] || claimed_fraction(pixels_of(c)) >= kClaimed;
  };
  struct Result {
    bool finished = false, estimated = false;
    std::optional<PoseEstimate> estimate;
    std::vector<int> explained;
  };
  std::vector<Result> results(candidates.size());
  std::mutex mutex;  // guards results' flags, claimed, done, out, deferred and committed
  size_t committed = 0;
  // Rejected by the inlier gate alone: judged again once every candidate is committed, with the
  // points on pixels that accepted neighbours explain counted as explained (a neighbour's sliver
  // in the segment).
  struct Deferred {
    size_t candidate;
    PoseEstimate estimate;
    std::vector<int> explained;
  };
  std::vector<Deferred> deferred;
  const auto passes_but_inliers = [&](const PoseEstimate& e) {
    return !e.claimed && m.PassesAllButInliers(e, true) &&
           e.inlier_fraction < m.config.frame_min_inliers;
  };
  auto accept = [&](const Candidate& c, std::optional<PoseEstimate>& e,
                    const std::vector<int>& explained) {
    for (const int p : explained) claimed[static_cast<size_t>(p)] = 1;
    out[static_cast<size_t>(c.segments[0])] = std::move(e);
    for (const int other : c.segments) done[static_cast<size_t>(other)] = 1;
  };
  auto commit = [&](size_t i, const Candidate& c, Result& r) {
    if (!r.estimated || !r.estimate || skipped(c)) return;
    std::optional<PoseEstimate>& e = r.estimate;
    const size_t s = static_cast<size_t>(c.segments[0]);
    if (e->accepted && claimed_fraction(r.explained) >= kClaimed) {
      e->accepted = false;
      e->claimed = true;
    }
    if (e->accepted) {
      accept(c, e, r.explained);
    } else if (!out[s] || c.segments.size() == 1) {
      // a segment's own estimate, rejected, is kept over a rejected pair's
      if (passes_but_inliers(*e)) deferred.push_back({i, *e, std::move(r.explained)});
      out[s] = std::move(e);
    }
  };
  std::atomic<size_t> next{0};
  const int threads = std::max(1, tbb::this_task_arena::max_concurrency());
  tbb::parallel_for(0, threads, [&](int) {
    for (size_t i = next++; i < candidates.size(); i = next++) {
      const Candidate& c = candidates[i];
      Result& r = results[i];
      {
        const std::lock_guard<std::mutex> lock(mutex);
        r.estimated = !skipped(c);
      }
      if (r.estimated) {
        r.estimate = Estimate(points_of(c.segments), frame.X_WC, &frame, &r.explained);
        if (r.estimate && c.segments.size() > 1) r.estimate->joined = c.segments[1];
      }
      const std::lock_guard<std::mutex> lock(mutex);
      r.finished = true;
      for (; committed < candidates.size() && results[committed].finished; ++committed) {
        commit(committed, candidates[committed], results[committed]);
        results[committed] = Result{true, false, std::nullopt, {}};  // free it
      }
    }
  });
  BINPICK_DEMAND(committed == candidates.size());
  // the deferred, in order, until none more is accepted
  for (bool more = true; more;) {
    more = false;
    for (Deferred& d : deferred) {
      const Candidate& c = candidates[d.candidate];
      // (a pair of which one segment now has an estimate of its own is not one part)
      if (d.estimate.accepted || skipped(c) || claimed_fraction(d.explained) >= kClaimed ||
          std::any_of(c.segments.begin(), c.segments.end(),
                      [&](int seg) { return done[static_cast<size_t>(seg)] != 0; })) {
        continue;
      }
      const std::vector<Vector3f> points = points_of(c.segments);
      const std::vector<int> pixels = pixels_of(c);
      const Eigen::Isometry3f X_OW = d.estimate.X_WO.inverse().cast<float>();
      size_t neighbours = 0, own = 0;
      for (size_t k = 0; k < points.size(); ++k) {
        if (m.NearestSq(X_OW * points[k]) <= 0.003f * 0.003f) {
          ++own;
        } else {
          neighbours += claimed[static_cast<size_t>(pixels[k])];
        }
      }
      const double n = static_cast<double>(std::max<size_t>(1, points.size()));
      if ((own + neighbours) / n < m.config.frame_min_inliers) continue;
      d.estimate.accepted = true;
      d.estimate.neighbour_fraction = neighbours / n;
      std::optional<PoseEstimate> e = d.estimate;
      accept(c, e, d.explained);
      more = true;
    }
  }
  return out;
}

}  // namespace binpick::core
