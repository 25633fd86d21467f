// binpick part new / part check: a part of one's own from a CAD mesh, and the checks every part
// file passes (docs/parts.md).
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "app/cli/commands.h"
#include "app/report/part_picture.h"
#include "app/workflows/assets.h"
#include "core/file_io.h"
#include "core/part_check.h"
#include "storage/cloud_io.h"
#include "storage/formats.h"

namespace binpick::app {
namespace {

namespace fs = std::filesystem;

void Check(const core::Result<core::Unit>& r) {
  if (!r) throw std::runtime_error(r.error());
}

struct NewOptions {
  std::string mesh, name, units = "m", out, gripper, description;
  double density = 2700, friction = 0.8, voxel = 0;
  int max_pieces = 24, grasps = 170;
  uint64_t seed = 1;
  bool force = false, picture = true;
};

double MetresPer(const std::string& units) {
  if (units == "m") return 1;
  if (units == "mm") return 0.001;
  if (units == "inch") return 0.0254;
  throw std::invalid_argument("--units " + units + ": must be m, mm or inch");
}

// Prints the findings, one a line, errors first; returns the number of errors.
int PrintFindings(const std::vector<core::PartFinding>& findings, const std::string& what) {
  int errors = 0;
  for (auto level : {core::PartFinding::Level::kError, core::PartFinding::Level::kWarning,
                     core::PartFinding::Level::kNote}) {
    for (const core::PartFinding& f : findings) {
      if (f.level != level) continue;
      const char* tag = level == core::PartFinding::Level::kError     ? "error"
                        : level == core::PartFinding::Level::kWarning ? "warning"
                                                                      : "note";
      std::cout << what << ": " << tag << ": " << f.text << "\n";
      errors += level == core::PartFinding::Level::kError;
    }
  }
  return errors;
}

std::string Mm(double m) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(1) << m * 1000 << " mm";
  return s.str();
}

void WritePicture(const core::PartModel& part, const fs::path& file) {
  auto picture = PartPicture(part);
  if (!picture) {
    std::cout << "no picture: " << picture.error() << "\n";
    return;
  }
  Check(render::WritePng(file, picture.value()));
  std::cout << "wrote " << file.string() << " (the pieces over the translucent mesh)\n";
}

void PartNew(const NewOptions& o) {
  // everything that can fail on bad input fails before a file is written
  const double scale = MetresPer(o.units);
  if (o.name.empty() || o.name.find_first_of("/\\ .") != std::string::npos) {
    throw std::invalid_argument("--name '" + o.name +
                                "': a part name is one word without '/', '.' or spaces");
  }
  const fs::path dir = o.out.empty() ? fs::path(o.name) : fs::path(o.out);
  const fs::path json = dir / (o.name + ".json"), stl = dir / (o.name + ".stl"),
                 grasps = dir / (o.name + ".grasps.json"), png = dir / (o.name + ".png");
  for (const fs::path& f : {json, stl, grasps}) {
    if (fs::exists(f) && !o.force) {
      throw std::invalid_argument(f.string() + " exists already (--force replaces it)");
    }
  }
  auto mesh = storage::ReadMesh(o.mesh);
  if (!mesh) throw std::runtime_error(mesh.error());
  const core::GripperModel gripper = LoadGripper(o.gripper);
  core::MakePartOptions m;
  m.scale = scale;
  m.density = o.density;
  m.friction = o.friction;
  m.voxel = o.voxel;
  m.max_pieces = o.max_pieces;
  m.seed = o.seed;
  core::MadePart made = core::MakePartFromMesh(mesh.value(), o.name, m);
  core::PartModel& part = made.part;
  part.grasp_count = o.grasps;
  part.description = o.description.empty()
                         ? "made by binpick part new from " + fs::path(o.mesh).filename().string()
                         : o.description;
  std::cout << "read " << o.mesh << ": " << mesh.value().faces.size() << " triangles in " << o.units
            << "; O moved to the centre of volume, " << Mm(made.moved_by.x()) << ", "
            << Mm(made.moved_by.y()) << ", " << Mm(made.moved_by.z())
            << " from the mesh's origin\n";
  const core::SymmetryEvidence& e = made.symmetry;
  // rounded to what is printed, so that no "-0.000" appears
  const Eigen::Vector3d axis =
      ((e.axis * 1000).array().round() / 1000).matrix() + Eigen::Vector3d::Zero();
  std::cout << std::fixed << std::setprecision(3)
            << "symmetry: " << (e.Symmetric() ? "axis (" : "none; best principal axis (")
            << axis.x() + 0.0 << ", " << axis.y() + 0.0 << ", " << axis.z() + 0.0
            << "), the surface rotated about it moves up to " << Mm(e.max_deviation)
            << " (tolerance " << Mm(e.tolerance) << ", " << e.rotations << " rotations of "
            << e.samples << " surface points)\n";
  if (made.flip) {
    std::cout << "end over end: " << (made.flip->Symmetric() ? "the same" : "not the same")
              << " (a half turn moves the surface up to " << Mm(made.flip->max_deviation)
              << ", tolerance " << Mm(made.flip->tolerance) << ")\n";
  }
  std::cout << "pieces: " << part.pieces.size() << " " << made.pieces_kind << " at "
            << Mm(made.voxel) << "\n";
  const core::PartReport report = core::CheckPart(part);
  const int errors = PrintFindings(report.findings, o.name);
  if (errors > 0) {
    throw std::runtime_error(o.mesh + ": " + std::to_string(errors) +
                             " errors above; nothing written");
  }
  const storage::GraspDatabaseFile db = PlanGraspDatabase(part, gripper, o.grasps, o.seed);
  std::cout << "grasps: the planner found " << db.grasps.size() << " of the " << o.grasps
            << " asked for (" << gripper.name << ")\n";
  fs::create_directories(dir);
  Check(storage::WriteMeshStl(stl, part.mesh));
  Check(core::WriteTextFileAtomic(grasps, storage::GraspDatabaseToJson(db)));
  Check(core::WriteTextFileAtomic(json, core::PartModelToJson(part, stl.filename().string())));
  std::cout << "wrote " << json.string() << ", " << stl.filename().string() << " (metres) and "
            << grasps.filename().string() << "\n";
  if (o.picture) WritePicture(part, png);
  std::cout << "next: binpick part check " << json.string()
            << "; binpick collect STORE --part-type " << json.string()
            << " --trials 20 --fresh-pile\n";
}

void PartCheckCommand(const std::string& part_arg, bool picture) {
  const fs::path file = PartFile(part_arg);
  const std::string what = file.filename().string();
  std::vector<core::PartFinding> findings;
  using L = core::PartFinding::Level;
  core::PartModel part;
  try {
    part = LoadPart(part_arg);
  } catch (const std::exception& e) {
    findings.push_back({L::kError, e.what()});
    PrintFindings(findings, what);
    throw std::runtime_error(what + ": cannot be read as a part");
  }
  const fs::path mesh_file = PartMeshFile(part_arg);
  if (file.stem().string() != part.name) {
    findings.push_back({L::kWarning, "name '" + part.name + "' is not the file's stem '" +
                                         file.stem().string() + "': --part-type " + part.name +
                                         " will not find it; give the file's path"});
  }
  if (mesh_file.stem().string() != part.name) {
    findings.push_back({L::kNote, "mesh " + mesh_file.filename().string() + " (its stem is not '" +
                                      part.name + "'; the part file's mesh field is what counts)"});
  }
  const core::PartReport report = core::CheckPart(part);
  findings.insert(findings.end(), report.findings.begin(), report.findings.end());
  try {
    const storage::GraspDatabaseFile db = LoadGraspDatabase(part_arg);
    findings.push_back({L::kNote, "grasp database " + GraspDatabaseFileOf(part_arg).string() +
                                      ": " + std::to_string(db.grasps.size()) + " grasps"});
  } catch (const std::runtime_error& e) {
    findings.push_back({L::kWarning, std::string("no grasp database: ") + e.what()});
  } catch (const std::invalid_argument& e) {
    findings.push_back({L::kError, e.what()});
  }
  const int errors = PrintFindings(findings, what);
  if (picture) WritePicture(part, file.parent_path() / (file.stem().string() + ".png"));
  if (errors > 0) throw std::runtime_error(what + ": " + std::to_string(errors) + " errors above");
  std::cout << what << ": no errors\n";
}

}  // namespace

