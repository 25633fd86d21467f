#include "core/pick_analysis.h"

#include <cmath>
#include <cstdio>
#include <numbers>

namespace binpick::core {
namespace {

std::string Mm(double metres) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f mm", metres * 1000);
  return buf;
}
std::string Deg(double radians) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f°", radians * 180 / std::numbers::pi);
  return buf;
}
std::string Newtons(double n) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f N", n);
  return buf;
}
std::string PartName(int part) {
  return part >= 0 ? "part " + std::to_string(part) : "an unestimated neighbour";
}
std::string Who(int finger) { return finger == 0 ? "the palm" : "finger " + FingerName(finger); }

// the first contact of the phase that passes `keep`, by time
const FingerContact* First(const std::vector<FingerContact>& contacts, PickPhase phase,
                           auto&& keep) {
  const FingerContact* best = nullptr;
  for (const FingerContact& c : contacts) {
    if (c.phase != phase || !keep(c)) continue;
    if (best == nullptr || c.time < best->time) best = &c;
  }
  return best;
}

}  // namespace

std::string_view PickCauseName(PickCause c) { return kPickCauseNames.Name(c); }

std::optional<PickCause> ParsePickCause(std::string_view s) { return kPickCauseNames.Parse(s); }

std::vector<PickCause> AllPickCauses() { return kPickCauseNames.Values(); }

std::string FingerName(int finger) {
  if (finger == 0) return "palm";
  return finger > 0 ? "+y" : "-y";
}

FirstCause NameFirstCause(const PickFacts& f, const CauseThresholds& th) {
  if (!f.result) return {PickCause::kUnknown, "the cell reported no result"};
  if (*f.result == PickResult::kSuccess) return {PickCause::kNone, "success"};
  if (f.pose_error && !f.pose_error->Within(th.pose_translation, th.pose_rotation)) {
    return {PickCause::kPoseOff,
            "pose " + Mm(f.pose_error->translation) + " / " + Deg(f.pose_error->rotation) + " off"};
  }
  if (*f.result == PickResult::kBlocked) {
    std::string what = "the arm stopped";
    if (f.peak_hand_force) what += " on " + Newtons(*f.peak_hand_force);
    if (f.stop_phase) {
      what += " during " + std::string(PickPhaseName(*f.stop_phase));
      // the contact that pressed hardest in that phase, as the likeliest obstacle
      const FingerContact* hardest = nullptr;
      for (const FingerContact& c : f.contacts) {
        if (c.phase != *f.stop_phase || !c.peak_force) continue;
        if (hardest == nullptr || *c.peak_force > *hardest->peak_force) hardest = &c;
      }
      if (hardest != nullptr) {
        what += ", " + Who(hardest->finger) + " pressing on " + PartName(hardest->part) + " (" +
                Newtons(*hardest->peak_force) + ")";
      }
    }
    return {PickCause::kBlocked, what};
  }
  const bool pushed = f.target_push && *f.target_push >= th.target_push;
  if (pushed) {
    const FingerContact* c = First(f.contacts, PickPhase::kApproach, [](auto&) { return true; });
    if (c != nullptr) {
      return {PickCause::kPushedOnApproach, Who(c->finger) + " landed on " + PartName(c->part) +
                                                " during approach and the target moved " +
                                                Mm(*f.target_push) + " before closing"};
    }
    return {PickCause::kTargetPushed,
            "the fingers pushed the target " + Mm(*f.target_push) + " during approach"};
  }
  const FingerContact* pressed = First(f.contacts, PickPhase::kApproach, [&](const auto& c) {
    return c.peak_force.value_or(0) >= th.approach_force ||
           c.part_moved.value_or(0) >= th.neighbour_moved;
  });
  if (pressed != nullptr) {
    std::string what =
        Who(pressed->finger) + " landed on " + PartName(pressed->part) + " during approach";
    std::vector<std::string> how;
    if (pressed->peak_force) how.push_back(Newtons(*pressed->peak_force));
    if (pressed->part_moved && *pressed->part_moved >= 0.0005)
      how.push_back("moved it " + Mm(*pressed->part_moved));
    for (size_t k = 0; k < how.size(); ++k) what += (k == 0 ? " (" : ", ") + how[k];
    if (!how.empty()) what += ")";
    return {PickCause::kNeighbourOnApproach, what};
  }
  switch (*f.result) {
    case PickResult::kDropped: {
      std::string what = "dropped";
      if (f.lost_phase) what += " during " + std::string(PickPhaseName(*f.lost_phase));
      if (f.lost_slip) what += " after slipping " + Mm(*f.lost_slip);
      return {PickCause::kSlipped, what};
    }
    case PickResult::kWrongPart:
      return {PickCause::kOtherPart,
              (f.held_part >= 0 ? PartName(f.held_part) : std::string("another part")) +
                  " ended in the hand instead of the target"};
    case PickResult::kStillInBox:
      return {PickCause::kStillInBox, "held at the end but still in the box"};
    case PickResult::kMissed: {
      const FingerContact* c = First(f.contacts, PickPhase::kClosing, [](auto&) { return true; });
      if (c != nullptr) {
        std::string what = Who(c->finger) + " closed on " + PartName(c->part);
        if (c->peak_force) what += " (" + Newtons(*c->peak_force) + ")";
        return {PickCause::kNeighbourOnClosing, what + " and the target was not held"};
      }
      return {PickCause::kNoHold, "the fingers closed without holding the target"};
    }
    case PickResult::kSuccess:
    case PickResult::kBlocked:
      break;
  }
  BINPICK_DEMAND(false);
  return {};
}

}  // namespace binpick::core
