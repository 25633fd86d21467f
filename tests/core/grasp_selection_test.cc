#include "core/grasp_selection.h"

#include <gtest/gtest.h>

#include <map>
#include <set>

#include "tests/core/test_fixtures.h"

namespace binpick::core {
namespace {

// predicts success iff fewer than 5 points are in the volume
class CountDiscriminator final : public Discriminator {
 public:
  CountDiscriminator() : Discriminator(0.5) {}
  ModelKind kind() const override { return ModelKind::kRandomForest; }
  const FeatureLayout& layout() const override { return layout_; }
  int input_dim() const override { return 25; }
  Prediction PredictVector(const Eigen::VectorXd& x) const override {
    const double n = x.sum();
    return Verdict(n < 5 ? 1.0 : 0.0);
  }
  std::vector<uint8_t> Serialize() const override { return {}; }

 private:
  FeatureLayout layout_;
};

// scores 10 − n − 10 Σh, predicts success from 5.5 up
class ScoreDiscriminator final : public Discriminator {
 public:
  ScoreDiscriminator() : Discriminator(5.5) {}
  ModelKind kind() const override { return ModelKind::kRandomForest; }  // x: the histogram
  const FeatureLayout& layout() const override { return layout_; }
  int input_dim() const override { return 25; }
  Prediction PredictVector(const Eigen::VectorXd& x) const override {
    return Verdict(10 - x.sum() - 10 * sum_h_of_n_.at(static_cast<int>(x.sum())));
  }
  std::vector<uint8_t> Serialize() const override { return {}; }
  std::map<int, double> sum_h_of_n_;  // the fixture's Σh by n (its n are distinct)

 private:
  FeatureLayout layout_;
};

SweptVolumeFeatures Features(int n, double sum_h, double sum_d) {
  SweptVolumeFeatures f;
  f.n = n;
  f.sum_h = sum_h;
  f.sum_d = sum_d;
  f.histogram.assign(25, 0);
  f.histogram[0] = n;
  return f;
}

TEST(SplitByQuality, EqualSubsetsForDistinctIndices) {
  const std::vector<double> s = {9, 8, 7, 6, 5, 4, 3, 2, 1};
  const QualitySplit split = SplitByQuality(s, 3);
  ASSERT_EQ(split.thresholds.size(), 2u);
  EXPECT_EQ(split.thresholds[0], 6);  // subset 0: I > 6
  EXPECT_EQ(split.thresholds[1], 3);  // subset 1: 3 < I <= 6
  EXPECT_EQ(split.subset_of, (std::vector<int>{0, 0, 0, 1, 1, 1, 2, 2, 2}));
}

TEST(SplitByQuality, TiesStayTogether) {
  // the same grasp on e = 2 parts gives equal indices
  const std::vector<double> s = {5, 5, 4, 4, 3, 3, 2, 2, 1, 1};
  const QualitySplit split = SplitByQuality(s, 3);
  std::map<double, std::set<int>> subsets_of_value;
  for (std::size_t i = 0; i < s.size(); ++i) subsets_of_value[s[i]].insert(split.subset_of[i]);
  for (const auto& [value, subsets] : subsets_of_value) EXPECT_EQ(subsets.size(), 1u) << value;
  std::vector<int> sizes(3, 0);
  for (int k : split.subset_of) ++sizes[k];
  // 10 / 3: cuts near 3.33 and 6.67 land on the tie boundaries 4 and 6
  EXPECT_EQ(sizes, (std::vector<int>{4, 2, 4}));
}

TEST(SplitByQuality, AllEqualGivesOneSubset) {
  const QualitySplit split = SplitByQuality(std::vector<double>(6, 1.0), 3);
  EXPECT_EQ(split.num_subsets(), 1);
  EXPECT_THROW(SplitByQuality(std::vector<double>{1.0}, 0), std::invalid_argument);
}

class SelectGraspTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // nine candidates with stability 9..1: subsets {0,1,2}, {3,4,5}, {6,7,8}
    for (int i = 0; i < 9; ++i) {
      GraspCandidate c;
      c.grasp = i;
      c.stability = 9 - i;
      candidates_.push_back(c);
    }
  }
  std::function<Reachability(const GraspCandidate&)> Reachable(std::set<int> unreachable,
                                                               std::set<int> in_box = {}) {
    return [unreachable, in_box](const GraspCandidate& c) {
      if (in_box.contains(c.grasp)) return Reachability::kCollidesWithBox;
      return unreachable.contains(c.grasp) ? Reachability::kUnreachable : Reachability::kReachable;
    };
  }
  std::function<SweptVolumeFeatures(const GraspCandidate&)> FeaturesOf() {
    return [this](const GraspCandidate& c) {
      ++feature_calls_;
      return features_.at(c.grasp);
    };
  }
  std::vector<GraspCandidate> candidates_;
  std::map<int, SweptVolumeFeatures> features_ = {
      {0, Features(9, 0.5, 0.1)}, {1, Features(2, 0.3, 0.1)}, {2, Features(7, 0.1, 0.0)},
      {3, Features(1, 0.2, 0.2)}, {4, Features(0, 0.0, 0.0)}, {5, Features(4, 0.1, 0.1)},
      {6, Features(0, 0.0, 0.0)}, {7, Features(0, 0.0, 0.0)}, {8, Features(0, 0.0, 0.0)}};
  int feature_calls_ = 0;
  CountDiscriminator discriminator_;
};

