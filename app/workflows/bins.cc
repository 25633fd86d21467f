#include "app/workflows/bins.h"

#include <algorithm>
#include <iomanip>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>

#include "app/workflows/text.h"

namespace binpick::app {
namespace {

// A ratio of sums over bins with its percentile-bootstrap 95 % interval: the bins are drawn
// with replacement 2,000 times (seed 1), so that what one bin's parts share counts once.
Estimate BootstrapRatio(const std::vector<double>& num, const std::vector<double>& den,
                        double scale) {
  Estimate e;
  const auto ratio = [&](const std::vector<size_t>& pick) {
    double a = 0, b = 0;
    for (const size_t i : pick) {
      a += num[i];
      b += den[i];
    }
    return b > 0 ? scale * a / b : 0.0;
  };
  std::vector<size_t> all(num.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = i;
  e.value = e.lo = e.hi = ratio(all);
  if (num.size() < 2) return e;
  std::mt19937_64 rng(1);
  std::uniform_int_distribution<size_t> draw(0, num.size() - 1);
  std::vector<double> draws;
  constexpr int kDraws = 2000;
  draws.reserve(kDraws);
  std::vector<size_t> pick(num.size());
  for (int k = 0; k < kDraws; ++k) {
    for (size_t& i : pick) i = draw(rng);
    draws.push_back(ratio(pick));
  }
  std::sort(draws.begin(), draws.end());
  e.lo = draws[static_cast<size_t>(0.025 * (kDraws - 1))];
  e.hi = draws[static_cast<size_t>(0.975 * (kDraws - 1))];
  return e;
}

std::string Fixed(double v, int digits) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(digits) << v;
  return out.str();
}

std::string EstimateText(const Estimate& e, int digits, const std::string& unit = "") {
  return Fixed(e.value, digits) + unit + " [" + Fixed(e.lo, digits) + ", " + Fixed(e.hi, digits) +
         "]";
}

nlohmann::ordered_json EstimateJson(const Estimate& e) {
  return {{"value", e.value}, {"lo", e.lo}, {"hi", e.hi}};
}

}  // namespace

BinFigures FigureBins(const std::vector<storage::BinRecord>& bins) {
  BinFigures f;
  std::vector<double> parts, cleared, ones, seconds, picks;
  for (const storage::BinRecord& b : bins) {
    if (!b.end || *b.end == core::BinEnd::kInterrupted) {
      ++f.interrupted;
      continue;
    }
    ++f.bins;
    ++f.ends[static_cast<size_t>(*b.end)];
    f.parts += b.parts.value_or(0);
    f.cleared += b.successes;
    if (b.parts && b.parts_left) {
      f.left += *b.parts_left;
      f.lost += *b.parts - *b.parts_left - b.successes;
    }
    f.picks += b.picks;
    f.successes += b.successes;
    f.exclusions += b.exclusions;
    f.cell_seconds += b.cell_seconds;
    parts.push_back(b.parts.value_or(0));
    cleared.push_back(b.successes);
    ones.push_back(1);
    seconds.push_back(b.cell_seconds);
    picks.push_back(b.picks);
  }
  f.cleared_share = BootstrapRatio(cleared, parts, 1.0);
  f.parts_per_bin = BootstrapRatio(cleared, ones, 1.0);
  f.mpph = BootstrapRatio(cleared, seconds, 3600.0);
  f.picks_per_hour = BootstrapRatio(picks, seconds, 3600.0);
  f.success_per_pick = core::WilsonInterval(f.successes, f.picks);
  const int needs = f.ends[static_cast<size_t>(core::BinEnd::kNeedsPerson)];
  const core::RateInterval w = core::WilsonInterval(needs, f.bins);
  f.needs_person_per_100 = {f.bins > 0 ? 100.0 * needs / f.bins : 0.0, 100 * w.lo, 100 * w.hi};
  return f;
}

std::string BinFiguresText(const BinFigures& f) {
  std::ostringstream out;
  out << f.bins << " bins ended";
  if (f.interrupted > 0) out << " (" << f.interrupted << " interrupted, not counted)";
  out << "; by end:";
  for (const auto& [end, name] : core::kBinEndNames.entries) {
    if (end == core::BinEnd::kInterrupted) continue;
    out << " " << name << " " << f.ends[static_cast<size_t>(end)];
  }
  out << "\n";
  if (f.bins == 0) return out.str();
  out << "  parts cleared: " << f.cleared << " of " << f.parts << " ("
      << EstimateText(
             {100 * f.cleared_share.value, 100 * f.cleared_share.lo, 100 * f.cleared_share.hi}, 1,
             " %")
      << "), " << EstimateText(f.parts_per_bin, 2) << " per bin; " << f.left
      << " left in the bins, " << f.lost << " out of them without a successful pick\n";
  out << "  success per pick: " << RateText(f.successes, f.picks) << "\n";
  out << "  bins that need a person: " << EstimateText(f.needs_person_per_100, 1)
      << " per 100 bins; " << f.exclusions << " failed grasps excluded on unchanged piles\n";
  out << "  in cell time (" << Fixed(f.cell_seconds / 3600, 2)
      << " h, UR5e-class arm; docs/robot-cell.md#cycle-time): " << EstimateText(f.mpph, 0)
      << " successful picks an hour (MPPH), " << EstimateText(f.picks_per_hour, 0)
      << " picks an hour\n";
  return out.str();
}

std::string BinTableText(const std::vector<storage::BinRecord>& bins) {
  std::ostringstream out;
  out << "   bin  pile seed             mode   model  parts  trials  picks  succ  left  seen  "
         "excl  end               cell s\n";
  for (const storage::BinRecord& b : bins) {
    const auto opt = [](const std::optional<int>& v) { return v ? std::to_string(*v) : "-"; };
    out << std::setw(6) << b.id << "  " << std::setw(20) << std::left
        << (b.pile_seed ? std::to_string(*b.pile_seed) : "-") << std::right << std::setw(6)
        << (b.mode == storage::TrialMode::kTraining ? "train" : "disc") << std::setw(8)
        << (b.model_id ? std::to_string(*b.model_id) : "-") << std::setw(7) << opt(b.parts)
        << std::setw(8) << b.trials << std::setw(7) << b.picks << std::setw(6) << b.successes
        << std::setw(6) << opt(b.parts_left) << std::setw(6) << opt(b.parts_visible) << std::setw(6)
        << b.exclusions << "  " << std::setw(16) << std::left
        << (b.end ? std::string(core::kBinEndNames.Name(*b.end)) : std::string("picking"))
        << std::right << std::setw(8) << Fixed(b.cell_seconds, 1) << "\n";
  }
  return out.str();
}

std::string BinsJson(const std::vector<storage::BinRecord>& bins, const BinFigures& f) {
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  for (const storage::BinRecord& b : bins) {
    const auto opt = [](const std::optional<int>& v) {
      return v ? nlohmann::ordered_json(*v) : nlohmann::ordered_json(nullptr);
    };
    rows.push_back(
        {{"id", b.id},
         {"pile_seed",
          b.pile_seed ? nlohmann::ordered_json(*b.pile_seed) : nlohmann::ordered_json(nullptr)},
         {"mode", std::string(storage::kTrialModeNames.Name(b.mode))},
         {"model_id",
          b.model_id ? nlohmann::ordered_json(*b.model_id) : nlohmann::ordered_json(nullptr)},
         {"parts", opt(b.parts)},
         {"trials", b.trials},
         {"picks", b.picks},
         {"successes", b.successes},
         {"parts_left", opt(b.parts_left)},
         {"parts_visible", opt(b.parts_visible)},
         {"exclusions", b.exclusions},
         {"end", b.end ? nlohmann::ordered_json(std::string(core::kBinEndNames.Name(*b.end)))
                       : nlohmann::ordered_json(nullptr)},
         {"cell_seconds", b.cell_seconds}});
  }
  nlohmann::ordered_json ends = nlohmann::ordered_json::object();
  for (const auto& [end, name] : core::kBinEndNames.entries) {
    if (end != core::BinEnd::kInterrupted)
      ends[std::string(name)] = f.ends[static_cast<size_t>(end)];
  }
  const nlohmann::ordered_json figures = {
      {"bins", f.bins},
      {"interrupted", f.interrupted},
      {"parts", f.parts},
      {"cleared", f.cleared},
      {"left", f.left},
      {"lost", f.lost},
      {"picks", f.picks},
      {"successes", f.successes},
      {"exclusions", f.exclusions},
      {"ends", ends},
      {"cell_seconds", f.cell_seconds},
      {"cleared_share", EstimateJson(f.cleared_share)},
      {"parts_per_bin", EstimateJson(f.parts_per_bin)},
      {"success_per_pick",
       {{"value", f.picks > 0 ? static_cast<double>(f.successes) / f.picks : 0.0},
        {"lo", f.success_per_pick.lo},
        {"hi", f.success_per_pick.hi}}},
      {"needs_person_per_100", EstimateJson(f.needs_person_per_100)},
      {"mpph", EstimateJson(f.mpph)},
      {"picks_per_hour", EstimateJson(f.picks_per_hour)}};
  return nlohmann::ordered_json{{"bins", rows}, {"figures", figures}}.dump(2) + "\n";
}

}  // namespace binpick::app
