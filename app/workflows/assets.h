#pragma once
/// @file
/// The assets a run reads: the assets folder, grippers, parts and their grasp databases, and the
/// default simulated cell of a part.

#include <filesystem>
#include <memory>
#include <string>

#include "core/gripper_model.h"
#include "core/part_model.h"
#include "core/sim/simulated_cell.h"
#include "storage/formats.h"
#include "storage/store.h"

namespace binpick::app {

/// The assets folder: $BINPICK_ASSETS if set, else the source tree's assets/.
std::filesystem::path AssetsDir();
/// The gripper at `path`, or assets/grippers/hironx.json when `path` is empty.
/// @throws std::runtime_error if the file cannot be read; std::invalid_argument if it is bad.
core::GripperModel LoadGripper(const std::string& path);

/// The part file of `name_or_path`: a path to a part JSON, or the name of one in assets/parts.
std::filesystem::path PartFile(const std::string& name_or_path);
/// A part with its mesh, read from its JSON and the mesh file next to it.
/// @throws std::runtime_error when a file cannot be read; std::invalid_argument when bad.
core::PartModel LoadPart(const std::string& name_or_path);
/// The mesh file a part file names in its `mesh` field (STL or PLY), beside the part file.
/// @throws std::runtime_error when the part file cannot be read; std::invalid_argument when bad.
std::filesystem::path PartMeshFile(const std::string& name_or_path);
/// "stl" or "ply", as the mesh file's extension says (any case).
/// @throws std::invalid_argument for another extension.
std::string MeshFormatOf(const std::filesystem::path& mesh_file);
/// The part a store's trials were picked with: as the store keeps it (its part file's JSON and
/// its mesh, schema 12 on), or, for a store older than that, the part file of its name
/// (LoadPart). @throws std::invalid_argument for an unknown id or a damaged stored part;
///   std::runtime_error when an older store's part has no part file here.
core::PartModel StoredPart(const storage::Store& store, int64_t part_id);
/// The grasp database file of a part: STEM.grasps.json beside its part file STEM.json.
std::filesystem::path GraspDatabaseFileOf(const std::string& name_or_path);
/// The part's grasp database. @throws std::runtime_error when missing (the message says how to
///   make it), std::invalid_argument when bad or planned for a part of another name than the
///   part file's `name`.
storage::GraspDatabaseFile LoadGraspDatabase(const std::string& name_or_path);
/// Plans the part's grasp database for the gripper (core::PlanGrasps at the simulated cell's
/// finger force), `count` grasps (0: the part's grasp_count) from `seed`, most stable first.
/// @throws std::runtime_error when no collision-free antipodal grasp is found.
storage::GraspDatabaseFile PlanGraspDatabase(const core::PartModel& part,
                                             const core::GripperModel& gripper, int count,
                                             uint64_t seed);
/// The parts dropped into a simulated pile: the piles of every run, replay and benchmark.
inline constexpr int kPartsPerPile = 9;

/// The default simulated cell for a part type with `num_parts` parts per pile.
sim::CellConfig DefaultCellConfig(const std::string& part, int num_parts,
                                  const std::string& gripper_path = "");
/// The default simulated cell for `part` with `num_parts` parts per pile.
sim::CellConfig CellConfigFor(core::PartModel part, int num_parts,
                              const std::string& gripper_path = "");
/// Makes the cell. @throws std::runtime_error with MuJoCo's message if it refuses the model.
std::unique_ptr<sim::SimulatedCell> MakeCell(const sim::CellConfig& config);

}  // namespace binpick::app
