#include "core/linear_svm.h"

#include <gtest/gtest.h>

#include "core/random.h"

namespace binpick::core {
namespace {

// (Σh, Σd) samples: success when Σd is small, whatever Σh is
Dataset SeparableOnSumD(int m, uint64_t seed, bool failure_first) {
  Rng rng(seed);
  Dataset d;
  d.kind = ModelKind::kLinearSvm;
  d.x.resize(m, 2);
  for (int i = 0; i < m; ++i) {
    const bool success = (i % 2 == 0) != failure_first;
    d.x(i, 0) = UniformReal(rng, 0, 3);
    d.x(i, 1) = success ? UniformReal(rng, 0, 0.4) : UniformReal(rng, 0.6, 1.0);
    d.y.push_back(success ? 1 : -1);
  }
  return d;
}

TEST(LinearSvm, SeparatesDataAndScoreSignMeansSuccess) {
  for (const bool failure_first : {false, true}) {
    const auto svm = TrainLinearSvm(SeparableOnSumD(200, 1, failure_first), SvmParams{});
    EXPECT_TRUE(svm->PredictVector(Eigen::Vector2d(1.5, 0.1)).success) << failure_first;
    EXPECT_GT(svm->PredictVector(Eigen::Vector2d(1.5, 0.1)).score, 0);
    EXPECT_FALSE(svm->PredictVector(Eigen::Vector2d(1.5, 0.9)).success) << failure_first;
    const Dataset test = SeparableOnSumD(200, 2, false);
    int correct = 0;
    for (int i = 0; i < test.size(); ++i)
      correct += svm->PredictVector(test.x.row(i).transpose()).success == (test.y[i] > 0);
    EXPECT_GE(correct, 196);
    // Σd carries the decision; Σh is noise
    const auto [a, c] = svm->RawHyperplane();
    EXPECT_LT(a[1], 0);
    EXPECT_GT(std::abs(a[1]), 5 * std::abs(a[0]));
  }
}

TEST(LinearSvm, RawHyperplaneAgreesWithScore) {
  const auto svm = TrainLinearSvm(SeparableOnSumD(100, 3, false), SvmParams{});
  const auto [a, c] = svm->RawHyperplane();
  for (const Eigen::Vector2d& x : {Eigen::Vector2d(0.2, 0.3), Eigen::Vector2d(2.0, 0.7)}) {
    EXPECT_NEAR(a.dot(x) + c, svm->PredictVector(x).score, 1e-12);
  }
}

TEST(LinearSvm, DeterministicBytes) {
  const Dataset d = SeparableOnSumD(100, 4, false);
  EXPECT_EQ(TrainLinearSvm(d, SvmParams{})->Serialize(),
            TrainLinearSvm(d, SvmParams{})->Serialize());
}

TEST(LinearSvm, ClassWeightMovesTheBoundary) {
  // overlapping classes: weighting failures more makes the SVM say success less often
  Rng rng(5);
  Dataset d;
  d.kind = ModelKind::kLinearSvm;
  d.x.resize(400, 2);
  for (int i = 0; i < 400; ++i) {
    const bool success = i % 2 == 0;
    d.x(i, 0) = UniformReal(rng, 0, 1);
    d.x(i, 1) = success ? UniformReal(rng, 0, 0.7) : UniformReal(rng, 0.3, 1.0);
    d.y.push_back(success ? 1 : -1);
  }
  SvmParams heavy;
  heavy.weight_failure = 5;
  const auto plain = TrainLinearSvm(d, SvmParams{});
  const auto cautious = TrainLinearSvm(d, heavy);
  int plain_yes = 0;
  int cautious_yes = 0;
  for (int i = 0; i < d.size(); ++i) {
    plain_yes += plain->PredictVector(d.x.row(i).transpose()).success;
    cautious_yes += cautious->PredictVector(d.x.row(i).transpose()).success;
  }
  EXPECT_LT(cautious_yes, plain_yes);
}

TEST(LinearSvm, RejectsBadInputWithMessages) {
  Dataset d = SeparableOnSumD(10, 1, false);
  auto message = [](const Dataset& data) {
    try {
      TrainLinearSvm(data, SvmParams{});
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  Dataset empty;
  empty.x.resize(0, 2);
  EXPECT_NE(message(empty).find("empty"), std::string::npos);
  Dataset single = d;
  for (int& y : single.y) y = 1;
  EXPECT_NE(message(single).find("single class"), std::string::npos);
  Dataset nan = d;
  nan.x(3, 1) = NAN;
  EXPECT_NE(message(nan).find("row 3 column 1"), std::string::npos);
  Dataset inf = d;
  inf.x(2, 0) = INFINITY;
  EXPECT_NE(message(inf).find("not finite"), std::string::npos);
  Dataset wide = d;
  wide.x.conservativeResize(Eigen::NoChange, 3);
  EXPECT_NE(message(wide).find("feature columns"), std::string::npos);
  Dataset short_labels = d;
  short_labels.y.pop_back();
  EXPECT_NE(message(short_labels).find("labels"), std::string::npos);
  Dataset bad_label = d;
  bad_label.y[0] = 0;
  EXPECT_NE(message(bad_label).find("+1 or -1"), std::string::npos);
  SvmParams p;
  p.c = -1;
  EXPECT_THROW(TrainLinearSvm(d, p), std::invalid_argument);
}

}  // namespace
}  // namespace binpick::core