TEST_F(SelectGraspTest, ChoosesTheHighestIndexAmongPredictedSuccessesOfTheFirstSubset) {
  const SelectionResult r =
      SelectGrasp(candidates_, SelectionConfig{}, Reachable({}), FeaturesOf(), &discriminator_);
  // subset 0: grasps 0 and 2 are predicted failures (n >= 5), 1 is the only success
  ASSERT_TRUE(r.chosen);
  EXPECT_EQ(*r.chosen, 1);
  EXPECT_EQ(r.candidates[0].fate, CandidateFate::kPredictedFailure);
  EXPECT_EQ(r.candidates[2].fate, CandidateFate::kPredictedFailure);
  EXPECT_NEAR(r.candidates[1].index, -0.4, 1e-12);
  for (int i = 3; i < 9; ++i) EXPECT_EQ(r.candidates[i].fate, CandidateFate::kLaterSubset) << i;
  EXPECT_EQ(feature_calls_, 3);  // later subsets are never evaluated
}

TEST_F(SelectGraspTest, FallsThroughToTheNextSubsetAndRanksByIndex) {
  const SelectionResult r =
      SelectGrasp(candidates_, SelectionConfig{}, Reachable({1}), FeaturesOf(), &discriminator_);
  // subset 0 has nothing left; in subset 1 grasp 4 (I = 0) beats 5 (-0.2) and 3 (-0.4)
  ASSERT_TRUE(r.chosen);
  EXPECT_EQ(*r.chosen, 4);
  EXPECT_EQ(r.candidates[1].fate, CandidateFate::kUnreachable);
  EXPECT_FALSE(r.candidates[1].features);  // unreachable ones are not featurised
  EXPECT_EQ(r.candidates[3].fate, CandidateFate::kLowerIndex);
  EXPECT_EQ(r.candidates[5].fate, CandidateFate::kLowerIndex);
  EXPECT_EQ(r.candidates[6].fate, CandidateFate::kLaterSubset);
}

TEST_F(SelectGraspTest, AlphaAndBetaWeightTheIndex) {
  SelectionConfig config;
  config.alpha = 0.0;  // only Σd counts: grasp 3 (Σd 0.2) now loses to 5 (0.1) and 4 (0)
  config.beta = 1.0;
  features_[4] = Features(1, 0.0, 0.15);
  const SelectionResult r =
      SelectGrasp(candidates_, config, Reachable({0, 1, 2}), FeaturesOf(), &discriminator_);
  ASSERT_TRUE(r.chosen);
  EXPECT_EQ(*r.chosen, 5);
}

