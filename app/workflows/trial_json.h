#pragma once
/// @file
/// A stored trial as JSON, as `binpick show --json` prints it and `binpick export --mcap`
/// writes it on its /trial channel: the outcome, the label and its history, the first cause,
/// the sensor's readings, the features, the poses and the predictions.
#include <vector>

#include <nlohmann/json.hpp>

#include "storage/store.h"

namespace binpick::app {

/// The pose as {"position": [x, y, z], "quaternion": [w, x, y, z]} [m].
nlohmann::ordered_json PoseJson(const core::Pose& X);
/// The trial (as LoadTrial gives it, with or without sensor data) and its label history
/// (Store::History, oldest first).
nlohmann::ordered_json TrialJson(const storage::TrialRecord& t,
                                 const std::vector<storage::LabelChange>& history);

}  // namespace binpick::app
