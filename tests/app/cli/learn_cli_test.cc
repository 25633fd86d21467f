// train --grasp-record and operating-point through the binpick binary, on stores written
// through the storage API with analytic trials (no simulation).
#include <algorithm>
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include "core/discriminator.h"
#include "storage/store.h"
#include "tests/app/cli/cli_runner.h"
#include "tests/storage/store_fixtures.h"
#include "tests/test_dir.h"

namespace {

using binpick::testing::Binpick;
using binpick::testing::CliRun;
namespace st = binpick::storage;

class LearnCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto s = st::Store::Open(path(), st::Store::Mode::kCreate);
    ASSERT_TRUE(s) << s.error();
    store_ = std::move(s).value();
  }
  std::string path() const { return (test_dir_.path() / "s.db").string(); }
  // a trial whose executed grasp is database grasp `grasp`, with the same swept volume as
  // every other (the features say nothing), labelled `success`
  st::TrialRecord Trial(int grasp, bool success) {
    st::TrialRecord t = st::store_testing::FullTrial(rng_);
    t.mode = st::TrialMode::kTraining;
    t.candidates[0].grasp = grasp;
    t.outcome = success ? st::Outcome::kSuccess : st::Outcome::kFailure;
    t.label = success ? st::Label::kSuccess : st::Label::kFailure;
    return t;
  }
  binpick::testing::TestDir test_dir_{"binpick_learn_cli_"};
  binpick::core::Rng rng_{21};
  std::unique_ptr<st::Store> store_;
};

TEST_F(LearnCliTest, AModelWithTheGraspRecordReadsTheGraspAndSaysSo) {
  // grasp 4 failed in all of its 12 picks, grasps 0 and 1 succeeded in 10 of 12 each
  std::vector<st::TrialRecord> trials;
  for (int k = 0; k < 12; ++k) {
    trials.push_back(Trial(4, false));
    trials.push_back(Trial(0, k < 10));
    trials.push_back(Trial(1, k >= 2));
  }
  store_->AddTrials(trials);
  const CliRun plain = Binpick("train " + path() + " --kind svm --cv 3");
  ASSERT_EQ(plain.code, 0) << plain.err;
  const CliRun r = Binpick("train " + path() + " --kind svm --cv 3 --grasp-record");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find(" * grasp_rate + "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("reads the grasp's record (3 grasps executed in training, success 55.6 %"),
            std::string::npos)
      << r.out;
  const auto models = nlohmann::json::parse(Binpick("models --json " + path()).out);
  ASSERT_EQ(models.size(), 2u);
  EXPECT_FALSE(models[0]["params"].contains("grasp_record"));
  EXPECT_EQ(models[1]["params"]["grasp_record"]["grasps"], 5);
  EXPECT_EQ(models[1]["training_digest"], models[0]["training_digest"]);
  // the stored model reads each trial's executed grasp: grasp 4's trials score lowest
  const auto with_record = binpick::core::DeserializeModel(store_->LoadModel(2)->bytes);
  ASSERT_TRUE(with_record->grasp_record());
  EXPECT_EQ(with_record->grasp_record()->picks, (std::vector<int>{12, 12, 0, 0, 12}));
  double worst_other = 1e9;
  double best_grasp4 = -1e9;
  for (const auto& [id, p] : store_->Predictions(2)) {
    const auto t = store_->LoadTrial(id, false);
    const int g = t->candidates[0].grasp;
    (g == 4 ? best_grasp4 : worst_other) =
        g == 4 ? std::max(best_grasp4, p.score) : std::min(worst_other, p.score);
  }
  EXPECT_LT(best_grasp4, worst_other);
  // the paper's model cannot tell the grasps apart: one score for all
  const auto paper = store_->Predictions(1);
  for (const auto& [id, p] : paper) EXPECT_EQ(p.score, paper[0].second.score) << "trial " << id;
  const CliRun e = Binpick("evaluate --json " + path() + " --model 2");
  ASSERT_EQ(e.code, 0) << e.err;
  EXPECT_EQ(nlohmann::json::parse(e.out)["samples"], 36);

  // a feature CSV names no trial's grasp: a usage error, nothing written
  ASSERT_EQ(
      Binpick("export " + path() + " --features " + (test_dir_.path() / "f.csv").string()).code, 0);
  const CliRun csv =
      Binpick("train --kind svm --grasp-record --data " + (test_dir_.path() / "f.csv").string() +
              " --out " + (test_dir_.path() / "m.bpm").string());
  EXPECT_EQ(csv.code, 2);
  EXPECT_NE(csv.err.find("--grasp-record"), std::string::npos) << csv.err;
  EXPECT_FALSE(std::filesystem::exists(test_dir_.path() / "m.bpm"));
}

