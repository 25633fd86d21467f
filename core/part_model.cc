#include "core/part_model.h"

#include <cmath>
#include <numbers>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/error.h"

namespace binpick::core {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

// Adds triangle (a, b, c), flipped if needed so that its normal points along `outward`.
void AddOriented(TriangleMesh& mesh, const Vector3d& a, const Vector3d& b, const Vector3d& c,
                 const Vector3d& outward) {
  const int base = static_cast<int>(mesh.vertices.size());
  mesh.vertices.push_back(a);
  const bool flip = (b - a).cross(c - a).dot(outward) < 0;
  mesh.vertices.push_back(flip ? c : b);
  mesh.vertices.push_back(flip ? b : c);
  mesh.faces.emplace_back(base, base + 1, base + 2);
}

// The solid swept by a counter-clockwise polygon in the (x, z) plane extruded over
// y in [-width/2, width/2]. The caps are fanned from vertex 0, so the polygon must be
// star-shaped from it (true of the L profile).
TriangleMesh Extrude(const std::vector<Vector2d>& polygon_xz, double width) {
  TriangleMesh mesh;
  const double y0 = -width / 2, y1 = width / 2;
  auto at = [](const Vector2d& p, double y) { return Vector3d(p.x(), y, p.y()); };
  const int n = static_cast<int>(polygon_xz.size());
  for (int i = 1; i + 1 < n; ++i) {
    AddOriented(mesh, at(polygon_xz[0], y1), at(polygon_xz[i], y1), at(polygon_xz[i + 1], y1),
                Vector3d::UnitY());
    AddOriented(mesh, at(polygon_xz[0], y0), at(polygon_xz[i], y0), at(polygon_xz[i + 1], y0),
                -Vector3d::UnitY());
  }
  for (int i = 0; i < n; ++i) {
    const Vector2d& p = polygon_xz[i];
    const Vector2d& q = polygon_xz[(i + 1) % n];
    const Vector2d d = q - p;
    const Vector3d outward(d.y(), 0, -d.x());  // right of the edge of a CCW polygon
    AddOriented(mesh, at(p, y0), at(q, y0), at(q, y1), outward);
    AddOriented(mesh, at(p, y0), at(q, y1), at(p, y1), outward);
  }
  return mesh;
}

// The solid of revolution about z of a profile (r, z) that starts and ends on the axis and
// runs counter-clockwise in the (r, z) half-plane.
TriangleMesh Revolve(const std::vector<Vector2d>& profile_rz, int segments) {
  TriangleMesh mesh;
  auto at = [](const Vector2d& p, double angle) {
    return Vector3d(p.x() * std::cos(angle), p.x() * std::sin(angle), p.y());
  };
  for (int s = 0; s < segments; ++s) {
    const double a0 = 2 * std::numbers::pi * s / segments;
    const double a1 = 2 * std::numbers::pi * (s + 1) / segments;
    const double am = (a0 + a1) / 2;
    for (size_t i = 0; i + 1 < profile_rz.size(); ++i) {
      const Vector2d& p = profile_rz[i];
      const Vector2d& q = profile_rz[i + 1];
      const Vector2d d = q - p;
      const Vector2d n_rz(d.y(), -d.x());
      const Vector3d outward(n_rz.x() * std::cos(am), n_rz.x() * std::sin(am), n_rz.y());
      if (p.x() > 0) AddOriented(mesh, at(p, a0), at(p, a1), at(q, a1), outward);
      if (q.x() > 0) AddOriented(mesh, at(p, a0), at(q, a1), at(q, a0), outward);
    }
  }
  return mesh;
}

PartPiece BoxPiece(const Vector3d& size, const Vector3d& centre) {
  PartPiece piece;
  piece.shape = PartPiece::Shape::kBox;
  piece.size = size;
  piece.X_OP.translation() = centre;
  return piece;
}

PartPiece CylinderPiece(double radius, double length, const Vector3d& centre) {
  PartPiece piece;
  piece.shape = PartPiece::Shape::kCylinder;
  piece.size = Vector3d(radius, radius, length);
  piece.X_OP.translation() = centre;
  return piece;
}

// L-bracket: a 60 × 30 mm base plate and a 40 mm high upright, both 8 mm thick; frame O at
// the centre of the bounding box, the base along x, the upright at x = −30 mm, width along y.
PartModel MakeLBracket() {
  const double length = 0.060, height = 0.040, width = 0.030, t = 0.008;
  PartModel part;
  part.name = "l_bracket";
  part.description = "L-bracket, aluminium: base 60 x 30 x 8 mm, upright 40 mm high and 8 mm thick";
  const Vector2d o(-length / 2, -height / 2);  // bounding-box corner in (x, z)
  const std::vector<Vector2d> profile = {o + Vector2d(0, 0),      o + Vector2d(length, 0),
                                         o + Vector2d(length, t), o + Vector2d(t, t),
                                         o + Vector2d(t, height), o + Vector2d(0, height)};
  part.mesh = Extrude(profile, width);
  part.pieces.push_back(BoxPiece({length, width, t}, {0, 0, -height / 2 + t / 2}));
  part.pieces.push_back(BoxPiece({t, width, height - t},
                                 {-length / 2 + t / 2, 0, -height / 2 + t + (height - t) / 2}));
  part.grasp_count = 1000;  // it lies flat: most grasps meet the bin (PartModel::grasp_count)
  return part;
}

// Flanged shaft: a Ø18 mm shaft 62 mm long on a Ø40 × 8 mm flange; frame O at the centre of the
// bounding box, axis along z, the flange at the −z end.
PartModel MakeFlangedShaft() {
  const double shaft_r = 0.009, flange_r = 0.020, flange_t = 0.008, total = 0.070;
  PartModel part;
  part.name = "flanged_shaft";
  part.description =
      "flanged shaft, aluminium: shaft 18 mm diameter, flange 40 mm diameter x 8 mm, 70 mm long";
  const double z0 = -total / 2, z1 = z0 + flange_t, z2 = total / 2;
  part.mesh =
      Revolve({{0, z0}, {flange_r, z0}, {flange_r, z1}, {shaft_r, z1}, {shaft_r, z2}, {0, z2}}, 48);
  part.pieces.push_back(CylinderPiece(flange_r, flange_t, {0, 0, (z0 + z1) / 2}));
  part.pieces.push_back(CylinderPiece(shaft_r, z2 - z1, {0, 0, (z1 + z2) / 2}));
  part.symmetry_axis = Vector3d::UnitZ();
  return part;
}

nlohmann::json PoseJson(const Pose& X) {
  const Eigen::Quaterniond q(X.linear());
  const Vector3d p = X.translation();
  return {{"position", {p.x(), p.y(), p.z()}}, {"quaternion", {q.w(), q.x(), q.y(), q.z()}}};
}

Vector3d Vec3(const nlohmann::json& j, const std::string& what) {
  BINPICK_THROW_UNLESS(j.is_array() && j.size() == 3,
                       "part field '" << what << "' must be 3 numbers");
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

}  // namespace

double PartPiece::Volume() const {
  if (shape == Shape::kBox) return size.x() * size.y() * size.z();
  return std::numbers::pi * size.x() * size.x() * size.z();
}

double PartModel::Mass() const {
  double volume = 0;
  for (const PartPiece& p : pieces) volume += p.Volume();
  return density * volume;
}

Eigen::Vector3d PartModel::CenterOfMass() const {
  double volume = 0;
  Vector3d moment = Vector3d::Zero();
  for (const PartPiece& p : pieces) {
    volume += p.Volume();
    moment += p.Volume() * p.X_OP.translation();
  }
  BINPICK_DEMAND(volume > 0);
  return moment / volume;
}

void PartModel::Validate() const {
  BINPICK_THROW_UNLESS(!name.empty(), "part name is empty");
  BINPICK_THROW_UNLESS(std::isfinite(density) && density > 0,
                       "part '" << name << "': density " << density << " must be positive");
  BINPICK_THROW_UNLESS(std::isfinite(friction) && friction > 0,
                       "part '" << name << "': friction " << friction << " must be positive");
  BINPICK_THROW_UNLESS(!pieces.empty(), "part '" << name << "' has no collision pieces");
  for (size_t i = 0; i < pieces.size(); ++i) {
    const PartPiece& p = pieces[i];
    BINPICK_THROW_UNLESS(p.size.allFinite() && (p.size.array() > 0).all(),
                         "part '" << name << "': piece " << i << " size " << p.size.transpose()
                                  << " must be positive");
    BINPICK_THROW_UNLESS(p.shape == PartPiece::Shape::kBox || p.size.x() == p.size.y(),
                         "part '" << name << "': cylinder piece " << i << " needs equal radii, got "
                                  << p.size.x() << " and " << p.size.y());
    BINPICK_THROW_UNLESS(p.X_OP.matrix().allFinite(),
                         "part '" << name << "': piece " << i << " pose is not finite");
  }
  BINPICK_THROW_UNLESS(
      grasp_count >= 1 && grasp_count <= 100000,
      "part '" << name << "': grasp_count " << grasp_count << " must be in [1, 100000]");
  BINPICK_THROW_UNLESS(!symmetry_flip || symmetry_axis,
                       "part '" << name << "': symmetry_flip needs a symmetry_axis");
  if (!mesh.faces.empty()) mesh.Validate();
}

std::vector<std::string> BuiltInPartNames() { return {"l_bracket", "flanged_shaft"}; }

PartModel MakeBuiltInPart(std::string_view name) {
  if (name == "l_bracket") return MakeLBracket();
  if (name == "flanged_shaft") return MakeFlangedShaft();
  BINPICK_THROW_UNLESS(false,
                       "unknown built-in part '" << name << "' (known: l_bracket, flanged_shaft)");
  return {};
}

std::string PartModelToJson(const PartModel& part, std::string_view mesh_file) {
  nlohmann::ordered_json j;
  j["format"] = "binpick-part";
  j["version"] = 1;
  j["name"] = part.name;
  j["description"] = part.description;
  j["mesh"] = std::string(mesh_file);
  j["units"] = "m";
  j["density"] = part.density;
  j["friction"] = part.friction;
  j["mass"] = part.Mass();
  j["grasp_count"] = part.grasp_count;
  nlohmann::json pieces = nlohmann::json::array();
  for (const PartPiece& p : part.pieces) {
    nlohmann::json jp = PoseJson(p.X_OP);
    jp["shape"] = p.shape == PartPiece::Shape::kBox ? "box" : "cylinder";
    if (p.shape == PartPiece::Shape::kBox) {
      jp["size"] = {p.size.x(), p.size.y(), p.size.z()};
    } else {
      jp["radius"] = p.size.x();
      jp["length"] = p.size.z();
    }
    pieces.push_back(jp);
  }
  j["pieces"] = pieces;
  if (part.symmetry_axis) {
    const Vector3d& a = *part.symmetry_axis;
    j["symmetry_axis"] = {a.x(), a.y(), a.z()};
    if (part.symmetry_flip) j["symmetry_flip"] = true;
  }
  return j.dump(2) + "\n";
}

PartModel ParsePartModelJson(std::string_view json_text, std::string* mesh_file) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(json_text);
  } catch (const nlohmann::json::exception& e) {
    BINPICK_THROW_UNLESS(false, "part file is not JSON: " << e.what());
  }
  BINPICK_THROW_UNLESS(
      j.value("format", "") == "binpick-part",
      "part file format must be 'binpick-part', got '" << j.value("format", "") << "'");
  BINPICK_THROW_UNLESS(j.value("version", 0) == 1,
                       "part file version " << j.value("version", 0) << " is not supported (1)");
  PartModel part;
  try {
    part.name = j.at("name").get<std::string>();
    const std::string units = j.value("units", "m");
    BINPICK_THROW_UNLESS(units == "m", "part field 'units' is '"
                                           << units
                                           << "': a part file's lengths and mesh are in metres "
                                              "('binpick part new MESH --units "
                                           << units << "' converts a mesh)");
    part.description = j.value("description", "");
    part.density = j.at("density").get<double>();
    part.friction = j.at("friction").get<double>();
    if (j.contains("grasp_count")) {
      const nlohmann::json& n = j.at("grasp_count");
      BINPICK_THROW_UNLESS(n.is_number_integer(),
                           "part field 'grasp_count' must be an integer, got " << n.dump());
      part.grasp_count = n.get<int>();
    }
    if (mesh_file != nullptr) *mesh_file = j.at("mesh").get<std::string>();
    for (const nlohmann::json& jp : j.at("pieces")) {
      PartPiece p;
      const std::string shape = jp.at("shape").get<std::string>();
      if (shape == "box") {
        p.shape = PartPiece::Shape::kBox;
        p.size = Vec3(jp.at("size"), "size");
      } else if (shape == "cylinder") {
        p.shape = PartPiece::Shape::kCylinder;
        const double r = jp.at("radius").get<double>();
        p.size = Vector3d(r, r, jp.at("length").get<double>());
      } else {
        BINPICK_THROW_UNLESS(false, "part piece shape '" << shape << "' is not box or cylinder");
      }
      const nlohmann::json& q = jp.at("quaternion");
      BINPICK_THROW_UNLESS(q.is_array() && q.size() == 4, "piece quaternion must be 4 numbers");
      p.X_OP =
          PoseFromPositionQuaternion(Vec3(jp.at("position"), "position"),
                                     Eigen::Quaterniond(q[0].get<double>(), q[1].get<double>(),
                                                        q[2].get<double>(), q[3].get<double>()));
      part.pieces.push_back(p);
    }
    if (j.contains("symmetry_axis")) {
      const Vector3d a = Vec3(j.at("symmetry_axis"), "symmetry_axis");
      BINPICK_THROW_UNLESS(
          std::abs(a.norm() - 1) < 1e-6,
          "part field 'symmetry_axis' must be a unit vector, got norm " << a.norm());
      part.symmetry_axis = a;
    }
    if (j.contains("symmetry_flip")) {
      BINPICK_THROW_UNLESS(
          j.at("symmetry_flip").is_boolean(),
          "part field 'symmetry_flip' must be true or false, got " << j.at("symmetry_flip").dump());
      part.symmetry_flip = j.at("symmetry_flip").get<bool>();
      BINPICK_THROW_UNLESS(!part.symmetry_flip || part.symmetry_axis,
                           "part field 'symmetry_flip' needs a 'symmetry_axis'");
    }
  } catch (const nlohmann::json::exception& e) {
    BINPICK_THROW_UNLESS(false, "part file field: " << e.what());
  }
  part.Validate();
  return part;
}

}  // namespace binpick::core