TEST_F(SelectGraspTest, TrainingModeIgnoresTheDiscriminatorAndPicksTheMostStable) {
  SelectionConfig config;
  config.training_mode = true;
  const SelectionResult r =
      SelectGrasp(candidates_, config, Reachable({0}), FeaturesOf(), &discriminator_);
  ASSERT_TRUE(r.chosen);
  EXPECT_EQ(*r.chosen, 1);  // grasp 0 is unreachable; grasp 1 has the next stability
  EXPECT_FALSE(r.candidates[1].prediction);
  EXPECT_EQ(r.candidates[2].fate,
            CandidateFate::kLowerIndex);  // n = 7 would fail, but no discriminator
  EXPECT_TRUE(r.candidates[2].features);  // features are still recorded for training
}

TEST_F(SelectGraspTest, NothingQualifies) {
  const SelectionResult r =
      SelectGrasp(candidates_, SelectionConfig{}, Reachable({0, 1, 2, 3, 4, 5, 6, 7, 8}),
                  FeaturesOf(), &discriminator_);
  EXPECT_FALSE(r.chosen);
  for (const auto& c : r.candidates) EXPECT_EQ(c.fate, CandidateFate::kUnreachable);
}

TEST_F(SelectGraspTest, BoxCollisionsHaveTheirOwnFate) {
  // grasp 1 (subset 0's only predicted success) hits the box: subset 0 yields nothing
  const SelectionResult r = SelectGrasp(candidates_, SelectionConfig{}, Reachable({}, {1}),
                                        FeaturesOf(), &discriminator_);
  EXPECT_EQ(r.candidates[1].fate, CandidateFate::kCollidesWithBox);
  EXPECT_FALSE(r.candidates[1].features);
  ASSERT_TRUE(r.chosen);
  EXPECT_NE(r.candidates[*r.chosen].subset, 0);
  EXPECT_EQ(CandidateFateName(CandidateFate::kCollidesWithBox), "collides-with-box");
}

TEST_F(SelectGraspTest, ParallelEvaluationGivesTheSameResult) {
  SelectionConfig parallel;
  parallel.parallel = true;
  auto features = [this](const GraspCandidate& c) { return features_.at(c.grasp); };
  for (const std::set<int>& unreachable :
       {std::set<int>{}, std::set<int>{1}, std::set<int>{0, 1, 2}}) {
    const SelectionResult a = SelectGrasp(candidates_, SelectionConfig{}, Reachable(unreachable),
                                          features, &discriminator_);
    const SelectionResult b =
        SelectGrasp(candidates_, parallel, Reachable(unreachable), features, &discriminator_);
    ASSERT_EQ(a.chosen, b.chosen);
    for (size_t i = 0; i < a.candidates.size(); ++i) {
      EXPECT_EQ(a.candidates[i].fate, b.candidates[i].fate) << i;
      EXPECT_EQ(a.candidates[i].index, b.candidates[i].index) << i;
    }
  }
}

