#pragma once
/// @file
/// Why a pick failed: the first cause of a pick's outcome, named by a documented rule from what
/// the cell measured (docs/failures.md). Pure functions of their inputs; no cell, no store.

#include <numbers>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/enum_names.h"
#include "core/geometry.h"
#include "core/pose_error.h"
#include "core/robot_cell.h"

namespace binpick::core {

/// The first cause of a pick's outcome, as counted in breakdowns.
enum class PickCause {
  kNone,                 ///< the pick succeeded
  kPoseOff,              ///< the target's pose estimate was more than 5 mm or 5° off
  kBlocked,              ///< the arm's collision stop tripped (the result is blocked)
  kPushedOnApproach,     ///< a finger or the palm touched a neighbour during the approach and
                         ///< the target moved before the fingers closed
  kTargetPushed,         ///< the target moved during the approach with no neighbour touched
  kNeighbourOnApproach,  ///< a finger or the palm pressed on a neighbour during the approach
  kNeighbourOnClosing,   ///< a finger closed on a neighbour and the target was not held
  kSlipped,              ///< held after closing, lost during lift or transfer
  kNoHold,               ///< the fingers closed without holding the target, nothing else seen
  kOtherPart,            ///< another part ended in the hand
  kStillInBox,           ///< held at the end but not out of the box
  kUnknown,              ///< the cell reported too little to tell
};
/// The causes' names, in the rule's order (kNone first, kUnknown last).
inline constexpr EnumNames<PickCause, 12> kPickCauseNames{
    {{{PickCause::kNone, "none"},
      {PickCause::kPoseOff, "pose-off"},
      {PickCause::kBlocked, "blocked"},
      {PickCause::kPushedOnApproach, "pushed-on-approach"},
      {PickCause::kTargetPushed, "target-pushed"},
      {PickCause::kNeighbourOnApproach, "neighbour-on-approach"},
      {PickCause::kNeighbourOnClosing, "neighbour-on-closing"},
      {PickCause::kSlipped, "slipped"},
      {PickCause::kNoHold, "no-hold"},
      {PickCause::kOtherPart, "other-part"},
      {PickCause::kStillInBox, "still-in-box"},
      {PickCause::kUnknown, "unknown"}}}};
/// "none", "pose-off", "blocked", "pushed-on-approach", "target-pushed", "neighbour-on-approach",
/// "neighbour-on-closing", "slipped", "no-hold", "other-part", "still-in-box", "unknown".
std::string_view PickCauseName(PickCause c);
std::optional<PickCause> ParsePickCause(std::string_view s);
/// Every cause, in the rule's order (kNone first, kUnknown last).
std::vector<PickCause> AllPickCauses();

/// The thresholds of the rule (docs/failures.md says why each).
struct CauseThresholds {
  double pose_translation = 0.005;  ///< a pose estimate this far off is wrong [m]
  double pose_rotation = 5.0 * std::numbers::pi / 180;  ///< … or turned this far [rad]
  double target_push = 0.002;      ///< the target moved at least this much on approach [m]
  double approach_force = 5.0;     ///< a neighbour pressed this hard on approach [N]
  double neighbour_moved = 0.005;  ///< … or moved this far on approach [m]
};

/// What the rule reads of one executed pick. Contacts name parts by the index a reader sees
/// (the trial's pose index in the store, −1 for a part no pose was estimated for).
struct PickFacts {
  std::optional<PickResult> result;     ///< empty: the cell did not say
  std::optional<PoseError> pose_error;  ///< of the target's estimate; empty when unknown
  std::vector<FingerContact> contacts;
  std::optional<double> target_push;  ///< [m]
  std::optional<PickPhase> lost_phase;
  std::optional<double> lost_slip;  ///< [m]
  int held_part = -1;  ///< the part in the hand instead of the target, as contacts name parts
  std::optional<PickPhase> stop_phase;    ///< where the arm's collision stop tripped
  std::optional<double> peak_hand_force;  ///< the largest external force on the hand [N]
};

/// A first cause and its sentence ("finger +y landed on part 4 during approach and the target
/// moved 6.0 mm before closing").
struct FirstCause {
  PickCause cause = PickCause::kUnknown;
  std::string text;
};

/// The first cause of the pick by the rule of docs/failures.md: the first of these that holds,
/// in order: success; the pose off; the arm's collision stop; a neighbour touched on approach with
/// the target moved; the target moved on approach; a neighbour pressed or moved on approach; then
/// by the result: dropped → slipped, wrong part → other part, still in box, missed → a neighbour
/// touched while closing, else no hold. Without a result, unknown.
FirstCause NameFirstCause(const PickFacts& facts, const CauseThresholds& thresholds = {});

/// "+y", "−y" or "palm" for a contact's finger (+1, −1, 0).
std::string FingerName(int finger);

}  // namespace binpick::core
