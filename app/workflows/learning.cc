#include "app/workflows/learning.h"

#include <algorithm>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace binpick::app {

core::Trainer MakeTrainer(core::ModelKind kind, const TrainingParams& params) {
  if (kind == core::ModelKind::kLinearSvm) {
    return [p = params.svm](const core::Dataset& d) -> std::unique_ptr<core::Discriminator> {
      return core::TrainLinearSvm(d, p);
    };
  }
  if (kind == core::ModelKind::kBoostedTrees) {
    core::BoostParams bp = params.boost;
    bp.seed = params.seed;
    return [bp](const core::Dataset& d) -> std::unique_ptr<core::Discriminator> {
      return core::TrainBoostedTrees(d, bp);
    };
  }
  core::ForestParams fp = params.forest;
  fp.seed = params.seed;
  return [fp](const core::Dataset& d) -> std::unique_ptr<core::Discriminator> {
    return core::TrainRandomForest(d, fp);
  };
}

core::Trainer TrainerLike(const core::Discriminator& model) {
  TrainingParams p;
  if (const auto* svm = dynamic_cast<const core::LinearSvm*>(&model)) p.svm = svm->params();
  if (const auto* rf = dynamic_cast<const core::RandomForest*>(&model)) {
    p.forest = rf->params();
    p.seed = rf->params().seed;
  }
  if (const auto* gbt = dynamic_cast<const core::BoostedTrees*>(&model)) {
    p.boost = gbt->params();
    p.seed = gbt->params().seed;
  }
  return MakeTrainer(model.kind(), p);
}

namespace {
int CappedFolds(const core::Dataset& data, int cv_folds) {
  const auto [pos, neg] = data.ClassCounts();
  const int folds = std::min({cv_folds, pos, neg});
  return folds >= 2 ? folds : 0;
}
}  // namespace

int ModelsToTrain(const core::Dataset& data, int cv_folds) {
  return 1 + CappedFolds(data, cv_folds);
}

TrainedModel TrainAndValidate(const core::Dataset& data, const TrainingParams& params, int cv_folds,
                              const std::function<void(int, int)>& progress) {
  const core::Trainer trainer = MakeTrainer(data.kind, params);
  const int folds = CappedFolds(data, cv_folds), total = 1 + folds;
  TrainedModel out;
  out.model = trainer(data);
  out.training = core::Evaluate(*out.model, data);
  if (progress) progress(1, total);
  if (folds >= 2) {
    out.cv = core::CrossValidate(data, folds, params.seed, trainer, [&](int done) {
      if (progress) progress(1 + done, total);
    });
    out.curve = core::PrecisionRecallCurve(*out.cv, data.y);
  }
  return out;
}

std::vector<core::OperatingPoint> ReachableCurve(const TrainedModel& trained,
                                                 const core::Dataset& data) {
  std::vector<double> scores(static_cast<size_t>(data.size()));
  for (int i = 0; i < data.size(); ++i) {
    scores[static_cast<size_t>(i)] = trained.model->PredictVector(data.x.row(i).transpose()).score;
  }
  std::sort(scores.begin(), scores.end(), std::greater<>());
  // the threshold the final model lets exactly kMinOperatingPointSupport training picks through
  if (scores.size() < static_cast<size_t>(kMinOperatingPointSupport)) return {};
  const double lowest = scores[static_cast<size_t>(kMinOperatingPointSupport) - 1];
  std::vector<core::OperatingPoint> out;
  for (const core::OperatingPoint& p : trained.curve) {
    if (p.threshold <= lowest) out.push_back(p);
  }
  return out;
}

void SetOperatingPoint(TrainedModel& trained, const core::Dataset& data, double target) {
  if (!(target > 0 && target <= 1)) {
    throw std::invalid_argument("--target-precision " + std::to_string(target) +
                                ": must be in (0, 1]");
  }
  if (!trained.cv) {
    throw std::invalid_argument(
        "--target-precision needs cross-validation (--cv 2 or more) to choose a threshold on");
  }
  const std::vector<core::OperatingPoint> reachable = ReachableCurve(trained, data);
  const std::optional<core::OperatingPoint> point =
      core::PointForPrecision(reachable, target, kMinOperatingPointSupport);
  if (!point) {
    double best = 0;
    int at = 0;
    for (const core::OperatingPoint& p : reachable) {
      if (p.predicted_success < kMinOperatingPointSupport) continue;
      if (p.precision().value_or(0) > best) best = *p.precision(), at = p.predicted_success;
    }
    std::ostringstream s;
    s << "no decision threshold reaches precision " << target << " in " << trained.cv->folds
      << "-fold cross-validation with at least " << kMinOperatingPointSupport
      << " picks predicted to succeed";
    if (core::PointForPrecision(trained.curve, target, kMinOperatingPointSupport)) {
      s << " by both the folds' models and the model trained on all " << data.size()
        << " picks (the folds' reach it, where the final model lets fewer than "
        << kMinOperatingPointSupport << " of its training picks through)";
    }
    if (at > 0) {
      s << ": the highest is " << std::fixed << std::setprecision(1) << 100 * best << " % (" << at
        << " of " << data.size() << " picks predicted to succeed)";
    }
    throw std::runtime_error(s.str());
  }
  ApplyOperatingPoint(trained, data, *point);
  trained.target_precision = target;
}