// By score: every subset is evaluated, and the surest prediction wins wherever it is.
TEST_F(SelectGraspTest, ChoosingByScoreTakesTheSurestPredictionOfEverySubset) {
  // n and Σh per grasp: distinct n, so ScoreDiscriminator reads Σh back from n
  features_ = {{0, Features(9, 0.5, 0.1)},  {1, Features(2, 0.3, 0.1)}, {2, Features(7, 0.1, 0.0)},
               {3, Features(1, 0.2, 0.2)},  {4, Features(3, 0.0, 0.0)}, {5, Features(4, 0.1, 0.1)},
               {6, Features(0, 0.05, 0.0)}, {7, Features(5, 0.0, 0.0)}, {8, Features(6, 0.0, 0.0)}};
  ScoreDiscriminator scorer;
  for (const auto& [grasp, f] : features_) scorer.sum_h_of_n_[f.n] = f.sum_h;
  // scores: 0: -4, 1: 5, 2: 2, 3: 7, 4: 7, 5: 5, 6: 9.5, 7: 5, 8: 4; successes from 5.5: 3, 4, 6
  SelectionConfig by_index;
  const SelectionResult paper =
      SelectGrasp(candidates_, by_index, Reachable({}), FeaturesOf(), &scorer);
  ASSERT_TRUE(paper.chosen);
  EXPECT_EQ(*paper.chosen, 4);  // subset 1 is the first with a success; 4 has I = 0
  EXPECT_EQ(feature_calls_, 6);
  SelectionConfig by_score;
  by_score.rule = ChoiceRule::kScore;
  feature_calls_ = 0;
  const SelectionResult r =
      SelectGrasp(candidates_, by_score, Reachable({}), FeaturesOf(), &scorer);
  ASSERT_TRUE(r.chosen);
  EXPECT_EQ(*r.chosen, 6);  // subset 2, score 9.5
  EXPECT_EQ(feature_calls_, 9);
  EXPECT_EQ(r.candidates[3].fate, CandidateFate::kLowerIndex);
  EXPECT_EQ(r.candidates[4].fate, CandidateFate::kLowerIndex);
  EXPECT_EQ(r.candidates[1].fate, CandidateFate::kPredictedFailure);
  for (const auto& c : r.candidates) EXPECT_NE(c.fate, CandidateFate::kLaterSubset);
  // equal scores (3 and 4: 7) go to the higher I: without 6, grasp 4 (I = 0) beats 3 (-0.4)
  const SelectionResult tie =
      SelectGrasp(candidates_, by_score, Reachable({6}), FeaturesOf(), &scorer);
  ASSERT_TRUE(tie.chosen);
  EXPECT_EQ(*tie.chosen, 4);
  // training mode has no scores: the most stable, as ever
  by_score.training_mode = true;
  const SelectionResult training =
      SelectGrasp(candidates_, by_score, Reachable({}), FeaturesOf(), &scorer);
  ASSERT_TRUE(training.chosen);
  EXPECT_EQ(*training.chosen, 0);
}

TEST(ChoiceRule, NamesParseBackAndOthersAreRefused) {
  for (const ChoiceRule r : {ChoiceRule::kIndex, ChoiceRule::kScore}) {
    EXPECT_EQ(ParseChoiceRule(ChoiceRuleName(r)), r);
  }
  try {
    ParseChoiceRule("best");
    FAIL() << "accepted 'best'";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'best'"), std::string::npos) << e.what();
  }
}

TEST(MakeCandidates, ComposesPosesAndOpenings) {
  const GripperModel gripper = testing::RoundGripper();
  GraspRecord g;
  g.X_OG.translation() = Eigen::Vector3d(0.01, 0, 0.1);
  g.finger_joint_angles = {std::asin(0.375), std::asin(0.375)};  // 0.015 m per finger
  g.stability = 0.7;
  Pose X_WO = Pose::Identity();
  X_WO.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  X_WO.translation() = Eigen::Vector3d(1, 2, 3);
  const std::vector<GraspRecord> db = {g};
  const std::vector<Pose> poses = {Pose::Identity(), X_WO};
  const auto c = MakeCandidates(db, poses, gripper);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c[1].object, 1);
  EXPECT_TRUE(c[1].grasp_W.X_WG.translation().isApprox(Eigen::Vector3d(1, 2.01, 3.1)));
  EXPECT_NEAR(c[1].grasp_W.grasp_opening, 0.03, 1e-12);
  EXPECT_EQ(c[1].grasp_W.preshape_opening, gripper.preshape_opening);
  GraspRecord too_wide = g;
  too_wide.finger_joint_angles = {1.1, 1.1};
  EXPECT_THROW(MakeCandidates(std::vector<GraspRecord>{too_wide}, poses, gripper),
               std::invalid_argument);
}

}  // namespace
}  // namespace binpick::core
