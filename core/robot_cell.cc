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
    case PickResult::kBlocked:
      return "blocked";
  }
  return "?";
}

std::vector<PickResult> AllPickResults() {
  return {PickResult::kSuccess,    PickResult::kMissed,    PickResult::kDropped,
          PickResult::kStillInBox, PickResult::kWrongPart, PickResult::kBlocked};
}

std::string PickResultList() {
  const std::vector<PickResult> all = AllPickResults();
  std::string text;
  for (size_t k = 0; k < all.size(); ++k) {
    text += (k == 0 ? "" : k + 1 == all.size() ? " or " : ", ");
    text += PickResultName(all[k]);
  }
  return text;
}

std::optional<PickResult> ParsePickResult(std::string_view s) {
  for (PickResult r : AllPickResults()) {
    if (PickResultName(r) == s) return r;
  }
  return std::nullopt;
}

std::optional<PickPhase> ParsePickPhase(std::string_view s) {
  for (PickPhase p :
       {PickPhase::kApproach, PickPhase::kClosing, PickPhase::kLift, PickPhase::kTransfer}) {
    if (PickPhaseName(p) == s) return p;
  }
  return std::nullopt;
}

}  // namespace binpick::core
