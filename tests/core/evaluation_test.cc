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

// Textbook values: 7 of 10 gives [0.3968, 0.8922]; n successes in n trials has the closed
// lower bound n / (n + z²) (the paper's 33 of 33: 0.8957); 0 of n starts at 0.
TEST(WilsonInterval, MatchesClosedFormsAndTextbookValues) {
  const RateInterval a = WilsonInterval(7, 10);
  EXPECT_NEAR(a.lo, 0.396778, 1e-6);
  EXPECT_NEAR(a.hi, 0.892209, 1e-6);
  const RateInterval all = WilsonInterval(33, 33);
  EXPECT_NEAR(all.lo, 33 / (33 + kZ95 * kZ95), 1e-12);
  EXPECT_EQ(all.hi, 1.0);
  const RateInterval none = WilsonInterval(0, 20);
  EXPECT_EQ(none.lo, 0.0);
  EXPECT_NEAR(none.hi, 0.161125, 1e-6);
  const RateInterval empty = WilsonInterval(0, 0);
  EXPECT_EQ(empty.lo, 0.0);
  EXPECT_EQ(empty.hi, 1.0);
  // wider at 99 % than at 95 %, narrower with more trials at the same rate
  EXPECT_LT(WilsonInterval(7, 10, 2.5758).lo, a.lo);
  EXPECT_GT(WilsonInterval(70, 100).lo, a.lo);
  EXPECT_THROW(WilsonInterval(11, 10), std::invalid_argument);
  EXPECT_THROW(WilsonInterval(-1, 10), std::invalid_argument);
  EXPECT_THROW(WilsonInterval(1, 10, 0), std::invalid_argument);
}

// 45 of 100 against 30 of 100: pooled 0.375, z = 0.15 / 0.06847 = 2.1909, p = 0.02846.
TEST(CompareProportions, PooledZTestMatchesAWorkedExample) {
  const ProportionComparison c = CompareProportions(45, 100, 30, 100);
  EXPECT_NEAR(c.difference, 0.15, 1e-12);
  EXPECT_NEAR(c.z, 2.190890, 1e-6);
  EXPECT_NEAR(c.p_value, 0.028460, 1e-6);
  const ProportionComparison swapped = CompareProportions(30, 100, 45, 100);
  EXPECT_NEAR(swapped.z, -c.z, 1e-12);
  EXPECT_NEAR(swapped.p_value, c.p_value, 1e-12);
  // nothing to compare: no trials, or every trial alike
  EXPECT_EQ(CompareProportions(3, 10, 0, 0).p_value, 1.0);
  EXPECT_EQ(CompareProportions(10, 10, 20, 20).p_value, 1.0);
  EXPECT_THROW(CompareProportions(5, 4, 1, 2), std::invalid_argument);
}

// Five scores worked by hand; the tie at 0.8 moves as one.
TEST(PrecisionRecallCurve, OnePointPerDistinctScoreWithMidpointThresholds) {
  const std::vector<double> scores = {0.5, 0.9, 0.8, 0.1, 0.8};
  const std::vector<int> labels = {1, 1, 1, -1, -1};
  const std::vector<OperatingPoint> curve = PrecisionRecallCurve(scores, labels);
  ASSERT_EQ(curve.size(), 4u);
  const double thresholds[] = {0.85, 0.65, 0.3, 0.1};
  const int predicted[] = {1, 3, 4, 5}, tp[] = {1, 2, 3, 3};
  for (size_t k = 0; k < 4; ++k) {
    EXPECT_NEAR(curve[k].threshold, thresholds[k], 1e-12) << k;
    EXPECT_EQ(curve[k].predicted_success, predicted[k]) << k;
    EXPECT_EQ(curve[k].true_positives, tp[k]) << k;
    EXPECT_EQ(curve[k].total, 5);
    EXPECT_EQ(curve[k].positives, 3);
    // the threshold does what the point says on the same scores
    int at_or_above = 0;
    for (double s : scores) at_or_above += s >= curve[k].threshold;
    EXPECT_EQ(at_or_above, predicted[k]) << k;
  }
  EXPECT_EQ(curve[1].lowest_score, 0.8);
  EXPECT_EQ(curve[3].lowest_score, 0.1);
  EXPECT_NEAR(*curve[1].precision(), 2.0 / 3, 1e-12);
  EXPECT_NEAR(curve[2].rate(), 0.8, 1e-12);
  EXPECT_NEAR(curve[2].recall(), 1.0, 1e-12);
  // the most picks at a precision: 0.75 lets 4 through, 0.9 and 1 only the best one
  EXPECT_EQ(PointForPrecision(curve, 0.75)->predicted_success, 4);
  EXPECT_EQ(PointForPrecision(curve, 0.6)->predicted_success, 5);
  EXPECT_EQ(PointForPrecision(curve, 0.9)->predicted_success, 1);
  EXPECT_EQ(PointForPrecision(curve, 1.0)->predicted_success, 1);
  // a point resting on too few samples does not count
  EXPECT_FALSE(PointForPrecision(curve, 1.0, 2));
  EXPECT_EQ(PointForPrecision(curve, 0.6, 2)->predicted_success, 5);
  EXPECT_THROW(PointForPrecision(curve, 0), std::invalid_argument);
  EXPECT_THROW(PointForPrecision(curve, 1.01), std::invalid_argument);
  // no point reaches a precision when the best score failed
  const std::vector<OperatingPoint> worst =
      PrecisionRecallCurve(std::vector<double>{1, 0}, std::vector<int>{-1, 1});
  EXPECT_FALSE(PointForPrecision(worst, 0.6));
  EXPECT_THROW(PrecisionRecallCurve(std::vector<double>{1}, std::vector<int>{0}),
               std::invalid_argument);
  EXPECT_THROW(PrecisionRecallCurve(std::vector<double>{1, 2}, std::vector<int>{1}),
               std::invalid_argument);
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
  const auto reported =
      CrossValidate(d, 4, 1, SvmTrainer(), [&](int done) { calls.push_back(done); });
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
