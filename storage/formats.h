#pragma once
/// @file
/// The text formats of the command line (docs/formats.md): grasps JSON and feature CSV.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/discriminator.h"
#include "core/features.h"
#include "core/grasp_selection.h"
#include "core/gripper_model.h"
#include "core/robot_cell.h"

namespace binpick::storage {

/// Parses a grasps file: {"format": "binpick-grasps", "version": 1, "grasps": [ ... ]} where
/// each grasp has "position" [x, y, z] (m, world), "quaternion" [w, x, y, z], and either
/// "grasp_opening" (m) or "finger_joint_angles" [θ1, θ2] (rad, through `gripper`);
/// "preshape_opening" defaults to the gripper's.
/// @throws std::invalid_argument naming the grasp and field at fault.
std::vector<core::Grasp> ParseGraspsJson(std::string_view text, const core::GripperModel& gripper);

/// The grasps file text for `grasps`.
std::string GraspsToJson(const std::vector<core::Grasp>& grasps);

/// A cell's description as JSON: {"name", "simulated", "part", "part_mesh_sha256",
/// "num_parts", "bin": {inner_x, inner_y, wall_height, wall_thickness, floor_thickness},
/// "gripper": {the gripper format}, "camera": {width, height, fx, fy, cx, cy},
/// "X_WC": {"translation": [3], "rotation": [9, row-major]}, "digest"} (docs/formats.md).
/// Numbers with 17 significant digits: an exact round trip.
std::string CellInfoToJson(const core::CellInfo& cell);
/// Parses CellInfoToJson's text (extra keys, such as a recording's "format", are ignored).
/// @throws std::invalid_argument naming the field at fault.
core::CellInfo ParseCellInfoJson(std::string_view text);

/// A part's grasp database as a file (format "binpick-grasp-database", docs/formats.md).
struct GraspDatabaseFile {
  std::string part;                       ///< the part's name
  std::string gripper;                    ///< the gripper's name
  uint64_t seed = 0;                      ///< the planner's seed
  std::vector<core::GraspRecord> grasps;  ///< X_OG, finger joint angles, stability index
  std::vector<double> widths;             ///< part section between the contacts [m]
};
/// The JSON text of a grasp database (numbers with 17 significant digits: exact round trip).
std::string GraspDatabaseToJson(const GraspDatabaseFile& db);
/// Parses GraspDatabaseToJson's text. @throws std::invalid_argument naming the grasp and field.
GraspDatabaseFile ParseGraspDatabaseJson(std::string_view text);

/// A feature table: one row per trial, with its label (+1, −1).
struct FeatureTable {
  core::FeatureLayout layout;
  std::vector<core::SweptVolumeFeatures> rows;
  std::vector<int> labels;
  std::vector<int64_t> trial_ids;  ///< optional: a `trial` column when non-empty
  std::vector<std::optional<core::Prediction>>
      predictions;  ///< optional: `predicted,score` columns
};

/// CSV text: a comment line with the layout, a header
/// `[trial,]n,sum_h,sum_d,hist_h0_d0,…,hist_h{bz-1}_d{by-1},label[,predicted,score]`, then one
/// row per trial with label `success` or `failure`.
std::string FeatureTableToCsv(const FeatureTable& table);

/// Parses FeatureTableToCsv's text. Labels may be success/failure, 1/-1 or 1/0.
/// @throws std::invalid_argument naming the line and column at fault.
FeatureTable ParseFeatureCsv(std::string_view text);

}  // namespace binpick::storage
