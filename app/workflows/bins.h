#pragma once
/// @file
/// The figures of bins picked until they ended (binpick clear): what share of their parts
/// came out, the success per pick, how often a person had to step in, and the picks an hour
/// in cell time, each with its 95 % interval; shared by `clear`, `bins`, the report and the
/// GUI.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/evaluation.h"
#include "storage/store.h"

namespace binpick::app {

/// A figure with its 95 % interval.
struct Estimate {
  double value = 0, lo = 0, hi = 0;
};

/// The figures of a set of bins.
struct BinFigures {
  int bins = 0;  ///< ended bins (an interrupted one is not counted)
  int interrupted = 0;
  int parts = 0;    ///< in the counted bins after their drops
  int cleared = 0;  ///< parts picked out (successful picks)
  int left = 0;     ///< parts still in the bins at their ends
  /// Parts out of the bins without a successful pick (pushed or dragged over the wall, dropped
  /// outside): parts − left − cleared, where the cell knows what is left.
  int lost = 0;
  int picks = 0, successes = 0;
  int exclusions = 0;         ///< failed grasps excluded on unchanged piles
  std::array<int, 5> ends{};  ///< counted bins by core::BinEnd
  double cell_seconds = 0;
  /// cleared / parts: the bins resampled (percentile bootstrap, 2,000 draws, seed 1): the
  /// parts of one bin are not independent.
  Estimate cleared_share;
  Estimate parts_per_bin;               ///< parts cleared per bin (bootstrap over bins)
  core::RateInterval success_per_pick;  ///< Wilson
  /// Bins that ended needing a person, per 100 bins (Wilson, ×100).
  Estimate needs_person_per_100;
  /// Successful picks an hour in cell time, 3600 · successes / cell seconds: the mean picks
  /// per hour (MPPH) of Dex-Net 4.0 (bootstrap over bins).
  Estimate mpph;
  Estimate picks_per_hour;  ///< every executed pick, failed ones too (bootstrap over bins)
};

/// The figures of `bins` (those ended; interrupted ones are counted apart).
BinFigures FigureBins(const std::vector<storage::BinRecord>& bins);

/// The figures as lines for a person, each ending in a newline.
std::string BinFiguresText(const BinFigures& f);
/// One line per bin (id, pile seed, mode, parts, picks, successes, left, visible, exclusions,
/// end, cell time), with a header.
std::string BinTableText(const std::vector<storage::BinRecord>& bins);
/// The bins and their figures as JSON text.
std::string BinsJson(const std::vector<storage::BinRecord>& bins, const BinFigures& f);

}  // namespace binpick::app
