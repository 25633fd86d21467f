#include "core/grasp_success.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.h"
#include "core/random.h"

namespace binpick::core {

double GraspSuccessRecord::Rate(int grasp) const {
  if (grasp < 0 || grasp >= static_cast<int>(picks.size())) return prior_mean;
  const auto g = static_cast<std::size_t>(grasp);
  return (successes[g] + prior_picks * prior_mean) / (picks[g] + prior_picks);
}

void GraspSuccessRecord::Validate() const {
  BINPICK_THROW_UNLESS(picks.size() == successes.size(),
                       "grasp record: " << picks.size() << " pick counts but " << successes.size()
                                        << " success counts");
  BINPICK_THROW_UNLESS(std::isfinite(prior_picks) && prior_picks > 0,
                       "grasp record: prior picks " << prior_picks << " must be positive");
  BINPICK_THROW_UNLESS(prior_mean >= 0 && prior_mean <= 1,
                       "grasp record: prior mean " << prior_mean << " is outside [0, 1]");
  for (std::size_t g = 0; g < picks.size(); ++g) {
    BINPICK_THROW_UNLESS(successes[g] >= 0 && successes[g] <= picks[g],
                         "grasp record: grasp " << g << " has " << successes[g] << " successes of "
                                                << picks[g] << " picks");
  }
}

GraspSuccessRecord GraspSuccessRecord::Of(std::span<const int> grasps, std::span<const int> labels,
                                          double prior_picks) {
  BINPICK_THROW_UNLESS(
      grasps.size() == labels.size(),
      "grasp record: " << grasps.size() << " grasps but " << labels.size() << " labels");
  BINPICK_THROW_UNLESS(!grasps.empty(), "grasp record: no training rows");
  GraspSuccessRecord r;
  r.prior_picks = prior_picks;
  const int top = *std::max_element(grasps.begin(), grasps.end());
  r.picks.assign(static_cast<std::size_t>(std::max(top + 1, 0)), 0);
  r.successes = r.picks;
  int wins = 0;
  for (std::size_t i = 0; i < grasps.size(); ++i) {
    BINPICK_THROW_UNLESS(labels[i] == 1 || labels[i] == -1,
                         "grasp record: row " << i << " has label " << labels[i]);
    BINPICK_THROW_UNLESS(grasps[i] >= -1,
                         "grasp record: row " << i << " has grasp index " << grasps[i]);
    const bool success = labels[i] == 1;
    wins += success ? 1 : 0;
    if (grasps[i] < 0) continue;
    const auto g = static_cast<std::size_t>(grasps[i]);
    ++r.picks[g];
    r.successes[g] += success ? 1 : 0;
  }
  r.prior_mean = static_cast<double>(wins) / static_cast<double>(grasps.size());
  r.Validate();
  return r;
}

std::vector<double> OutOfFoldGraspRates(std::span<const int> grasps, std::span<const int> labels,
                                        int folds, uint64_t seed, double prior_picks) {
  const int n = static_cast<int>(grasps.size());
  BINPICK_THROW_UNLESS(
      grasps.size() == labels.size(),
      "grasp record: " << grasps.size() << " grasps but " << labels.size() << " labels");
  BINPICK_THROW_UNLESS(folds >= 2 && folds <= n,
                       "grasp record: " << folds << " folds for " << n << " rows");
  std::vector<int> order(static_cast<std::size_t>(n));
  std::iota(order.begin(), order.end(), 0);
  Rng rng(seed);
  Shuffle(std::span<int>(order), rng);
  std::vector<int> fold_of(order.size());
  for (int k = 0; k < n; ++k) fold_of[static_cast<std::size_t>(order[k])] = k % folds;
  std::vector<double> out(order.size());
  for (int f = 0; f < folds; ++f) {
    std::vector<int> g;
    std::vector<int> y;
    for (int i = 0; i < n; ++i) {
      if (fold_of[static_cast<std::size_t>(i)] == f) continue;
      g.push_back(grasps[static_cast<std::size_t>(i)]);
      y.push_back(labels[static_cast<std::size_t>(i)]);
    }
    const GraspSuccessRecord others = GraspSuccessRecord::Of(g, y, prior_picks);
    for (int i = 0; i < n; ++i) {
      if (fold_of[static_cast<std::size_t>(i)] == f)
        out[static_cast<std::size_t>(i)] = others.Rate(grasps[static_cast<std::size_t>(i)]);
    }
  }
  return out;
}

}  // namespace binpick::core
