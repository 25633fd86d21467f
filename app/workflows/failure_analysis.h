#pragma once
/// @file
/// Why picks failed, counted: the breakdown of a store's executed picks by result kind × first
/// cause × pose-error class × a model's prediction, shared by `binpick failures`, the report and
/// the GUI's breakdown panel (docs/failures.md).

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/pick_analysis.h"
#include "render/charts.h"
#include "storage/store.h"

namespace binpick::app {

/// How far the chosen target's pose estimate was from the truth.
enum class PoseClass {
  kRight,    ///< within 5 mm and 5°
  kOff,      ///< farther
  kUnknown,  ///< no truth (real and imported trials)
};
std::string_view PoseClassName(PoseClass c);  ///< "right", "off", "unknown"

/// One executed pick as the breakdown counts it.
struct PickRow {
  int64_t trial = 0;
  bool success = false;
  std::optional<core::PickResult> result;  ///< empty: unknown
  core::PickCause cause = core::PickCause::kUnknown;
  std::string cause_text;
  PoseClass pose = PoseClass::kUnknown;
  std::optional<core::PoseError> pose_error;
  std::optional<bool> predicted_success;  ///< by the breakdown's model; empty: no prediction
};

/// One cell of the breakdown: the picks that share result, cause, pose class and prediction.
struct BreakdownCell {
  std::optional<core::PickResult> result;
  core::PickCause cause = core::PickCause::kUnknown;
  PoseClass pose = PoseClass::kUnknown;
  std::optional<bool> predicted_success;
  std::vector<int64_t> trials;  ///< in id order
};

/// The breakdown of a store's executed picks.
struct FailureBreakdown {
  std::optional<int64_t> model;      ///< whose predictions are counted (empty: none)
  std::vector<PickRow> picks;        ///< every executed pick, in id order
  std::vector<BreakdownCell> cells;  ///< largest first, then in the causes' order
  int executed = 0, failures = 0;
  /// Failures by first cause, in core::AllPickCauses order (causes with none left out).
  std::vector<std::pair<core::PickCause, std::vector<int64_t>>> failures_by_cause;
};

/// Counts the store's executed picks (of `only`, increasing ids, when given). `model`: whose
/// predictions to count; empty: the newest model with predictions, if any.
/// @throws std::runtime_error for an unknown model id.
FailureBreakdown BreakDownPicks(const storage::Store& store, std::optional<int64_t> model,
                                const std::vector<int64_t>* only = nullptr);

/// The breakdown as JSON: totals, failures by cause, and every cell with its trials.
nlohmann::ordered_json BreakdownJson(const FailureBreakdown& b);
/// The breakdown as text: failures by cause with their share, then the cells' table.
std::string BreakdownText(const FailureBreakdown& b);

/// Failures by first cause, each bar split by the target's pose class (right, off, unknown):
/// the chart of the report's section and of the GUI's Failures panel.
render::BarChart FailuresByCauseChart(const FailureBreakdown& b);

/// An executed pick's record as JSON (result, cause, slip, loss, push, held part, digest).
nlohmann::ordered_json PickJson(const storage::PickRecord& p);

/// "success"/"failure" for a prediction, "-" for none.
std::string_view PredictionName(std::optional<bool> predicted_success);

}  // namespace binpick::app
