// The review queue on a constructed store with planted wrong labels: the out-of-fold learner
// finds them, the sensor's margin and the planned width add their evidence, a collision stop
// is never suspect, and bad stores are refused with the counts named.
#include "app/workflows/suspects.h"

#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>

#include "core/random.h"
#include "tests/test_dir.h"

namespace binpick::app {
namespace {

using storage::Label;
using storage::Outcome;

// an executed trial whose features say `success` (few points low in the swept volume) or not,
// labelled `label`, with its width reading `opening` [m] against a planned 30 mm
storage::TrialRecord Trial(bool success, Label label, double opening, core::Rng& rng) {
  storage::TrialRecord t;
  t.source = storage::TrialSource::kSimulated;
  t.outcome = label == Label::kSuccess ? Outcome::kSuccess : Outcome::kFailure;
  t.true_outcome = success ? Outcome::kSuccess : Outcome::kFailure;
  t.label = label;
  core::SweptVolumeFeatures f;
  f.histogram.assign(25, 0);
  f.n =
      static_cast<int>(success ? 2 + core::UniformIndex(rng, 6) : 40 + core::UniformIndex(rng, 30));
  f.histogram[success ? 0 : 12] = f.n;
  f.sum_h = 0.002 * f.n;
  f.sum_d = 0.001 * f.n;
  t.features = f;
  storage::CandidateRecord c;
  c.grasp_W = {core::Pose::Identity(), 0.06, 0.03};
  c.fate = core::CandidateFate::kChosen;
  c.features = f;
  t.candidates = {c};
  t.poses = {storage::PartPoseRecord{}};
  t.chosen_candidate = 0;
  t.executed_grasp = c.grasp_W;
  t.pick.result = success ? core::PickResult::kSuccess : core::PickResult::kMissed;
  t.sensed.sensor = core::OutcomeSensor::kWidth;
  t.sensed.readings.opening_after_lift = opening;
  t.sensed.margin = (opening - 0.004) / 0.0005;
  return t;
}

class SuspectsTest : public ::testing::Test {
 protected:
  std::unique_ptr<storage::Store> Make(const std::vector<storage::TrialRecord>& trials) {
    auto s = storage::Store::Open((dir_.path() / ("s" + std::to_string(++n_) + ".db")).string(),
                                  storage::Store::Mode::kCreate);
    EXPECT_TRUE(s) << s.error();
    s.value()->AddTrials(trials);
    return std::move(s).value();
  }
  binpick::testing::TestDir dir_{"suspects"};
  int n_ = 0;
};

SuspectOptions Forest() {
  SuspectOptions o;
  o.kind = core::ModelKind::kRandomForest;
  o.params.forest.num_trees = 30;
  return o;
}

TEST_F(SuspectsTest, PlantedWrongLabelsLeadTheQueue) {
  core::Rng rng(5);
  std::vector<storage::TrialRecord> trials;
  // 60 trials, labels right, readings agreeing: held at the planned 30 mm, or closed on nothing
  for (int k = 0; k < 60; ++k) {
    const bool success = k % 3 == 0;
    trials.push_back(Trial(success, success ? Label::kSuccess : Label::kFailure,
                           success ? 0.0298 : 0.0001, rng));
  }
  // planted: ids 8, 17, 29 failures labelled success (a neighbour carried, read at 30 mm),
  // ids 31, 46 successes labelled failure by a person against the reading
  for (const int id : {8, 17, 29}) {
    trials[static_cast<size_t>(id - 1)] = Trial(false, Label::kSuccess, 0.0301, rng);
  }
  for (const int id : {31, 46}) {
    trials[static_cast<size_t>(id - 1)] = Trial(true, Label::kFailure, 0.0297, rng);
  }
  // id 50: blocked, labelled failure: never suspect, however its features look
  trials[49] = Trial(true, Label::kFailure, 0.0, rng);
  trials[49].pick.result = core::PickResult::kBlocked;
  trials[49].true_outcome = Outcome::kFailure;
  trials[49].sensed = {core::OutcomeSensor::kWidth, {}, std::nullopt};
  const auto store = Make(trials);
  const SuspectQueue q = RankSuspects(*store, Forest());
  ASSERT_EQ(q.suspects.size(), 60u);
  EXPECT_EQ(q.successes + q.failures, 60);
  std::set<int64_t> top;
  for (int i = 0; i < 5; ++i) top.insert(q.suspects[static_cast<size_t>(i)].trial_id);
  EXPECT_EQ(top, (std::set<int64_t>{8, 17, 29, 31, 46}));
  for (int i = 0; i < 5; ++i) {
    const Suspect& s = q.suspects[static_cast<size_t>(i)];
    EXPECT_GT(s.model_doubt, 0.5) << s.trial_id;
    EXPECT_GT(s.score, 0.5) << s.trial_id;
  }
  // the two labelled against their reading have the sensor's doubt too
  for (const Suspect& s : q.suspects) {
    if (s.trial_id == 31 || s.trial_id == 46) {
      EXPECT_GT(s.sensor_doubt, 0.999);
    }
    if (s.trial_id == 50) {
      EXPECT_EQ(s.score, 0);
    }
    if (s.label == Label::kSuccess && s.trial_id != 8 && s.trial_id != 17 && s.trial_id != 29) {
      EXPECT_LT(s.width_doubt, 0.01) << s.trial_id;  // read where planned
    }
  }
  EXPECT_EQ(q.suspects.back().trial_id, 50);
  // the evaluation counts them against the truth
  const OrderComparison c = CompareOrders(q, store->TrueOutcomes(), 1);
  EXPECT_EQ(c.suspect.wrong, 5);
  EXPECT_EQ(c.suspect.in_top_k, 5);
  EXPECT_EQ(c.suspect.top_10_size, 6);
  EXPECT_EQ(c.suspect.in_top_10, 5);
  EXPECT_LE(c.random.in_top_k, 5);
  // the same seed gives the same queue
  const SuspectQueue again = RankSuspects(*store, Forest());
  for (size_t i = 0; i < q.suspects.size(); ++i) {
    EXPECT_EQ(q.suspects[i].trial_id, again.suspects[i].trial_id);
    EXPECT_EQ(q.suspects[i].score, again.suspects[i].score);
  }
}

TEST_F(SuspectsTest, AGripReadAtAnotherWidthThanPlannedIsSuspect) {
  core::Rng rng(9);
  std::vector<storage::TrialRecord> trials;
  for (int k = 0; k < 30; ++k) {
    const bool success = k % 2 == 0;
    trials.push_back(
        Trial(success, success ? Label::kSuccess : Label::kFailure, success ? 0.030 : 0.0, rng));
  }
  // id 1: labelled success with features of success, but read 8 mm wide where 30 mm was planned
  trials[0] = Trial(true, Label::kSuccess, 0.008, rng);
  const auto store = Make(trials);
  const SuspectQueue q = RankSuspects(*store, Forest());
  EXPECT_EQ(q.suspects.front().trial_id, 1);
  EXPECT_GT(q.suspects.front().width_doubt, 0.999);  // 22 mm off at a 2 mm scale
  EXPECT_NEAR(*q.suspects.front().planned_opening, 0.03, 1e-12);
}

TEST_F(SuspectsTest, TheSvmsScoresAreCalibratedByAPlattSigmoid) {
  core::Rng rng(3);
  std::vector<storage::TrialRecord> trials;
  for (int k = 0; k < 40; ++k) {
    const bool success = k % 2 == 0;
    trials.push_back(
        Trial(success, success ? Label::kSuccess : Label::kFailure, success ? 0.03 : 0.0, rng));
  }
  trials[4] = Trial(false, Label::kSuccess, 0.03, rng);  // id 5 planted
  const auto store = Make(trials);
  SuspectOptions o;
  o.kind = core::ModelKind::kLinearSvm;
  const SuspectQueue q = RankSuspects(*store, o);
  EXPECT_LT(q.platt_a, 0);  // higher SVM scores, likelier success
  EXPECT_EQ(q.suspects.front().trial_id, 5);
  for (const Suspect& s : q.suspects) EXPECT_TRUE(s.p_success > 0 && s.p_success < 1);
}

TEST(PlattTest, FitsTheSigmoidOfKnownData) {
  // scores whose success frequency follows 1 / (1 + exp(-2 s)): a = -2, b = 0
  std::vector<double> s;
  std::vector<int> y;
  core::Rng rng(1);
  for (int i = 0; i < 20000; ++i) {
    const double x = core::UniformReal(rng, -3, 3);
    s.push_back(x);
    y.push_back(core::UniformUnit(rng) < 1 / (1 + std::exp(-2 * x)) ? 1 : -1);
  }
  const auto [a, b] = FitPlattSigmoid(s, y);
  EXPECT_NEAR(a, -2, 0.1);
  EXPECT_NEAR(b, 0, 0.06);
  EXPECT_THROW(FitPlattSigmoid({}, {}), std::invalid_argument);
  EXPECT_THROW(FitPlattSigmoid({1.0}, {1, -1}), std::invalid_argument);
}

TEST(CountFoundTest, CountsTheTopKAndTheTopTenth) {
  // 20 in the queue, 3 wrong at positions 0, 2 and 5: top 3 holds 2, the top 2 (10 %) holds 1
  std::vector<bool> w(20, false);
  w[0] = w[2] = w[5] = true;
  const FoundCounts c = CountFound(w);
  EXPECT_EQ(c.wrong, 3);
  EXPECT_EQ(c.queue, 20);
  EXPECT_EQ(c.in_top_k, 2);
  EXPECT_EQ(c.top_10_size, 2);
  EXPECT_EQ(c.in_top_10, 1);
  EXPECT_EQ(CountFound({}).top_10_size, 0);
}

TEST_F(SuspectsTest, StoresTheQueueCannotRankAreRefusedWithTheirCounts) {
  core::Rng rng(2);
  auto message = [&](const std::vector<storage::TrialRecord>& trials, int folds) {
    const auto store = Make(trials);
    SuspectOptions o = Forest();
    o.folds = folds;
    try {
      RankSuspects(*store, o);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  std::vector<storage::TrialRecord> three;
  for (int k = 0; k < 3; ++k)
    three.push_back(Trial(k == 0, k == 0 ? Label::kSuccess : Label::kFailure, 0.03, rng));
  EXPECT_NE(message(three, 5).find("3 labelled trials with features (1 success, 2 failure), "
                                   "fewer than the 5 folds"),
            std::string::npos);
  std::vector<storage::TrialRecord> one_class;
  for (int k = 0; k < 8; ++k) one_class.push_back(Trial(false, Label::kFailure, 0.0, rng));
  EXPECT_NE(message(one_class, 5).find("one class only"), std::string::npos);
  std::vector<storage::TrialRecord> few_successes = one_class;
  few_successes.push_back(Trial(true, Label::kSuccess, 0.03, rng));
  few_successes.push_back(Trial(true, Label::kSuccess, 0.03, rng));
  EXPECT_NE(message(few_successes, 5).find("use --folds 2 or fewer"), std::string::npos);
}

}  // namespace
}  // namespace binpick::app
