#include "core/robot_cell.h"

namespace binpick::core {

RobotCell::~RobotCell() = default;

std::string_view PickPhaseName(PickPhase p) {
  switch (p) {
    case PickPhase::kApproach:
      return "approach";
    case PickPhase::kClosing:
      return "closing";
    case PickPhase::kLift:
      return "lift";
    case PickPhase::kTransfer:
      return "transfer";
  }
  return "?";
}

std::string_view PickResultName(PickResult r) {
  switch (r) {
    case PickResult::kSuccess:
      return "success";
    case PickResult::kMissed:
      return "missed";
    case PickResult::kDropped:
      return "dropped";
    case PickResult::kStillInBox:
      return "still-in-box";
    case PickResult::kWrongPart:
      return "wrong-part";
  }
  return "?";
}

}  // namespace binpick::core