void RegisterPartCommands(CLI::App& app) {
  CLI::App* part = app.add_subcommand(
      "part", "A part of one's own from a CAD mesh, and the checks of a part file (docs/parts.md)");
  part->require_subcommand(1);
  auto o = std::make_shared<NewOptions>();
  CLI::App* make = part->add_subcommand(
      "new",
      "Make a part from a mesh (STL or PLY): the mesh in metres with O at its centre of volume, "
      "collision pieces inside it (coaxial cylinders for a solid of revolution, else boxes of "
      "voxels), its symmetry axis where it has one, its mass and its grasp database, and a "
      "picture of the pieces over the mesh; every check of 'part check' first");
  make->add_option("MESH", o->mesh, "The CAD export: .stl or .ply")->required();
  make->add_option("--name", o->name, "The part's name (also its files' stem)")->required();
  make->add_option("--units", o->units, "The mesh's units: m, mm or inch")
      ->check(CLI::IsMember({"m", "mm", "inch"}))
      ->capture_default_str();
  make->add_option("--out", o->out, "Folder to write to (default: ./NAME)");
  make->add_option("--density", o->density,
                   "Material density [kg/m³] (aluminium 2700, steel "
                   "7850, ABS 1050)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  make->add_option("--friction", o->friction, "Sliding friction coefficient")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  make->add_option("--voxel", o->voxel,
                   "Voxel edge of the box pieces [m] (default: the largest "
                   "extent / 64)")
      ->check(CLI::PositiveNumber);
  make->add_option("--max-pieces", o->max_pieces, "Collision pieces at most")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  make->add_option("--grasps", o->grasps, "Grasps to plan (170: the paper's d = 172)")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  make->add_option("--gripper", o->gripper, "Gripper JSON (default assets/grippers/hironx.json)");
  make->add_option("--description", o->description, "One line for people");
  make->add_option("--seed", o->seed, "Seed of the symmetry samples and the grasp planner")
      ->capture_default_str();
  make->add_flag("--force", o->force, "Replace the part's files if they exist");
  make->add_flag("!--no-picture", o->picture, "Write no picture");
  make->callback([o] { PartNew(*o); });

  auto target = std::make_shared<std::string>();
  auto picture = std::make_shared<bool>(false);
  CLI::App* check = part->add_subcommand(
      "check",
      "Check a part file: units and a size plausible for the bin, a closed mesh (open edges "
      "counted), pieces that neither overlap nor leave the mesh, the declared symmetry, the "
      "names and the mesh field. One line a finding; exit code 1 on any error");
  check->add_option("PART", *target, "A part JSON, or the name of one in assets/parts")->required();
  check->add_flag("--picture", *picture, "Also write PART.png: the pieces over the mesh");
  check->callback([target, picture] { PartCheckCommand(*target, *picture); });
}

}  // namespace binpick::app