TEST_F(LearnCliTest, AnOperatingPointIsSetOnThePicksTheModelChoseAndStoredAsANewModel) {
  std::vector<st::TrialRecord> training;
  for (int k = 0; k < 8; ++k) training.push_back(Trial(k % 3, k % 2 == 0));
  store_->AddTrials(training);
  ASSERT_EQ(Binpick("train " + path() + " --kind svm --cv 2").code, 0);
  // 40 picks model 1 chose, scored 0.0125 k (k = 1 … 40): those of k ≥ 21 succeeded, and
  // k = 5, 10, 15, 20. Keeping k ≥ 19 keeps 22 picks, 21 successes (95.5 %); k ≥ 18 would be
  // 21 of 23 (91.3 %): at 0.95 the threshold lies between the scores of k = 18 and 19.
  std::vector<st::TrialRecord> chosen;
  for (int k = 1; k <= 40; ++k) {
    st::TrialRecord t = Trial(0, k >= 21 || k % 5 == 0);
    t.mode = st::TrialMode::kDiscriminator;
    t.model_id = 1;
    t.candidates[0].model_id = 1;
    t.candidates[0].prediction = binpick::core::Prediction{true, 0.0125 * k};
    chosen.push_back(t);
  }
  // a pick it skipped and one of another model's are not among them
  st::TrialRecord skipped = chosen[0];
  skipped.status = st::TrialStatus::kSkipped;
  chosen.push_back(skipped);
  store_->AddTrials(chosen);

  const CliRun r = Binpick("operating-point " + path() + " --model 1 --target-precision 0.95");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("model 1 chose 40 picks"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("60.0 % [44.6, 73.7] of 40 succeeded"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("keeps 55.0 % [39.8, 69.3] of 40 of them, of which 95.5 % [78.2, 99.2] of "
                       "22 succeeded"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("stored as model 2"), std::string::npos) << r.out;
  const auto models = nlohmann::json::parse(Binpick("models --json " + path()).out);
  ASSERT_EQ(models.size(), 2u);
  EXPECT_NEAR(models[1]["threshold"].get<double>(), 0.0125 * 18.5, 1e-12);
  EXPECT_EQ(models[1]["training_digest"], models[0]["training_digest"]);
  EXPECT_EQ(models[1]["params"], models[0]["params"]);
  const auto& op = models[1]["cross_validation"]["operating_point"];
  EXPECT_EQ(op["on_picks_of_model"], 1);
  EXPECT_EQ(op["picks"], 40);
  EXPECT_EQ(op["kept"], 22);
  EXPECT_EQ(op["kept_successes"], 21);
  const auto copy = binpick::core::DeserializeModel(store_->LoadModel(2)->bytes);
  const auto original = binpick::core::DeserializeModel(store_->LoadModel(1)->bytes);
  const auto f = *store_->LoadTrial(1, false)->features;
  EXPECT_EQ(copy->Predict(f).score, original->Predict(f).score);  // the same model otherwise

  // bad input: one line, exit 1 (2 for usage), nothing written
  auto refused = [&](const std::string& args, const std::string& says, int code) {
    const CliRun bad = Binpick("operating-point " + path() + " " + args);
    EXPECT_EQ(bad.code, code) << args;
    // (a usage error adds CLI11's line that points at --help)
    EXPECT_EQ(std::count(bad.err.begin(), bad.err.end(), '\n'), code == 2 ? 2 : 1) << bad.err;
    EXPECT_NE(bad.err.find(says), std::string::npos) << args << ": " << bad.err;
    EXPECT_EQ(store_->ListModels().size(), 2u) << args;
  };
  refused("--model 1 --target-precision 1.5", "--target-precision 1.5", 1);
  refused("--model 1 --target-precision 0", "must be in (0, 1]", 1);
  refused("--model 1 --target-precision 1 --min-picks 25",
          "no threshold reaches precision 1 on the 40 picks model 1 chose with at least 25", 1);
  refused("--model 1 --min-picks 0", "--min-picks 0", 1);
  refused("--model 9", "no model with id 9", 1);
  refused("--model 2", "model 2 chose no executed, labelled pick", 1);
  refused("--model x", "--model", 2);
}

// suspects: the queue through the binary, and a one-line error with exit 1 and the store
// unchanged for an unknown kind, fewer labelled trials than folds, and one class only
TEST_F(LearnCliTest, SuspectsRanksTheQueueAndRefusesWhatItCannotRank) {
  std::vector<st::TrialRecord> trials;
  for (int k = 0; k < 3; ++k) trials.push_back(Trial(0, k == 0));
  store_->AddTrials(trials);
  const std::string before = store_->ContentDigest();
  const CliRun kind = Binpick("suspects " + path() + " --kind knn");
  EXPECT_EQ(kind.code, 1);
  EXPECT_EQ(kind.err, "binpick: error: --kind 'knn' is not svm, rf or gbt\n");
  const CliRun few = Binpick("suspects " + path());
  EXPECT_EQ(few.code, 1);
  EXPECT_EQ(few.err,
            "binpick: error: the store has 3 labelled trials with features (1 success, 2 "
            "failure), fewer than the 5 folds\n");
  // one class only: 12 failures
  auto other = st::Store::Open((test_dir_.path() / "one.db").string(), st::Store::Mode::kCreate);
  ASSERT_TRUE(other) << other.error();
  std::vector<st::TrialRecord> failures;
  for (int k = 0; k < 12; ++k) failures.push_back(Trial(0, false));
  other.value()->AddTrials(failures);
  const std::string one_before = other.value()->ContentDigest();
  const CliRun one = Binpick("suspects " + (test_dir_.path() / "one.db").string());
  EXPECT_EQ(one.code, 1);
  EXPECT_NE(one.err.find("one class only"), std::string::npos) << one.err;
  EXPECT_EQ(std::count(one.err.begin(), one.err.end(), '\n'), 1) << one.err;
  EXPECT_EQ(other.value()->ContentDigest(), one_before);
  EXPECT_EQ(store_->ContentDigest(), before);
  // enough of both: the queue, as a table and as JSON with every labelled trial
  std::vector<st::TrialRecord> more;
  for (int k = 0; k < 20; ++k) more.push_back(Trial(0, k % 2 == 0));
  store_->AddTrials(more);
  const CliRun table = Binpick("suspects " + path() + " --top 3 --evaluate");
  ASSERT_EQ(table.code, 0) << table.err;
  EXPECT_NE(table.out.find("23 labelled trials (11 success, 12 failure), rf"), std::string::npos)
      << table.out;
  EXPECT_NE(table.out.find("against the simulator's judgement"), std::string::npos) << table.out;
  const CliRun json = Binpick("suspects " + path() + " --top 0 --json --kind svm");
  ASSERT_EQ(json.code, 0) << json.err;
  const auto j = nlohmann::json::parse(json.out);
  ASSERT_EQ(j["suspects"].size(), 23u);
  for (size_t i = 1; i < j["suspects"].size(); ++i)
    EXPECT_GE(j["suspects"][i - 1]["score"].get<double>(), j["suspects"][i]["score"].get<double>());
  EXPECT_FALSE(j["suspects"][0].contains("true_label"));  // the truth only where asked
}

}  // namespace
