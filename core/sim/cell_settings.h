#pragma once
/// @file
/// A simulated cell's settings as JSON text: what CellConfig holds beyond its part, gripper
/// and bin (parts per pile, physics, the pick's motion, settling, dropping, the sensor's noise
/// model and pose). A store keeps it with the cell a trial was made on, so that a replay
/// rebuilds that cell exactly, whatever a run set (`--arm-force-limit`, `--collision-stop`).

#include <string>
#include <string_view>

#include "core/sim/simulated_cell.h"

namespace binpick::sim {

/// The settings of `config` as a JSON object text, every number exact (17 significant digits).
std::string CellSettingsJson(const CellConfig& config);

/// Sets the settings of `config` from CellSettingsJson's text; keys the text lacks (a store
/// written before a setting existed) keep `config`'s values.
/// @throws std::invalid_argument for text that is not a JSON object of settings, naming the
///   key whose value is not a number.
void ApplyCellSettingsJson(std::string_view text, CellConfig& config);

}  // namespace binpick::sim
