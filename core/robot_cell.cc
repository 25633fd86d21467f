#include "core/robot_cell.h"

namespace binpick::core {

RobotCell::~RobotCell() = default;

std::string_view PickPhaseName(PickPhase p) { return kPickPhaseNames.Name(p); }

std::string_view PickResultName(PickResult r) { return kPickResultNames.Name(r); }

std::vector<PickResult> AllPickResults() { return kPickResultNames.Values(); }

std::string PickResultList() { return kPickResultNames.Alternatives(); }

std::optional<PickResult> ParsePickResult(std::string_view s) { return kPickResultNames.Parse(s); }

std::optional<PickPhase> ParsePickPhase(std::string_view s) { return kPickPhaseNames.Parse(s); }

}  // namespace binpick::core