void ApplyOperatingPoint(TrainedModel& trained, const core::Dataset& data,
                         const core::OperatingPoint& point) {
  if (!trained.cv) throw std::invalid_argument("an operating point needs cross-validation");
  trained.model = trained.model->WithThreshold(point.threshold);
  trained.training = core::Evaluate(*trained.model, data);
  trained.cv->pooled = core::ConfusionAt(*trained.cv, data.y, point.threshold);
  trained.target_precision.reset();
}

std::string CurveJson(const std::vector<core::OperatingPoint>& curve) {
  nlohmann::ordered_json j;
  j["threshold"] = nlohmann::json::array();
  j["lowest_score"] = nlohmann::json::array();
  j["predicted"] = nlohmann::json::array();
  j["true_positives"] = nlohmann::json::array();
  for (const core::OperatingPoint& p : curve) {
    j["threshold"].push_back(p.threshold);
    j["lowest_score"].push_back(p.lowest_score);
    j["predicted"].push_back(p.predicted_success);
    j["true_positives"].push_back(p.true_positives);
  }
  j["total"] = curve.empty() ? 0 : curve.front().total;
  j["positives"] = curve.empty() ? 0 : curve.front().positives;
  return j.dump();
}

std::vector<core::OperatingPoint> StoredCurve(const std::string& cv_json) {
  const auto cv = nlohmann::json::parse(cv_json.empty() ? "{}" : cv_json);
  std::vector<core::OperatingPoint> curve;
  if (!cv.contains("pr_curve")) return curve;
  const auto& c = cv["pr_curve"];
  for (size_t k = 0; k < c["threshold"].size(); ++k) {
    core::OperatingPoint p;
    p.threshold = c["threshold"][k].get<double>();
    p.lowest_score = c["lowest_score"][k].get<double>();
    p.predicted_success = c["predicted"][k].get<int>();
    p.true_positives = c["true_positives"][k].get<int>();
    p.total = c["total"].get<int>();
    p.positives = c["positives"].get<int>();
    curve.push_back(p);
  }
  return curve;
}

std::optional<core::OperatingPoint> PointAt(const std::vector<core::OperatingPoint>& curve,
                                            double threshold) {
  // scores fall along the curve: the last point whose lowest score reaches the threshold
  std::optional<core::OperatingPoint> at;
  for (const core::OperatingPoint& p : curve) {
    if (p.lowest_score < threshold) break;
    at = p;
  }
  return at;
}

std::string DescribeModel(const core::Discriminator& model) {
  std::ostringstream s;
  if (const auto* svm = dynamic_cast<const core::LinearSvm*>(&model)) {
    const auto [a, c] = svm->RawHyperplane();
    // the decision boundary at the model's threshold t: a · x + c = t
    s << "linear SVM, C = " << svm->params().c << "; boundary " << a[0] << " * sum_h + " << a[1]
      << " * sum_d + ";
    // an extra set's counts, one weight per count
    const Eigen::Index counts = a.size() - (model.grasp_record() ? 1 : 0);
    for (Eigen::Index i = 2; i < counts; ++i) {
      s << a[i] << " * " << core::ExtraFeaturesName(*model.extra_features()) << "[" << i - 2
        << "] + ";
    }
    if (model.grasp_record()) s << a[counts] << " * grasp_rate + ";
    s << c - svm->threshold() << " = 0 (success at or above 0)";
  } else if (const auto* rf = dynamic_cast<const core::RandomForest*>(&model)) {
    s << "random forest, " << rf->params().num_trees
      << " trees, depth <= " << rf->params().max_depth << ", " << 100 * rf->params().subsample
      << " % subsets, seed " << rf->params().seed;
  } else if (const auto* gbt = dynamic_cast<const core::BoostedTrees*>(&model)) {
    const core::BoostParams& p = gbt->params();
    s << "gradient-boosted trees (XGBoost), " << gbt->trees().size()
      << " rounds, depth <= " << p.max_depth << ", learning rate " << p.learning_rate << ", "
      << 100 * p.subsample << " % subsets, seed " << p.seed;
  }
  if (model.extra_features()) {
    s << "; reads the paper's features and " << core::ExtraFeaturesName(*model.extra_features());
  }
  if (const auto& r = model.grasp_record()) {
    int seen = 0;
    for (const int k : r->picks) seen += k > 0 ? 1 : 0;
    s << "; reads the grasp's record (" << seen << " grasps executed in training, success "
      << std::setprecision(3) << 100 * r->prior_mean << " %, " << r->prior_picks << " prior picks)";
  }
  return s.str();
}

}  // namespace binpick::app
