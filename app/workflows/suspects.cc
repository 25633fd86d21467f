#include "app/workflows/suspects.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

#include "app/workflows/training.h"
#include "core/evaluation.h"
#include "core/outcome_sensor.h"
#include "core/random.h"

namespace binpick::app {

std::pair<double, double> FitPlattSigmoid(const std::vector<double>& s, const std::vector<int>& y) {
  if (s.size() != y.size() || s.empty())
    throw std::invalid_argument("FitPlattSigmoid: " + std::to_string(s.size()) + " scores and " +
                                std::to_string(y.size()) + " labels");
  const double pos = static_cast<double>(std::count(y.begin(), y.end(), 1));
  const double neg = static_cast<double>(y.size()) - pos;
  const double hi = (pos + 1) / (pos + 2), lo = 1 / (neg + 2);
  std::vector<double> t(y.size());
  for (size_t i = 0; i < y.size(); ++i) t[i] = y[i] > 0 ? hi : lo;
  // the negative log-likelihood of p_i = 1 / (1 + exp(a s_i + b)), computed stably
  auto loss = [&](double a, double b) {
    double f = 0;
    for (size_t i = 0; i < s.size(); ++i) {
      const double z = a * s[i] + b;
      f += z >= 0 ? t[i] * z + std::log1p(std::exp(-z)) : (t[i] - 1) * z + std::log1p(std::exp(z));
    }
    return f;
  };
  double a = 0, b = std::log((neg + 1) / (pos + 1));
  double f = loss(a, b);
  for (int iter = 0; iter < 100; ++iter) {
    double g1 = 0, g2 = 0, h11 = 1e-12, h22 = 1e-12, h21 = 0;
    for (size_t i = 0; i < s.size(); ++i) {
      const double z = a * s[i] + b;
      const double p = z >= 0 ? std::exp(-z) / (1 + std::exp(-z)) : 1 / (1 + std::exp(z));
      const double d1 = t[i] - p, d2 = p * (1 - p);
      g1 += s[i] * d1;
      g2 += d1;
      h11 += s[i] * s[i] * d2;
      h22 += d2;
      h21 += s[i] * d2;
    }
    if (std::abs(g1) < 1e-9 && std::abs(g2) < 1e-9) break;
    const double det = h11 * h22 - h21 * h21;
    const double da = -(h22 * g1 - h21 * g2) / det, db = -(-h21 * g1 + h11 * g2) / det;
    const double slope = g1 * da + g2 * db;
    double step = 1;
    while (step > 1e-10) {
      const double fa = loss(a + step * da, b + step * db);
      if (fa < f + 1e-4 * step * slope) {
        a += step * da;
        b += step * db;
        f = fa;
        break;
      }
      step /= 2;
    }
    if (step <= 1e-10) break;
  }
  return {a, b};
}

namespace {

void CheckQueueable(int pos, int neg, int folds) {
  const std::string counts = std::to_string(pos + neg) + " labelled trials with features (" +
                             std::to_string(pos) + " success, " + std::to_string(neg) + " failure)";
  if (folds < 2)
    throw std::invalid_argument("--folds " + std::to_string(folds) + ": needs 2 or more");
  if (pos + neg < folds) {
    throw std::invalid_argument("the store has " + counts + ", fewer than the " +
                                std::to_string(folds) + " folds");
  }
  if (pos == 0 || neg == 0) {
    throw std::invalid_argument("the store has " + counts +
                                ": one class only, so no label can be told wrong by a learner");
  }
  if (std::min(pos, neg) < folds) {
    throw std::invalid_argument("the store has " + counts + ": every one of the " +
                                std::to_string(folds) + " folds needs both classes; use --folds " +
                                std::to_string(std::max(2, std::min(pos, neg))) + " or fewer");
  }
}

}  // namespace

SuspectInputs ReadSuspectInputs(const storage::Store& store, const SuspectOptions& options) {
  SuspectInputs in{PrepareTraining(store, options.kind, std::nullopt, options.extra, std::nullopt),
                   store.SensorRecords(),
                   {}};
  const auto [pos, neg] = in.prepared.data.ClassCounts();
  CheckQueueable(pos, neg, options.folds);
  storage::TrialFilter f;
  f.with_predictions = false;
  for (const storage::TrialSummary& r : store.ListTrials(f)) in.results[r.id] = {r.result, r.cause};
  return in;
}

SuspectQueue RankSuspects(const storage::Store& store, const SuspectOptions& options,
                          const ProgressFn& progress) {
  return RankSuspects(ReadSuspectInputs(store, options), options, progress);
}

SuspectQueue RankSuspects(const SuspectInputs& in, const SuspectOptions& options,
                          const ProgressFn& progress) {
  SuspectQueue q;
  q.options = options;
  const PreparedTraining& prepared = in.prepared;
  std::tie(q.successes, q.failures) = prepared.data.ClassCounts();
  CheckQueueable(q.successes, q.failures, options.folds);
  const core::CrossValidationResult cv =
      core::CrossValidate(prepared.data, options.folds, options.params.seed,
                          MakeTrainer(options.kind, options.params), [&](int done) {
                            if (progress) progress({done, options.folds, ""});
                          });
  std::vector<double> scores;
  for (const core::Prediction& p : cv.out_of_fold) scores.push_back(p.score);
  if (options.kind == core::ModelKind::kLinearSvm) {
    std::tie(q.platt_a, q.platt_b) = FitPlattSigmoid(scores, prepared.data.y);
  }
  for (size_t i = 0; i < prepared.items.size(); ++i) {
    Suspect s;
    s.trial_id = prepared.items[i].trial_id;
    s.label = prepared.items[i].label;
    const double score = scores[i];
    s.p_success = options.kind == core::ModelKind::kLinearSvm
                      ? 1 / (1 + std::exp(q.platt_a * score + q.platt_b))
                      : std::clamp(score, 0.0, 1.0);
    const bool success = s.label == storage::Label::kSuccess;
    s.model_doubt = success ? 1 - s.p_success : s.p_success;
    if (const auto it = in.sensed.find(s.trial_id); it != in.sensed.end()) {
      s.sensed = it->second.first;
      s.planned_opening = it->second.second;
    }
    s.sensor_doubt = core::SensorDoubt(s.sensed.margin, success);
    if (success && s.planned_opening && s.sensed.readings.opening_after_lift) {
      const double z =
          (*s.sensed.readings.opening_after_lift - *s.planned_opening) / options.width_tolerance;
      s.width_doubt = 1 - std::exp(-0.5 * z * z);
    }
    s.score = 1 - (1 - s.model_doubt) * (1 - s.sensor_doubt) * (1 - s.width_doubt);
    if (const auto it = in.results.find(s.trial_id); it != in.results.end()) {
      s.result = it->second.first;
      s.cause = it->second.second;
    }
    // the collision stop is the controller's own event: the pick failed, whatever else says
    if (s.result == core::PickResult::kBlocked && !success) s.score = 0;
    q.suspects.push_back(s);
  }
  std::stable_sort(q.suspects.begin(), q.suspects.end(), [](const Suspect& a, const Suspect& b) {
    return a.score != b.score ? a.score > b.score : a.trial_id < b.trial_id;
  });
  return q;
}

FoundCounts CountFound(const std::vector<bool>& wrong_in_order) {
  FoundCounts c;
  c.queue = static_cast<int>(wrong_in_order.size());
  c.wrong = static_cast<int>(std::count(wrong_in_order.begin(), wrong_in_order.end(), true));
  c.top_10_size = (c.queue + 9) / 10;
  for (int i = 0; i < c.queue; ++i) {
    if (!wrong_in_order[static_cast<size_t>(i)]) continue;
    c.in_top_k += i < c.wrong;
    c.in_top_10 += i < c.top_10_size;
  }
  return c;
}

OrderComparison CompareOrders(const SuspectQueue& queue,
                              const std::map<int64_t, storage::Outcome>& truth, uint64_t seed) {
  const std::vector<Suspect>& s = queue.suspects;
  auto wrong = [&](const Suspect& x) {
    const auto it = truth.find(x.trial_id);
    return it != truth.end() && it->second != storage::Outcome::kUnknown &&
           storage::LabelOf(it->second) != x.label;
  };
  auto counts = [&](std::vector<size_t> order) {
    std::vector<bool> flags;
    for (size_t i : order) flags.push_back(wrong(s[i]));
    return CountFound(flags);
  };
  std::vector<size_t> base(s.size());
  std::iota(base.begin(), base.end(), size_t{0});
  OrderComparison c;
  c.suspect = counts(base);
  auto sorted_by = [&](auto key) {  // ascending key, ties by trial id
    std::vector<size_t> o = base;
    std::stable_sort(o.begin(), o.end(), [&](size_t a, size_t b) {
      const double ka = key(s[a]), kb = key(s[b]);
      return ka != kb ? ka < kb : s[a].trial_id < s[b].trial_id;
    });
    return o;
  };
  c.model_alone = counts(sorted_by([](const Suspect& x) { return -x.model_doubt; }));
  c.uncertainty = counts(sorted_by([](const Suspect& x) { return std::abs(x.p_success - 0.5); }));
  std::vector<size_t> shuffled =
      sorted_by([](const Suspect& x) { return static_cast<double>(x.trial_id); });
  core::Rng rng(core::SplitMix64(seed));
  core::Shuffle(std::span<size_t>(shuffled), rng);
  c.random = counts(shuffled);
  return c;
}

}  // namespace binpick::app
