#include "core/random_forest.h"

#include <gtest/gtest.h>

#include "core/random.h"

namespace binpick::core {
namespace {

// a forest dataset on a 1x1 "histogram" layout (one feature), or wider when asked
Dataset OneFeature(const std::vector<double>& x, const std::vector<int>& y) {
  Dataset d;
  d.kind = ModelKind::kRandomForest;
  d.layout = {1, 1, 0.01, 0.01};
  d.x.resize(static_cast<Eigen::Index>(x.size()), 1);
  for (std::size_t i = 0; i < x.size(); ++i) d.x(static_cast<Eigen::Index>(i), 0) = x[i];
  d.y = y;
  return d;
}

Dataset RandomHistograms(int m, uint64_t seed) {
  Rng rng(seed);
  Dataset d;
  d.kind = ModelKind::kRandomForest;
  d.x.resize(m, 25);
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < 25; ++j) d.x(i, j) = static_cast<double>(UniformIndex(rng, 20));
    // success when the deep central bins are light (a rule the forest can learn)
    d.y.push_back(d.x(i, 12) + d.x(i, 17) < 20 ? 1 : -1);
  }
  return d;
}

ForestParams SingleTree(int depth) {
  ForestParams p;
  p.num_trees = 1;
  p.max_depth = depth;
  p.subsample = 1.0;
  return p;
}

TEST(RandomForest, LeafValuesAreSuccessFractions) {
  const auto forest = TrainRandomForest(OneFeature({0, 1, 2, 3}, {-1, -1, 1, 1}), SingleTree(1));
  const auto& nodes = forest->trees()[0];
  ASSERT_EQ(nodes.size(), 3u);
  EXPECT_EQ(nodes[0].feature, 0);
  EXPECT_DOUBLE_EQ(nodes[0].threshold, 1.5);
  EXPECT_DOUBLE_EQ(nodes[nodes[0].left].value, 0.0);
  EXPECT_DOUBLE_EQ(nodes[nodes[0].right].value, 1.0);
  EXPECT_DOUBLE_EQ(forest->PredictVector(Eigen::VectorXd::Constant(1, 0.5)).score, 0.0);
  EXPECT_TRUE(forest->PredictVector(Eigen::VectorXd::Constant(1, 2.5)).success);
}

TEST(RandomForest, SplitMinimisesGini) {
  // x 1..6 labelled + + - + - -: weighted Gini is lowest (0.75, tied) after 2 and after 4;
  // the first is kept
  const auto forest =
      TrainRandomForest(OneFeature({1, 2, 3, 4, 5, 6}, {1, 1, -1, 1, -1, -1}), SingleTree(1));
  EXPECT_DOUBLE_EQ(forest->trees()[0][0].threshold, 2.5);
  const auto& nodes = forest->trees()[0];
  EXPECT_DOUBLE_EQ(nodes[nodes[0].right].value, 0.25);  // 1 success of 4
}

TEST(RandomForest, DepthZeroPredictsTheSubsetsSuccessFraction) {
  const auto forest =
      TrainRandomForest(OneFeature({0, 1, 2, 3, 4}, {1, 1, 1, -1, -1}), SingleTree(0));
  EXPECT_EQ(forest->trees()[0].size(), 1u);
  EXPECT_DOUBLE_EQ(forest->PredictVector(Eigen::VectorXd::Constant(1, 9)).score, 0.6);
}

TEST(RandomForest, MaxDepthIsRespected) {
  const Dataset d = RandomHistograms(400, 3);
  ForestParams p;
  p.num_trees = 20;
  p.max_depth = 3;
  const auto forest = TrainRandomForest(d, p);
  for (const auto& nodes : forest->trees()) {
    // depth of each node by walking from the root
    std::vector<int> depth(nodes.size(), 0);
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      if (nodes[i].feature < 0) continue;
      depth[nodes[i].left] = depth[i] + 1;
      depth[nodes[i].right] = depth[i] + 1;
    }
    EXPECT_LE(*std::max_element(depth.begin(), depth.end()), 3);
  }
}

TEST(RandomForest, EachTreeSeesSeventyPercentWithoutReplacement) {
  const Dataset d = RandomHistograms(100, 5);
  ForestParams p;
  p.num_trees = 10;
  const auto forest = TrainRandomForest(d, p);
  for (const auto& nodes : forest->trees()) EXPECT_EQ(nodes[0].count, 70u);
}

TEST(RandomForest, LearnsARuleAndGeneralises) {
  const auto forest = TrainRandomForest(RandomHistograms(600, 1), ForestParams{});
  const Dataset test = RandomHistograms(300, 2);
  int correct = 0;
  for (int i = 0; i < test.size(); ++i) {
    correct += forest->PredictVector(test.x.row(i).transpose()).success == (test.y[i] > 0);
  }
  EXPECT_GT(correct, 270);  // > 90 % on a rule of two features
}

TEST(RandomForest, SameDataAndSeedGiveIdenticalBytes) {
  const Dataset d = RandomHistograms(300, 9);
  ForestParams p;
  p.num_trees = 30;
  p.seed = 42;
  const auto a = TrainRandomForest(d, p)->Serialize();
  const auto b = TrainRandomForest(d, p)->Serialize();
  EXPECT_EQ(a, b);
  p.seed = 43;
  EXPECT_NE(a, TrainRandomForest(d, p)->Serialize());
}

TEST(RandomForest, FeaturesPerSplitDrawsFromTheSeed) {
  const Dataset d = RandomHistograms(300, 9);
  ForestParams p;
  p.num_trees = 10;
  p.features_per_split = 5;
  EXPECT_EQ(TrainRandomForest(d, p)->Serialize(), TrainRandomForest(d, p)->Serialize());
}

TEST(RandomForest, RejectsBadParamsAndInput) {
  const Dataset d = RandomHistograms(50, 1);
  ForestParams p;
  p.subsample = 0;
  EXPECT_THROW(TrainRandomForest(d, p), std::invalid_argument);
  p = {};
  p.num_trees = 0;
  EXPECT_THROW(TrainRandomForest(d, p), std::invalid_argument);
  const auto forest = TrainRandomForest(d, ForestParams{});
  EXPECT_THROW(forest->PredictVector(Eigen::VectorXd::Zero(24)), std::invalid_argument);
  Eigen::VectorXd nan_x = Eigen::VectorXd::Zero(25);
  nan_x[3] = NAN;
  EXPECT_THROW(forest->PredictVector(nan_x), std::invalid_argument);
}

}  // namespace
}  // namespace binpick::core
