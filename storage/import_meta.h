#pragma once
/// @file
/// The meta file of `binpick import` (docs/storage.md#import): what it says of a trial, read
/// and checked whole before the store is touched.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/geometry.h"
#include "core/gripper_model.h"
#include "storage/store.h"

namespace binpick::storage {

/// The trial's target as the meta file gives it: a pose in W and the part, named (a part of
/// the store) or as a mesh file (relative to the meta file's folder).
struct ImportTarget {
  core::Pose X_WO = core::Pose::Identity();
  double error = 0;                 ///< the pose's error when known [m]
  std::optional<std::string> part;  ///< "part": a part of the store, by name
  std::optional<std::string> mesh;  ///< "mesh": an STL or PLY file
};

/// Everything a meta file sets; what it leaves out stays unset.
struct ImportMeta {
  std::optional<Outcome> outcome;
  std::optional<Label> label;
  std::optional<TrialSource> source;
  std::optional<core::Grasp> grasp;  ///< the executed grasp, in W
  std::optional<ImportTarget> target;
  std::vector<ContactRecord> contacts;
  /// "result" with "target_push", "lost_phase", "lost_slip", "hand_force", "stop_phase", and
  /// the first cause named from them and the contacts; set when "result" is given.
  std::optional<PickRecord> pick;
};

/// Parses the meta file's text. `where` names it in errors; `gripper` reads the grasp.
/// @throws std::invalid_argument, one line naming the file and the bad value: text that is not
///   a JSON object, a field of the wrong type, an unknown outcome, label, source, result or
///   phase, a result that contradicts the outcome, a stop phase without a blocked result (or
///   the other way round), a bad pose or grasp.
ImportMeta ParseImportMeta(std::string_view text, const std::string& where,
                           const core::GripperModel& gripper);

}  // namespace binpick::storage
