#pragma once
/// @file
/// The headless snapshot report of a store: DIR/index.html with its PNGs, readable in a
/// browser from the file system (no server, no scripts, no network).
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "storage/store.h"

namespace binpick::app {

struct ReportOptions {
  std::filesystem::path out_dir;
  std::optional<int64_t> model_id;  ///< the model whose errors lead the gallery (default newest)
  storage::TrialFilter filter;      ///< which trials the report covers
  int gallery = 60;                 ///< trials in the gallery, false positives and negatives first
  int snapshot_width = 480, snapshot_height = 360;
  /// Each failed simulated pick in the gallery replayed, its key moments drawn as a strip.
  bool replays = true;
};

struct ReportResult {
  std::filesystem::path index;  ///< DIR/index.html
  int trials = 0;               ///< covered by the filter
  int gallery = 0;              ///< trials shown in the gallery
  int images = 0;               ///< PNG files written
  int replays = 0;              ///< failed picks replayed into strips
};

/// Writes the report. `progress(done, total)` is called after each gallery trial.
/// @throws std::invalid_argument for an unknown model id; std::runtime_error when DIR cannot
///   be written or rendering is unavailable.
ReportResult WriteReport(storage::Store& store, const ReportOptions& options,
                         const std::function<void(int, int)>& progress = {});

}  // namespace binpick::app
