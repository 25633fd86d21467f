// The built-in parts: closed meshes whose volume is the pieces', JSON that round-trips.
#include "core/part_model.h"

#include <numbers>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace binpick::core {
namespace {

// Signed volume by the divergence theorem: positive for a closed mesh with outward normals.
double SignedVolume(const TriangleMesh& m) {
  double v = 0;
  for (const Eigen::Vector3i& f : m.faces) {
    v += m.vertices[f[0]].dot(m.vertices[f[1]].cross(m.vertices[f[2]])) / 6;
  }
  return v;
}

// Every directed edge of a closed, consistently oriented mesh appears once, and its reverse once.
bool Closed(const TriangleMesh& m) {
  std::map<std::pair<std::array<long, 3>, std::array<long, 3>>, int> edges;
  auto key = [](const Eigen::Vector3d& p) {
    return std::array<long, 3>{std::lround(p.x() * 1e7), std::lround(p.y() * 1e7),
                               std::lround(p.z() * 1e7)};
  };
  for (const Eigen::Vector3i& f : m.faces) {
    for (int k = 0; k < 3; ++k) {
      ++edges[{key(m.vertices[f[k]]), key(m.vertices[f[(k + 1) % 3]])}];
    }
  }
  for (const auto& [e, n] : edges) {
    if (n != 1) return false;
    const auto it = edges.find({e.second, e.first});
    if (it == edges.end() || it->second != 1) return false;
  }
  return true;
}

TEST(PartModel, LBracketMeshIsClosedAndMatchesItsPiecesExactly) {
  const PartModel part = MakeBuiltInPart("l_bracket");
  EXPECT_TRUE(Closed(part.mesh));
  // base 60 x 30 x 8 mm plus upright 8 x 30 x 32 mm
  const double volume = 0.060 * 0.030 * 0.008 + 0.008 * 0.030 * 0.032;
  EXPECT_NEAR(SignedVolume(part.mesh), volume, 1e-12);
  EXPECT_NEAR(part.Mass(), 2700 * volume, 1e-12);
  const Box b = part.mesh.Bounds();
  EXPECT_NEAR(b.hi.x() - b.lo.x(), 0.060, 1e-12);
  EXPECT_NEAR(b.hi.y() - b.lo.y(), 0.030, 1e-12);
  EXPECT_NEAR(b.hi.z() - b.lo.z(), 0.040, 1e-12);
  // the centre of mass leans towards the upright (−x) and the base (−z)
  const Eigen::Vector3d com = part.CenterOfMass();
  EXPECT_LT(com.x(), 0);
  EXPECT_LT(com.z(), 0);
  EXPECT_NEAR(com.y(), 0, 1e-15);
}

TEST(PartModel, FlangedShaftMeshIsClosedAndWithinFacetingOfItsPieces) {
  const PartModel part = MakeBuiltInPart("flanged_shaft");
  EXPECT_TRUE(Closed(part.mesh));
  const double exact = std::numbers::pi * (0.020 * 0.020 * 0.008 + 0.009 * 0.009 * 0.062);
  double pieces = 0;
  for (const PartPiece& p : part.pieces) pieces += p.Volume();
  EXPECT_NEAR(pieces, exact, 1e-15);
  // a 48-gon inscribed in the circle has area (48/2π)·sin(2π/48) of the circle's
  const double ratio = 48 / (2 * std::numbers::pi) * std::sin(2 * std::numbers::pi / 48);
  EXPECT_NEAR(SignedVolume(part.mesh), exact * ratio, 1e-12);
}

TEST(PartModel, JsonRoundTripsAndBadFieldsAreNamed) {
  const PartModel part = MakeBuiltInPart("l_bracket");
  std::string mesh_file;
  const PartModel back = ParsePartModelJson(PartModelToJson(part, "l_bracket.stl"), &mesh_file);
  EXPECT_EQ(mesh_file, "l_bracket.stl");
  EXPECT_EQ(back.name, part.name);
  ASSERT_EQ(back.pieces.size(), part.pieces.size());
  for (size_t i = 0; i < part.pieces.size(); ++i) {
    EXPECT_EQ(back.pieces[i].shape, part.pieces[i].shape);
    EXPECT_TRUE(back.pieces[i].size.isApprox(part.pieces[i].size));
    EXPECT_TRUE(back.pieces[i].X_OP.isApprox(part.pieces[i].X_OP));
  }
  EXPECT_DOUBLE_EQ(back.Mass(), part.Mass());
  std::string text = PartModelToJson(part, "x.stl");
  text.replace(text.find("\"box\""), 5, "\"cone\"");
  try {
    (void)ParsePartModelJson(text, nullptr);
    FAIL() << "a cone piece was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("cone"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)MakeBuiltInPart("teapot"), std::invalid_argument);
}

TEST(PartModel, TheGraspCountIsThePartFilesWith170WhereItHasNone) {
  // the bracket lies flat, so its database is larger; the shaft keeps the paper's size
  EXPECT_EQ(MakeBuiltInPart("l_bracket").grasp_count, 1000);
  EXPECT_EQ(MakeBuiltInPart("flanged_shaft").grasp_count, 170);
  const std::string text = PartModelToJson(MakeBuiltInPart("l_bracket"), "x.stl");
  EXPECT_EQ(ParsePartModelJson(text, nullptr).grasp_count, 1000);
  // a part file written before the field, or by hand without it
  nlohmann::json j = nlohmann::json::parse(text);
  j.erase("grasp_count");
  EXPECT_EQ(ParsePartModelJson(j.dump(), nullptr).grasp_count, 170);
  for (const auto& [bad, named] :
       std::vector<std::pair<nlohmann::json, std::string>>{{0, "grasp_count 0"},
                                                           {100001, "grasp_count 100001"},
                                                           {12.5, "12.5"},
                                                           {"many", "many"}}) {
    j["grasp_count"] = bad;
    try {
      (void)ParsePartModelJson(j.dump(), nullptr);
      FAIL() << "grasp_count " << bad.dump() << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(named), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace binpick::core
