#pragma once
/// @file
/// Figures as text for a person, shared by the command line, the report and the GUI: rates
/// with their Wilson intervals, comparisons, confusion matrices, the arm's and a pose's facts.

#include <optional>
#include <string>

#include "core/evaluation.h"
#include "core/robot_cell.h"

namespace binpick::storage {
struct PartPoseRecord;
}

namespace binpick::app {

/// What the arm felt in a pick, for a person: "the hand met at most 23.4 N, stalled 7.1 mm
/// short of the grasp; the collision stop tripped during approach". Empty when the cell
/// measured none of it. `hand_force` [N], `shortfall` [m].
std::string ArmText(std::optional<double> hand_force, std::optional<double> shortfall,
                    std::optional<core::PickPhase> stop_phase);
/// An estimated pose's gates for a person: "accepted: error 1.2 mm, inliers 96 %, seen through
/// 1 %, 0.0 mm out of the bin" or "rejected by error, ambiguous: error 8.1 mm, …"; a pose stored
/// before the gates were kept says "rejected (gates not stored)". Values it lacks are left out.
std::string PoseText(const storage::PartPoseRecord& pose);
/// "66.0 %" for 0.66, "n/a" when empty.
std::string Percent(std::optional<double> rate);
/// "58.3 % [32.0, 80.7] of 12": the rate of `k` in `n` with its Wilson 95 % interval (in
/// points); "n/a of 0" when n is 0.
std::string RateText(int k, int n);
/// "+7.0 points, p = 0.56": `k1` of `n1` against `k2` of `n2` by the pooled two-proportion
/// z-test (core::CompareProportions), two-sided.
std::string DifferenceText(int k1, int n1, int k2, int n2);
/// The paper-form confusion matrix and its rates (each with its Wilson 95 % interval) as text
/// lines, each prefixed by `indent`.
std::string FormatConfusion(const core::ConfusionMatrix& cm, const std::string& indent);
/// The confusion matrix and its rates as a JSON object text.
std::string ConfusionJson(const core::ConfusionMatrix& cm);
/// The cross-validated confusion matrix in a stored model's cv_json (its "confusion" object, as
/// ConfusionJson wrote it); empty when the model was not cross-validated.
/// @throws nlohmann::json::exception for text that is not JSON.
std::optional<core::ConfusionMatrix> CrossValidatedConfusion(const std::string& cv_json);

}  // namespace binpick::app
