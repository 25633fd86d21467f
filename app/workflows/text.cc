#include "app/workflows/text.h"

#include <cstdio>
#include <iomanip>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "storage/store.h"

namespace binpick::app {

std::string Percent(std::optional<double> v) {
  if (!v) return "n/a";
  std::ostringstream s;
  s << std::fixed << std::setprecision(1) << 100.0 * *v << " %";
  return s.str();
}

std::string ArmText(std::optional<double> hand_force, std::optional<double> shortfall,
                    std::optional<core::PickPhase> stop_phase) {
  std::vector<std::string> parts;
  char buf[96];
  if (hand_force) {
    std::snprintf(buf, sizeof buf, "the hand met at most %.1f N", *hand_force);
    parts.push_back(buf);
  }
  if (shortfall && *shortfall > 0) {
    std::snprintf(buf, sizeof buf, "stalled %.1f mm short of the grasp", *shortfall * 1000);
    parts.push_back(buf);
  }
  if (stop_phase) {
    parts.push_back("the collision stop tripped during " +
                    std::string(core::PickPhaseName(*stop_phase)));
  }
  std::string text;
  for (size_t k = 0; k < parts.size(); ++k) text += (k == 0 ? "" : "; ") + parts[k];
  return text;
}

std::string PoseText(const storage::PartPoseRecord& pose) {
  std::string verdict = pose.accepted ? "accepted" : "rejected";
  if (!pose.accepted) {
    if (!pose.rejected_by) {
      verdict += " (gates not stored)";
    } else {
      for (size_t k = 0; k < pose.rejected_by->size(); ++k)
        verdict += (k == 0 ? " by " : ", ") + (*pose.rejected_by)[k];
    }
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, ": error %.1f mm", pose.error * 1000);
  verdict += buf;
  if (pose.inlier_fraction) {
    std::snprintf(buf, sizeof buf, ", inliers %.0f %%", *pose.inlier_fraction * 100);
    verdict += buf;
  }
  if (pose.violations) {
    std::snprintf(buf, sizeof buf, ", seen through %.0f %%", *pose.violations * 100);
    verdict += buf;
  }
  if (pose.outside) {
    std::snprintf(buf, sizeof buf, ", %.1f mm out of the bin", *pose.outside * 1000);
    verdict += buf;
  }
  return verdict;
}

std::string RateText(int k, int n) {
  std::ostringstream s;
  if (n == 0) return "n/a of 0";
  const core::RateInterval ci = core::WilsonInterval(k, n);
  s << std::fixed << std::setprecision(1) << 100.0 * k / n << " % [" << 100 * ci.lo << ", "
    << 100 * ci.hi << "] of " << n;
  return s.str();
}

std::string DifferenceText(int k1, int n1, int k2, int n2) {
  const core::ProportionComparison c = core::CompareProportions(k1, n1, k2, n2);
  std::ostringstream s;
  s << std::showpos << std::fixed << std::setprecision(1) << 100 * c.difference << std::noshowpos
    << " points, p = " << std::setprecision(c.p_value < 0.001 ? 4 : 3) << c.p_value;
  return s.str();
}

std::string FormatConfusion(const core::ConfusionMatrix& cm, const std::string& in) {
  const int tp = cm.succeeded_identified_success, fn = cm.succeeded_identified_failure,
            fp = cm.failed_identified_success, tn = cm.failed_identified_failure;
  const int n = cm.total();
  std::ostringstream s;
  s << in << "                    identified as success   identified as failure\n";
  s << in << "picking succeeded   " << std::setw(21) << tp << "   " << std::setw(21) << fn << "\n";
  s << in << "picking failed      " << std::setw(21) << fp << "   " << std::setw(21) << tn << "\n";
  s << in << "success rate when stopping on predicted failure: " << RateText(tp, tp + fp) << "\n";
  s << in << "rate of predicting successful cases: " << RateText(tp, n) << "\n";
  s << in << "accuracy: " << RateText(tp + tn, n)
    << "   picking success rate: " << RateText(tp + fn, n) << "\n";
  s << in << "(rates with their Wilson 95 % intervals)\n";
  return s.str();
}

std::optional<core::ConfusionMatrix> CrossValidatedConfusion(const std::string& cv_json) {
  const auto cv = nlohmann::json::parse(cv_json.empty() ? "{}" : cv_json);
  if (!cv.contains("confusion")) return std::nullopt;
  const auto& j = cv["confusion"];
  core::ConfusionMatrix m;
  m.succeeded_identified_success = j.value("succeeded_identified_success", 0);
  m.succeeded_identified_failure = j.value("succeeded_identified_failure", 0);
  m.failed_identified_success = j.value("failed_identified_success", 0);
  m.failed_identified_failure = j.value("failed_identified_failure", 0);
  return m;
}

std::string ConfusionJson(const core::ConfusionMatrix& cm) {
  auto opt = [](std::optional<double> v) {
    return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
  };
  nlohmann::ordered_json j;
  j["succeeded_identified_success"] = cm.succeeded_identified_success;
  j["succeeded_identified_failure"] = cm.succeeded_identified_failure;
  j["failed_identified_success"] = cm.failed_identified_success;
  j["failed_identified_failure"] = cm.failed_identified_failure;
  j["precision_of_predicted_success"] = opt(cm.PrecisionOfPredictedSuccess());
  j["rate_of_predicting_success"] = opt(cm.RateOfPredictingSuccess());
  j["accuracy"] = opt(cm.Accuracy());
  j["success_rate"] = opt(cm.SuccessRate());
  auto ci = [](int k, int n) {
    const core::RateInterval i = core::WilsonInterval(k, n);
    return nlohmann::json::array({i.lo, i.hi});
  };
  const int tp = cm.succeeded_identified_success, n = cm.total();
  j["precision_ci95"] = ci(tp, tp + cm.failed_identified_success);
  j["rate_of_predicting_success_ci95"] = ci(tp, n);
  j["accuracy_ci95"] = ci(tp + cm.failed_identified_failure, n);
  j["success_rate_ci95"] = ci(tp + cm.succeeded_identified_failure, n);
  return j.dump();
}

}  // namespace binpick::app
