// Mesh analysis, the part checks and parts made from meshes, on analytic meshes: boxes, the
// built-in L-bracket (two boxes) and flanged shaft (two coaxial cylinders), and broken copies.
#include <numbers>

#include <gtest/gtest.h>

#include "core/mesh_analysis.h"
#include "core/part_check.h"
#include "core/part_model.h"

namespace binpick::core {
namespace {

using Eigen::Vector3d;

bool Mentions(const std::vector<std::string>& lines, const std::string& what) {
  for (const std::string& l : lines) {
    if (l.find(what) != std::string::npos) return true;
  }
  return false;
}

std::string Joined(const PartReport& r) {
  std::string all;
  for (const PartFinding& f : r.findings) all += f.text + "\n";
  return all;
}

TEST(MeshAnalysis, ABoxIsClosedWithItsVolumeAndCentreAndInsideWhereItShouldBe) {
  TriangleMesh box = MakeBoxMesh(Vector3d(0.04, 0.02, 0.01));
  box = Transformed(box, Pose(Eigen::Translation3d(0.01, -0.02, 0.03)));
  const MeshEdges e = CountEdges(box);
  EXPECT_TRUE(e.Closed());
  EXPECT_EQ(e.edges, 18);  // 12 box edges and 6 face diagonals
  EXPECT_NEAR(MeshVolume(box), 0.04 * 0.02 * 0.01, 1e-12);
  EXPECT_TRUE(MeshCentroid(box).isApprox(Vector3d(0.01, -0.02, 0.03), 1e-9));
  const MeshInsideTest inside(box);
  EXPECT_TRUE(inside.Inside(Vector3d(0.01, -0.02, 0.03)));
  EXPECT_TRUE(inside.Inside(Vector3d(0.029, -0.011, 0.0349)));
  EXPECT_FALSE(inside.Inside(Vector3d(0.031, -0.02, 0.03)));
  EXPECT_FALSE(inside.Inside(Vector3d(0.01, -0.02, 0.0351)));
  const MeshDistance distance(box);
  EXPECT_NEAR(distance.To(Vector3d(0.01, -0.02, 0.05)), 0.015, 1e-12);  // above the top face
  EXPECT_NEAR(distance.To(Vector3d(0.04, 0.0, 0.03)), std::hypot(0.01, 0.01), 1e-12);  // an edge
  // one face gone: two open edges and one of its diagonals
  box.faces.pop_back();
  const MeshEdges open = CountEdges(box);
  EXPECT_EQ(open.open, 3);
  EXPECT_FALSE(open.Closed());
  // one face turned over: its three edges run the same way as their neighbours'
  TriangleMesh turned = MakeBoxMesh(Vector3d(0.01, 0.01, 0.01));
  std::swap(turned.faces[0][1], turned.faces[0][2]);
  EXPECT_EQ(CountEdges(turned).misoriented, 3);
}

TEST(MeshAnalysis, AVoxelisedBoxOnAlignedVoxelsIsOneBoxOfItsExactSize) {
  const TriangleMesh box = MakeBoxMesh(Vector3d(0.04, 0.02, 0.01));
  const VoxelGrid g = Voxelise(box, 0.002, /*whole=*/true);
  EXPECT_EQ(g.nx, 20);
  EXPECT_EQ(g.Count(), 20 * 10 * 5);
  const std::vector<Box> boxes = DecomposeIntoBoxes(g, 8, 0);
  ASSERT_EQ(boxes.size(), 1u);
  EXPECT_TRUE(boxes[0].Size().isApprox(Vector3d(0.04, 0.02, 0.01), 1e-9));
}

TEST(MeshAnalysis, ACylinderIsSymmetricAboutItsAxisAndABoxIsNot) {
  const PartModel shaft = MakeBuiltInPart("flanged_shaft");
  Rng rng(3);
  const SymmetryEvidence about_z =
      MeasureSymmetry(shaft.mesh, Vector3d::Zero(), Vector3d::UnitZ(), 128, rng);
  EXPECT_TRUE(about_z.Symmetric()) << about_z.max_deviation;
  EXPECT_NEAR(about_z.radius, 0.02, 1e-3);
  const SymmetryEvidence about_x =
      MeasureSymmetry(shaft.mesh, Vector3d::Zero(), Vector3d::UnitX(), 128, rng);
  EXPECT_FALSE(about_x.Symmetric());
  EXPECT_GT(about_x.max_deviation, 0.01);
  const SymmetryEvidence found = FindSymmetryAxis(shaft.mesh, 128, rng);
  EXPECT_TRUE(found.Symmetric());
  EXPECT_NEAR(found.axis.z(), 1, 1e-6);
  // a square prism maps onto itself under quarter turns only: none of the angles tried
  const SymmetryEvidence prism =
      FindSymmetryAxis(MakeBoxMesh(Vector3d(0.02, 0.02, 0.06)), 128, rng);
  EXPECT_FALSE(prism.Symmetric());
}

TEST(PartCheck, TheBuiltInPartsPassWithoutAnError) {
  for (const std::string& name : BuiltInPartNames()) {
    const PartReport r = CheckPart(MakeBuiltInPart(name));
    EXPECT_TRUE(r.Ok()) << name << ":\n" << Joined(r);
    EXPECT_TRUE(r.Of(PartFinding::Level::kWarning).empty()) << name << ":\n" << Joined(r);
    EXPECT_TRUE(r.figures.edges.Closed());
    EXPECT_NEAR(r.figures.pieces_volume / r.figures.mesh_volume, 1, 0.02) << name;
    EXPECT_TRUE(Mentions(r.Of(PartFinding::Level::kNote), "mass")) << Joined(r);
  }
}

TEST(PartCheck, EachMistakeIsOneErrorNamingItsValue) {
  const PartModel bracket = MakeBuiltInPart("l_bracket");
  {  // a mesh in millimetres, pieces to match
    PartModel mm = bracket;
    for (Vector3d& v : mm.mesh.vertices) v *= 1000;
    for (PartPiece& p : mm.pieces) {
      p.size *= 1000;
      p.X_OP.translation() *= 1000;
    }
    const PartReport r = CheckPart(mm);
    EXPECT_FALSE(r.Ok());
    EXPECT_TRUE(Mentions(r.Of(PartFinding::Level::kError), "looks like millimetres")) << Joined(r);
    EXPECT_TRUE(Mentions(r.Of(PartFinding::Level::kError), "60000.0 mm")) << Joined(r);
  }
  {  // two pieces overlapping
    PartModel overlap = bracket;
    overlap.pieces[1].X_OP.translation().z() -= 0.004;
    const auto errors = CheckPart(overlap).Of(PartFinding::Level::kError);
    EXPECT_TRUE(Mentions(errors, "pieces 0 and 1 overlap by")) << errors.size();
  }
  {  // a piece 0.2 m away
    PartModel away = bracket;
    away.pieces[1].X_OP.translation().x() += 0.2;
    const auto errors = CheckPart(away).Of(PartFinding::Level::kError);
    EXPECT_TRUE(Mentions(errors, "piece 1 (box 8.00 mm x 30.0 mm x 32.0 mm")) << errors.size();
    EXPECT_TRUE(Mentions(errors, "100 % outside the mesh"));
  }
  {  // an open mesh
    PartModel open = bracket;
    open.mesh.faces.resize(open.mesh.faces.size() - 2);
    const auto errors = CheckPart(open).Of(PartFinding::Level::kError);
    EXPECT_TRUE(Mentions(errors, "mesh is not closed")) << errors.size();
  }
  const PartModel shaft = MakeBuiltInPart("flanged_shaft");
  {  // a wrong axis
    PartModel wrong = shaft;
    wrong.symmetry_axis = Vector3d::UnitX();
    const auto errors = CheckPart(wrong).Of(PartFinding::Level::kError);
    EXPECT_TRUE(Mentions(errors, "symmetry_axis (1.000, 0.000, 0.000) does not map the mesh"))
        << errors.size();
  }
  {  // an axis not declared: a warning with the evidence
    PartModel none = shaft;
    none.symmetry_axis.reset();
    const PartReport r = CheckPart(none);
    EXPECT_TRUE(r.Ok());
    EXPECT_TRUE(Mentions(r.Of(PartFinding::Level::kWarning),
                         "maps onto itself under rotation about (0.000, 0.000, 1.000)"))
        << Joined(r);
  }
}

TEST(MakePartFromMesh, TheBracketsMeshGivesItsTwoBoxes) {
  const PartModel bracket = MakeBuiltInPart("l_bracket");
  MakePartOptions o;
  o.voxel = 0.002;  // 60 x 30 x 40 mm: every face on a voxel face
  const MadePart made = MakePartFromMesh(bracket.mesh, "bracket_copy", o);
  EXPECT_EQ(made.pieces_kind, "voxel boxes");
  EXPECT_FALSE(made.part.symmetry_axis);
  ASSERT_EQ(made.part.pieces.size(), 2u);
  EXPECT_NEAR(made.part.Mass(), bracket.Mass(), 1e-9);
  EXPECT_TRUE(made.part.pieces[0].size.isApprox(Vector3d(0.06, 0.03, 0.008), 1e-9));
  const PartReport r = CheckPart(made.part);
  EXPECT_TRUE(r.Ok()) << Joined(r);
  // O at the centre of volume
  EXPECT_LT(MeshCentroid(made.part.mesh).norm(), 1e-9);
}

TEST(MakePartFromMesh, TheShaftsMeshInMillimetresGivesTwoCoaxialCylindersAndItsAxis) {
  const PartModel shaft = MakeBuiltInPart("flanged_shaft");
  TriangleMesh mm = shaft.mesh;
  for (Vector3d& v : mm.vertices) v = 1000 * v + Vector3d(5, -7, 30);  // mm, somewhere else
  MakePartOptions o;
  o.scale = 0.001;
  const MadePart made = MakePartFromMesh(mm, "shaft_copy", o);
  EXPECT_EQ(made.pieces_kind, "coaxial cylinders");
  ASSERT_TRUE(made.part.symmetry_axis);
  EXPECT_NEAR(std::abs(made.part.symmetry_axis->z()), 1, 1e-6);
  ASSERT_EQ(made.part.pieces.size(), 2u);
  double radii[2] = {made.part.pieces[0].size.x(), made.part.pieces[1].size.x()};
  std::sort(std::begin(radii), std::end(radii));
  EXPECT_NEAR(radii[0], 0.009, 0.0005);
  EXPECT_NEAR(radii[1], 0.020, 0.0005);
  EXPECT_NEAR(made.part.Mass(), shaft.Mass(), 0.05 * shaft.Mass());
  const PartReport r = CheckPart(made.part);
  EXPECT_TRUE(r.Ok()) << Joined(r);
  EXPECT_TRUE(r.Of(PartFinding::Level::kWarning).empty()) << Joined(r);
}

// A closed cylinder about z, `sides` facets around, centred at `centre`.
TriangleMesh Cylinder(double radius, double length, int sides, const Vector3d& centre) {
  TriangleMesh m;
  m.vertices = {centre - Vector3d(0, 0, length / 2), centre + Vector3d(0, 0, length / 2)};
  for (int i = 0; i < sides; ++i) {
    const double a = 2 * std::numbers::pi * i / sides;
    for (double z : {-length / 2, length / 2}) {
      m.vertices.push_back(centre + Vector3d(radius * std::cos(a), radius * std::sin(a), z));
    }
  }
  for (int i = 0; i < sides; ++i) {
    const int b0 = 2 + 2 * i, t0 = b0 + 1, b1 = 2 + 2 * ((i + 1) % sides), t1 = b1 + 1;
    m.faces.emplace_back(0, b1, b0);
    m.faces.emplace_back(1, t0, t1);
    m.faces.emplace_back(b0, b1, t1);
    m.faces.emplace_back(b0, t1, t0);
  }
  return m;
}

TEST(MakePartFromMesh, APlainCylinderIsTheSameEndOverEndAndItsPosesCompareSo) {
  const MadePart made =
      MakePartFromMesh(Cylinder(0.014, 0.025, 64, Vector3d(0.1, 0.2, 0.3)), "puck");
  ASSERT_TRUE(made.part.symmetry_axis);
  EXPECT_TRUE(made.part.symmetry_flip);
  ASSERT_EQ(made.part.pieces.size(), 1u);
  EXPECT_NEAR(made.part.pieces[0].size.z(), 0.025, 0.0002);
  const PartReport r = CheckPart(made.part);
  EXPECT_TRUE(r.Ok() && r.Of(PartFinding::Level::kWarning).empty()) << Joined(r);
  // undeclared, the flip is a warning; declared on the flanged shaft, an error
  PartModel undeclared = made.part;
  undeclared.symmetry_flip = false;
  EXPECT_TRUE(Mentions(CheckPart(undeclared).Of(PartFinding::Level::kWarning),
                       "no symmetry_flip, but the mesh maps onto itself turned end over end"));
  PartModel shaft = MakeBuiltInPart("flanged_shaft");
  EXPECT_FALSE(MakePartFromMesh(shaft.mesh, "shaft").part.symmetry_flip);
  shaft.symmetry_flip = true;
  EXPECT_TRUE(Mentions(CheckPart(shaft).Of(PartFinding::Level::kError), "symmetry_flip: turned"));
  // the part file keeps it, and refuses it without an axis
  std::string mesh_file;
  EXPECT_TRUE(ParsePartModelJson(PartModelToJson(made.part, "puck.stl"), &mesh_file).symmetry_flip);
  PartModel no_axis = made.part;
  no_axis.symmetry_axis.reset();
  EXPECT_THROW(no_axis.Validate(), std::invalid_argument);
  // poses of a part turned end over end are the same pose modulo its symmetry
  const PartSymmetry s = made.part.Symmetry();
  Pose turned = Pose::Identity();
  turned.linear() = Eigen::AngleAxisd(std::numbers::pi, Vector3d::UnitX()).toRotationMatrix();
  EXPECT_NEAR(ComparePoses(turned, Pose::Identity(), s).rotation, 0, 1e-9);
  PartSymmetry axis_only = s;
  axis_only.end_flip = false;
  EXPECT_NEAR(ComparePoses(turned, Pose::Identity(), axis_only).rotation, std::numbers::pi, 1e-9);
}

}  // namespace
}  // namespace binpick::core
