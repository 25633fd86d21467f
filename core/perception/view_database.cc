// The pose estimator's view database and model as bytes (PoseEstimator::SaveViews and the
// constructor that reads them back): what a process keeps instead of rendering and describing
// the part's 162 views again (about 1.5 s of CPU).
#include <cstring>
#include <initializer_list>
#include <string>
#include <utility>

#include "core/byte_io.h"
#include "core/error.h"
#include "core/perception/pose_internal.h"

namespace binpick::core {

namespace {

using internal::ByteReader;
using internal::ByteWriter;

constexpr char kMagic[8] = {'B', 'P', 'V', 'I', 'E', 'W', 'S', '\n'};
constexpr uint32_t kFormat = 1;

// FNV-1a, 64 bits
uint64_t Fnv(std::span<const uint8_t> bytes, uint64_t h = 14695981039346656037ull) {
  for (const uint8_t b : bytes) h = (h ^ b) * 1099511628211ull;
  return h;
}

template <typename T>
std::span<const uint8_t> BytesOf(const std::vector<T>& v) {
  return {reinterpret_cast<const uint8_t*>(v.data()), v.size() * sizeof(T)};
}

void PutSettings(ByteWriter& w, const PoseEstimationConfig& c) {
  w.Put<int32_t>(c.sphere_subdivisions);
  w.Put(c.view_distance);
  w.Put(c.voxel);
  w.Put(c.normal_radius);
  w.Put(c.cvfh_angle);
  w.Put(c.cvfh_cluster_tolerance);
  w.Put<int32_t>(c.model_points);
  w.Put<uint64_t>(c.seed);
  w.Put(c.symmetry.point_O);
  w.Put<uint8_t>(c.symmetry.axis_O.has_value());
  w.Put(c.symmetry.axis_O.value_or(Eigen::Vector3d::Zero()));
}

PoseEstimationConfig GetSettings(ByteReader& r) {
  PoseEstimationConfig c;
  c.sphere_subdivisions = r.Get<int32_t>("the settings");
  c.view_distance = r.Get<double>("the settings");
  c.voxel = r.Get<double>("the settings");
  c.normal_radius = r.Get<double>("the settings");
  c.cvfh_angle = r.Get<double>("the settings");
  c.cvfh_cluster_tolerance = r.Get<double>("the settings");
  c.model_points = r.Get<int32_t>("the settings");
  c.seed = r.Get<uint64_t>("the settings");
  c.symmetry.point_O = r.Get<Eigen::Vector3d>("the settings");
  const bool has_axis = r.Get<uint8_t>("the settings") != 0;
  const auto axis = r.Get<Eigen::Vector3d>("the settings");
  if (has_axis) c.symmetry.axis_O = axis;
  return c;
}

}  // namespace

namespace internal {

const char* DatabaseSettingDiffering(const PoseEstimationConfig& a, const PoseEstimationConfig& b) {
  const auto same_symmetry = [](const PartSymmetry& x, const PartSymmetry& y) {
    return x.point_O == y.point_O && x.axis_O.has_value() == y.axis_O.has_value() &&
           (!x.axis_O || *x.axis_O == *y.axis_O);
  };
  for (const auto& [same, name] : std::initializer_list<std::pair<bool, const char*>>{
           {a.sphere_subdivisions == b.sphere_subdivisions, "sphere_subdivisions"},
           {a.view_distance == b.view_distance, "view_distance"},
           {a.voxel == b.voxel, "voxel"},
           {a.normal_radius == b.normal_radius, "normal_radius"},
           {a.cvfh_angle == b.cvfh_angle, "cvfh_angle"},
           {a.cvfh_cluster_tolerance == b.cvfh_cluster_tolerance, "cvfh_cluster_tolerance"},
           {a.model_points == b.model_points, "model_points"},
           {a.seed == b.seed, "seed"},
           {same_symmetry(a.symmetry, b.symmetry), "symmetry"}}) {
    if (!same) return name;
  }
  return nullptr;
}

uint64_t MeshDigest(const TriangleMesh& mesh) {
  return Fnv(BytesOf(mesh.faces), Fnv(BytesOf(mesh.vertices)));
}

}  // namespace internal

std::vector<uint8_t> PoseEstimator::DatabaseKey(const TriangleMesh& mesh_O,
                                                const PoseEstimationConfig& config) {
  ByteWriter w;
  internal::PutVector(w, mesh_O.vertices);
  internal::PutVector(w, mesh_O.faces);
  PutSettings(w, config);
  return std::move(w.bytes());
}

std::vector<uint8_t> PoseEstimator::SaveViews() const {
  const Impl& m = *impl_;
  ByteWriter body;
  body.Put<uint64_t>(internal::MeshDigest(m.mesh));
  PutSettings(body, m.config);
  m.Save(body);
  body.Put<uint64_t>(m.views.size());
  for (const internal::View& v : m.views) {
    body.Put(v.X_CO.matrix());
    internal::PutVector(body, v.described.points);
    internal::PutVector(body, v.described.normals);
    internal::PutVector(body, v.described.cvfh);
    body.Put(v.described.centroid);
  }
  ByteWriter out;
  out.PutBytes({reinterpret_cast<const uint8_t*>(kMagic), sizeof(kMagic)});
  out.Put(kFormat);
  out.Put<uint64_t>(Fnv(body.bytes()));
  out.PutBytes(body.bytes());
  return std::move(out.bytes());
}

PoseEstimator::PoseEstimator(const TriangleMesh& mesh_O, const PoseEstimationConfig& config,
                             std::span<const uint8_t> saved) {
  config.Validate();
  BINPICK_THROW_UNLESS(!mesh_O.faces.empty(), "PoseEstimator: the mesh has no faces");
  mesh_O.Validate();
  try {
    ByteReader head(saved, "the view database");
    const std::span<const uint8_t> magic = head.GetBytes(sizeof(kMagic), "its magic");
    BINPICK_THROW_UNLESS(std::memcmp(magic.data(), kMagic, sizeof(kMagic)) == 0,
                         "PoseEstimator: not a view database (no BPVIEWS magic)");
    const auto format = head.Get<uint32_t>("its format");
    BINPICK_THROW_UNLESS(format == kFormat,
                         "PoseEstimator: view database format " << format << ", not " << kFormat);
    const auto checksum = head.Get<uint64_t>("its checksum");
    const std::span<const uint8_t> rest = saved.subspan(saved.size() - head.remaining());
    BINPICK_THROW_UNLESS(Fnv(rest) == checksum,
                         "PoseEstimator: the view database's checksum does not match its bytes");
    ByteReader r(rest, "the view database");
    BINPICK_THROW_UNLESS(r.Get<uint64_t>("the mesh's digest") == internal::MeshDigest(mesh_O),
                         "PoseEstimator: the view database was made of another mesh");
    const char* differing = internal::DatabaseSettingDiffering(config, GetSettings(r));
    BINPICK_THROW_UNLESS(differing == nullptr, "PoseEstimator: config."
                                                   << differing
                                                   << " differs from the view database's");
    impl_ = std::make_unique<Impl>(mesh_O, config, r);
    const auto n = r.Get<uint64_t>("the number of views");
    BINPICK_THROW_UNLESS(n > 0 && n <= r.remaining(),
                         "PoseEstimator: the view database holds " << n << " views");
    for (uint64_t i = 0; i < n; ++i) {
      internal::View v;
      v.X_CO.matrix() = r.Get<Eigen::Matrix4d>("a view's pose");
      v.described.points = internal::GetVector<Eigen::Vector3f>(r, "a view's points");
      v.described.normals = internal::GetVector<Eigen::Vector3f>(r, "a view's normals");
      v.described.cvfh = internal::GetVector<std::array<float, 308>>(r, "a view's CVFH");
      v.described.centroid = r.Get<Eigen::Vector3f>("a view's centroid");
      BINPICK_THROW_UNLESS(
          v.described.normals.size() == v.described.points.size() && !v.described.cvfh.empty(),
          "PoseEstimator: view " << i << " of the view database is malformed");
      impl_->views.push_back(std::move(v));
    }
    BINPICK_THROW_UNLESS(r.remaining() == 0, "PoseEstimator: the view database has "
                                                 << r.remaining() << " bytes after its views");
  } catch (const ModelFormatError& e) {
    throw std::invalid_argument(std::string("PoseEstimator: ") + e.what());
  }
}

}  // namespace binpick::core
