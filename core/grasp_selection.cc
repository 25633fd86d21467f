#include "core/grasp_selection.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

#include "core/error.h"

namespace binpick::core {

std::vector<GraspCandidate> MakeCandidates(std::span<const GraspRecord> database,
                                           std::span<const Pose> object_poses,
                                           const GripperModel& gripper) {
  std::vector<double> openings(database.size());
  for (std::size_t i = 0; i < database.size(); ++i) {
    try {
      openings[i] = gripper.OpeningFromJointAngles(database[i].finger_joint_angles);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("grasp " + std::to_string(i) + ": " + e.what());
    }
    BINPICK_THROW_UNLESS(openings[i] <= gripper.preshape_opening + 1e-12,
                         "grasp " << i << " closes at " << openings[i]
                                  << " m, wider than the preshape opening "
                                  << gripper.preshape_opening << " m");
    BINPICK_THROW_UNLESS(std::isfinite(database[i].stability),
                         "grasp " << i << " has a non-finite stability index");
  }
  std::vector<GraspCandidate> out;
  out.reserve(database.size() * object_poses.size());
  for (std::size_t j = 0; j < object_poses.size(); ++j) {
    for (std::size_t i = 0; i < database.size(); ++i) {
      GraspCandidate c;
      c.object = static_cast<int>(j);
      c.grasp = static_cast<int>(i);
      // p_ij = p_oj + R_oj °p_i and R_ij = R_oj °R_i
      c.grasp_W.X_WG = object_poses[j] * database[i].X_OG;
      c.grasp_W.preshape_opening = gripper.preshape_opening;
      c.grasp_W.grasp_opening = openings[i];
      c.stability = database[i].stability;
      out.push_back(c);
    }
  }
  return out;
}

QualitySplit SplitByQuality(std::span<const double> stability, int f) {
  BINPICK_THROW_UNLESS(f >= 1, "number of quality subsets must be >= 1, got " << f);
  for (std::size_t i = 0; i < stability.size(); ++i) {
    BINPICK_THROW_UNLESS(std::isfinite(stability[i]), "stability index " << i << " is not finite");
  }
  QualitySplit split;
  const int n = static_cast<int>(stability.size());
  std::vector<double> sorted(stability.begin(), stability.end());
  std::sort(sorted.begin(), sorted.end(), std::greater<>());
  // tie boundaries: b elements precede a boundary when sorted[b-1] > sorted[b]
  std::vector<int> boundaries;
  for (int b = 1; b < n; ++b) {
    if (sorted[b - 1] > sorted[b]) boundaries.push_back(b);
  }
  int previous = 0;
  for (int k = 1; k < f; ++k) {
    const double ideal = static_cast<double>(k) * n / f;
    int best = -1;
    for (int b : boundaries) {
      if (b <= previous) continue;
      if (best < 0 || std::abs(b - ideal) < std::abs(best - ideal)) best = b;
    }
    if (best < 0) break;
    split.thresholds.push_back(sorted[best]);
    previous = best;
  }
  split.subset_of.resize(stability.size());
  for (std::size_t i = 0; i < stability.size(); ++i) {
    int s = 0;
    for (double t : split.thresholds) s += stability[i] <= t ? 1 : 0;
    split.subset_of[i] = s;
  }
  return split;
}

std::string_view CandidateFateName(CandidateFate fate) { return kCandidateFateNames.Name(fate); }

std::optional<CandidateFate> ParseCandidateFate(std::string_view name) {
  return kCandidateFateNames.Parse(name);
}

std::string_view ChoiceRuleName(ChoiceRule rule) { return kChoiceRuleNames.Name(rule); }

ChoiceRule ParseChoiceRule(std::string_view name) {
  if (const auto rule = kChoiceRuleNames.Parse(name)) return *rule;
  throw std::invalid_argument("choice rule '" + std::string(name) + "' is not one of " +
                              kChoiceRuleNames.Alternatives());
}

SelectionResult SelectGrasp(
    std::span<const GraspCandidate> candidates, const SelectionConfig& config,
    const std::function<Reachability(const GraspCandidate&)>& is_reachable,
    const std::function<SweptVolumeFeatures(const GraspCandidate&)>& compute_features,
    const Discriminator* discriminator,
    const std::function<bool(const GraspCandidate&)>& is_excluded) {
  BINPICK_THROW_UNLESS(std::isfinite(config.alpha) && config.alpha >= 0,
                       "selection alpha must be >= 0, got " << config.alpha);
  BINPICK_THROW_UNLESS(std::isfinite(config.beta) && config.beta >= 0,
                       "selection beta must be >= 0, got " << config.beta);
  BINPICK_THROW_UNLESS(is_reachable && compute_features, "selection needs both callbacks");
  std::vector<double> stability(candidates.size());
  for (std::size_t i = 0; i < candidates.size(); ++i) stability[i] = candidates[i].stability;

  SelectionResult result;
  result.split = SplitByQuality(stability, config.num_subsets);
  result.candidates.resize(candidates.size());
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    result.candidates[i].subset = result.split.subset_of[i];
  }
  const bool use_discriminator = !config.training_mode && discriminator != nullptr;
  const double alpha = config.training_mode ? 0.0 : config.alpha;
  const double beta = config.training_mode ? 0.0 : config.beta;

