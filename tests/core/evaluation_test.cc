#include "core/evaluation.h"

#include <gtest/gtest.h>

#include "core/linear_svm.h"
#include "core/random.h"

namespace binpick::core {
namespace {

ConfusionMatrix FromCounts(int ss, int sf, int fs, int ff) {
  // rebuild the matrix trial by trial, as an evaluation would
  ConfusionMatrix cm;
  for (int i = 0; i < ss; ++i) cm.Add(1, 1);
  for (int i = 0; i < sf; ++i) cm.Add(1, -1);
  for (int i = 0; i < fs; ++i) cm.Add(-1, 1);
  for (int i = 0; i < ff; ++i) cm.Add(-1, -1);
  return cm;
}

TEST(ConfusionMatrix, PaperTableIGivesTheSvmFigures) {
  // Table I: succeeded 33 / 7, failed 0 / 10
  const ConfusionMatrix svm = FromCounts(33, 7, 0, 10);
  EXPECT_EQ(svm.total(), 50);
  EXPECT_DOUBLE_EQ(*svm.PrecisionOfPredictedSuccess(), 1.0);  // "100 %"
  EXPECT_DOUBLE_EQ(*svm.RateOfPredictingSuccess(), 0.66);     // "66.0 %"
  EXPECT_DOUBLE_EQ(*svm.SuccessRate(), 40.0 / 50.0);          // "40 out of 50 trials"
  EXPECT_DOUBLE_EQ(*svm.Accuracy(), 43.0 / 50.0);
}

TEST(ConfusionMatrix, PaperTableIIGivesTheForestFigures) {
  // Table II: succeeded 39 / 3, failed 3 / 5
  const ConfusionMatrix rf = FromCounts(39, 3, 3, 5);
  EXPECT_NEAR(*rf.PrecisionOfPredictedSuccess(), 0.929, 0.0005);  // "92.9 %" = 39 / 42
  EXPECT_DOUBLE_EQ(*rf.RateOfPredictingSuccess(), 0.78);          // "78.0 %" = 39 / 50
  EXPECT_DOUBLE_EQ(*rf.SuccessRate(), 42.0 / 50.0);               // "42 out of 50 trials"
}

TEST(ConfusionMatrix, UndefinedRatesAreEmpty) {
  const ConfusionMatrix none = FromCounts(0, 4, 0, 3);
  EXPECT_FALSE(none.PrecisionOfPredictedSuccess());
  EXPECT_DOUBLE_EQ(*none.RateOfPredictingSuccess(), 0.0);
  EXPECT_FALSE(ConfusionMatrix{}.Accuracy());
  ConfusionMatrix cm;
  EXPECT_THROW(cm.Add(0, 1), std::invalid_argument);
}

Dataset Noisy(int m, uint64_t seed) {
  Rng rng(seed);
  Dataset d;
  d.kind = ModelKind::kLinearSvm;
  d.x.resize(m, 2);
  for (int i = 0; i < m; ++i) {
    const bool success = i % 3 != 0;  // two successes for each failure
    d.x(i, 0) = UniformReal(rng, 0, 1);
    d.x(i, 1) = (success ? 0.3 : 0.7) + 0.25 * StandardNormal(rng);
    d.y.push_back(success ? 1 : -1);
  }
  return d;
}

Trainer SvmTrainer() {
  return [](const Dataset& d) -> std::unique_ptr<Discriminator> {
    return TrainLinearSvm(d, SvmParams{});
  };
}

TEST(CrossValidate, FoldsAreStratifiedAndCoverEverySample) {
  const Dataset d = Noisy(90, 1);
  const CrossValidationResult cv = CrossValidate(d, 5, 7, SvmTrainer());
  EXPECT_EQ(cv.pooled.total(), 90);
  std::vector<int> pos(5, 0);
  std::vector<int> neg(5, 0);
  for (int i = 0; i < d.size(); ++i) {
    ASSERT_GE(cv.fold_of_sample[i], 0);
    (d.y[i] > 0 ? pos : neg)[cv.fold_of_sample[i]]++;
  }
  for (int f = 0; f < 5; ++f) {
    EXPECT_EQ(pos[f], 12);  // 60 successes over 5 folds
    EXPECT_EQ(neg[f], 6);   // 30 failures
    EXPECT_EQ(cv.per_fold[f].total(), 18);
  }
  // pooled is the sum of the folds
  ConfusionMatrix sum;
  for (const auto& f : cv.per_fold) {
    sum.succeeded_identified_success += f.succeeded_identified_success;
    sum.succeeded_identified_failure += f.succeeded_identified_failure;
    sum.failed_identified_success += f.failed_identified_success;
    sum.failed_identified_failure += f.failed_identified_failure;
  }
  EXPECT_EQ(sum, cv.pooled);
  EXPECT_GT(*cv.pooled.Accuracy(), 0.7);
}

TEST(CrossValidate, SeedDecidesTheFolds) {
  const Dataset d = Noisy(60, 2);
  const auto a = CrossValidate(d, 4, 1, SvmTrainer());
  const auto b = CrossValidate(d, 4, 1, SvmTrainer());
  const auto c = CrossValidate(d, 4, 2, SvmTrainer());
  EXPECT_EQ(a.fold_of_sample, b.fold_of_sample);
  EXPECT_EQ(a.pooled, b.pooled);
  EXPECT_NE(a.fold_of_sample, c.fold_of_sample);
}

TEST(CrossValidate, ReportsEachFoldAsItEnds) {
  const Dataset d = Noisy(60, 2);
  std::vector<int> calls;
  const auto reported = CrossValidate(d, 4, 1, SvmTrainer(), [&](int done) { calls.push_back(done); });
  EXPECT_EQ(calls, (std::vector<int>{1, 2, 3, 4}));
  // the callback changes nothing
  EXPECT_EQ(reported.pooled, CrossValidate(d, 4, 1, SvmTrainer()).pooled);
}

TEST(CrossValidate, RejectsTooManyFolds) {
  const Dataset d = Noisy(12, 3);  // 4 failures
  EXPECT_THROW(CrossValidate(d, 5, 1, SvmTrainer()), std::invalid_argument);
  EXPECT_THROW(CrossValidate(d, 1, 1, SvmTrainer()), std::invalid_argument);
  EXPECT_NO_THROW(CrossValidate(d, 4, 1, SvmTrainer()));
}

}  // namespace
}  // namespace binpick::core
