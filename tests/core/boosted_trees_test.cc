// Gradient-boosted trees: XGBoost trains them, binpick evaluates them. The trees binpick keeps
// must predict what XGBoost itself predicts, and behave as a discriminator should.
#include "core/boosted_trees.h"

#include <cmath>

#include <gtest/gtest.h>
#include <xgboost/c_api.h>

#include "core/random.h"

namespace binpick::core {
namespace {

// Histograms whose label is a rule of two bins (success iff bins 0 and 6 hold fewer than 9).
Dataset RuleData(int m, uint64_t seed) {
  Rng rng(seed);
  std::vector<SweptVolumeFeatures> rows;
  std::vector<int> labels;
  for (int i = 0; i < m; ++i) {
    SweptVolumeFeatures f;
    f.histogram.resize(25);
    for (int& c : f.histogram) c = static_cast<int>(UniformIndex(rng, 10));
    labels.push_back(f.histogram[0] + f.histogram[6] < 9 ? 1 : -1);
    rows.push_back(f);
  }
  return MakeDataset(ModelKind::kBoostedTrees, {}, rows, labels);
}

TEST(BoostedTrees, PredictsWhatXgboostPredicts) {
  const Dataset data = RuleData(300, 5);
  BoostParams p;
  p.rounds = 30;
  p.seed = 9;
  const auto model = TrainBoostedTrees(data, p);
  ASSERT_EQ(model->trees().size(), 30u);
  // the same training through XGBoost's own API, then its own predictions
  const auto rows = static_cast<bst_ulong>(data.x.rows()),
             cols = static_cast<bst_ulong>(data.x.cols());
  std::vector<float> x(rows * cols), y(rows);
  for (bst_ulong i = 0; i < rows; ++i) {
    for (bst_ulong j = 0; j < cols; ++j)
      x[i * cols + j] =
          static_cast<float>(data.x(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)));
    y[i] = data.y[i] > 0 ? 1.f : 0.f;
  }
  DMatrixHandle d = nullptr;
  ASSERT_EQ(XGDMatrixCreateFromMat(x.data(), rows, cols, std::nanf(""), &d), 0);
  ASSERT_EQ(XGDMatrixSetFloatInfo(d, "label", y.data(), rows), 0);
  BoosterHandle b = nullptr;
  ASSERT_EQ(XGBoosterCreate(&d, 1, &b), 0);
  for (const auto& [k, v] :
       std::vector<std::pair<const char*, const char*>>{{"objective", "binary:logistic"},
                                                        {"tree_method", "exact"},
                                                        {"nthread", "1"},
                                                        {"verbosity", "0"},
                                                        {"base_score", "0.5"},
                                                        {"max_depth", "3"},
                                                        {"eta", "0.100000"},
                                                        {"subsample", "0.800000"},
                                                        {"min_child_weight", "1.000000"},
                                                        {"lambda", "1.000000"},
                                                        {"seed", "9"}}) {
    ASSERT_EQ(XGBoosterSetParam(b, k, v), 0);
  }
  for (int r = 0; r < 30; ++r) ASSERT_EQ(XGBoosterUpdateOneIter(b, r, d), 0);
  bst_ulong n = 0;
  const float* out = nullptr;
  ASSERT_EQ(XGBoosterPredict(b, d, 0, 0, 0, &n, &out), 0);
  ASSERT_EQ(n, rows);
  for (bst_ulong i = 0; i < rows; ++i) {
    const Prediction ours =
        model->PredictVector(data.x.row(static_cast<Eigen::Index>(i)).transpose());
    EXPECT_NEAR(ours.score, out[i], 2e-6) << "row " << i;  // XGBoost sums leaves in float
  }
  XGBoosterFree(b);
  XGDMatrixFree(d);
}

TEST(BoostedTrees, LearnsTheRuleDeterministicallyAndRoundTrips) {
  const Dataset train = RuleData(400, 1), test = RuleData(200, 2);
  BoostParams p;
  const auto a = TrainBoostedTrees(train, p);
  const auto again = TrainBoostedTrees(train, p);
  EXPECT_EQ(a->Serialize(), again->Serialize());  // the same data and seed, the same model
  p.seed = 2;
  EXPECT_NE(TrainBoostedTrees(train, p)->Serialize(), a->Serialize());  // subsampling by seed
  int right = 0;
  for (Eigen::Index i = 0; i < test.x.rows(); ++i) {
    const Prediction q = a->PredictVector(test.x.row(i).transpose());
    EXPECT_GE(q.score, 0.0);
    EXPECT_LE(q.score, 1.0);
    EXPECT_EQ(q.success, q.score >= 0.5);
    right += q.success == (test.y[static_cast<size_t>(i)] > 0);
  }
  EXPECT_GE(right, 180) << right;  // held out: 90 % or better
  const auto loaded = DeserializeModel(a->Serialize());
  ASSERT_EQ(loaded->kind(), ModelKind::kBoostedTrees);
  EXPECT_EQ(loaded->threshold(), 0.5);
  for (Eigen::Index i = 0; i < 20; ++i) {
    EXPECT_EQ(loaded->PredictVector(test.x.row(i).transpose()).score,
              a->PredictVector(test.x.row(i).transpose()).score);
  }
}

// One stump worked by hand: x0 < 2.5 goes to the leaf of −1, else +1 (a value equal to the
// split goes right, as XGBoost sends it).
TEST(BoostedTrees, AStumpSplitsAsXgboostDoes) {
  std::vector<BoostNode> stump(3);
  stump[0] = {0, 2.5f, 1, 2, 0};
  stump[1].leaf = -1;
  stump[2].leaf = 1;
  const BoostedTrees model({}, BoostParams{}, 25, {stump});
  Eigen::VectorXd x = Eigen::VectorXd::Zero(25);
  EXPECT_NEAR(model.PredictVector(x).score, 1 / (1 + std::exp(1.0)), 1e-12);
  x[0] = 2.5;
  EXPECT_NEAR(model.PredictVector(x).score, 1 / (1 + std::exp(-1.0)), 1e-12);
  EXPECT_THROW(model.PredictVector(Eigen::VectorXd::Zero(3)), std::invalid_argument);
  // a child that points back would loop: refused
  std::vector<BoostNode> loop = stump;
  loop[0].no = 0;
  EXPECT_THROW(BoostedTrees({}, BoostParams{}, 25, {loop}), std::invalid_argument);
  BoostParams bad;
  bad.learning_rate = 0;
  EXPECT_THROW(bad.Validate(), std::invalid_argument);
  EXPECT_THROW(TrainBoostedTrees(MakeDataset(ModelKind::kRandomForest, {}, {}, {}), {}),
               std::invalid_argument);
}

}  // namespace
}  // namespace binpick::core