  // one candidate's reachability, features and prediction; writes only its own evaluation
  auto evaluate = [&](std::size_t i) {
    CandidateEvaluation& e = result.candidates[i];
    const Reachability reach = is_reachable(candidates[i]);
    if (reach != Reachability::kReachable) {
      e.fate = reach == Reachability::kCollidesWithBox ? CandidateFate::kCollidesWithBox
                                                       : CandidateFate::kUnreachable;
      return;
    }
    if (is_excluded && is_excluded(candidates[i])) {
      e.fate = CandidateFate::kExcluded;
      return;
    }
    e.features = compute_features(candidates[i]);
    e.features->grasp = candidates[i].grasp;  // what a model with a grasp record reads
    e.index = config.training_mode ? candidates[i].stability
                                   : -(alpha * e.features->sum_h + beta * e.features->sum_d);
    if (use_discriminator) {
      e.prediction = discriminator->Predict(*e.features);
      if (!e.prediction->success) {
        e.fate = CandidateFate::kPredictedFailure;
        return;
      }
    }
    e.fate = CandidateFate::kLowerIndex;
  };
  // the more eligible of two: higher I; ties to the more stable grasp, then the earlier candidate
  const auto better_by_index = [&](int a, int b) {
    const double ia = result.candidates[a].index;
    const double ib = result.candidates[b].index;
    if (ia != ib) return ia > ib;
    if (candidates[a].stability != candidates[b].stability) {
      return candidates[a].stability > candidates[b].stability;
    }
    return a < b;
  };
  const bool by_score = use_discriminator && config.rule == ChoiceRule::kScore;
  // subsets evaluated together: one at a time in order (the paper), or all at once (by score)
  const int groups = by_score ? 1 : result.split.num_subsets();
  for (int k = 0; k < groups && !result.chosen; ++k) {
    std::vector<std::size_t> members;
    for (std::size_t i = 0; i < candidates.size(); ++i) {
      if (by_score || result.candidates[i].subset == k) members.push_back(i);
    }
    if (config.parallel) {
      tbb::parallel_for(std::size_t{0}, members.size(),
                        [&](std::size_t m) { evaluate(members[m]); });
    } else {
      for (const std::size_t i : members) evaluate(i);
    }
    std::vector<int> eligible;
    for (const std::size_t i : members) {
      if (result.candidates[i].fate == CandidateFate::kLowerIndex) {
        eligible.push_back(static_cast<int>(i));
      }
    }
    if (eligible.empty()) continue;
    const int best = *std::min_element(eligible.begin(), eligible.end(), [&](int a, int b) {
      if (by_score) {
        const double sa = result.candidates[a].prediction->score;
        const double sb = result.candidates[b].prediction->score;
        if (sa != sb) return sa > sb;
      }
      return better_by_index(a, b);
    });
    result.candidates[best].fate = CandidateFate::kChosen;
    result.chosen = best;
  }
  return result;
}

}  // namespace binpick::core
