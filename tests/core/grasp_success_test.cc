#include "core/grasp_success.h"

#include <cstring>
#include <fstream>
#include <iterator>

#include <gtest/gtest.h>

#include "core/boosted_trees.h"
#include "core/discriminator.h"
#include "core/linear_svm.h"
#include "core/random.h"
#include "tests/core/test_fixtures.h"

namespace binpick::core {
namespace {

TEST(GraspSuccessRecord, CountsEachGraspAndSmoothsTowardsTheSetsRate) {
  // grasp 0: 3 of 4; grasp 2: 0 of 2; one row of unknown grasp (−1), a success
  const std::vector<int> grasps = {0, 0, 0, 0, 2, 2, -1};
  const std::vector<int> labels = {1, 1, 1, -1, -1, -1, 1};
  const GraspSuccessRecord r = GraspSuccessRecord::Of(grasps, labels, 2.0);
  EXPECT_EQ(r.picks, (std::vector<int>{4, 0, 2}));
  EXPECT_EQ(r.successes, (std::vector<int>{3, 0, 0}));
  EXPECT_DOUBLE_EQ(r.prior_mean, 4.0 / 7.0);
  EXPECT_DOUBLE_EQ(r.Rate(0), (3 + 2.0 * 4.0 / 7.0) / (4 + 2.0));
  EXPECT_DOUBLE_EQ(r.Rate(1), 4.0 / 7.0);  // never executed: the prior
  EXPECT_DOUBLE_EQ(r.Rate(2), (0 + 2.0 * 4.0 / 7.0) / (2 + 2.0));
  EXPECT_DOUBLE_EQ(r.Rate(-1), 4.0 / 7.0);
  EXPECT_DOUBLE_EQ(r.Rate(99), 4.0 / 7.0);

  EXPECT_THROW(GraspSuccessRecord::Of(grasps, std::vector<int>{1}), std::invalid_argument);
  EXPECT_THROW(GraspSuccessRecord::Of(std::vector<int>{}, std::vector<int>{}),
               std::invalid_argument);
  EXPECT_THROW(GraspSuccessRecord::Of(std::vector<int>{0}, std::vector<int>{0}),
               std::invalid_argument);
  EXPECT_THROW(GraspSuccessRecord::Of(std::vector<int>{-2}, std::vector<int>{1}),
               std::invalid_argument);
  EXPECT_THROW(GraspSuccessRecord::Of(grasps, labels, 0.0), std::invalid_argument);
  GraspSuccessRecord bad = r;
  bad.successes[0] = 5;  // more successes than picks
  try {
    bad.Validate();
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("grasp 0 has 5 successes of 4"), std::string::npos)
        << e.what();
  }
}

TEST(GraspSuccessRecord, ARowsOutOfFoldRateIsFreeOfItsOwnLabel) {
  Rng rng(3);
  std::vector<int> grasps;
  std::vector<int> labels;
  for (int i = 0; i < 60; ++i) {
    grasps.push_back(static_cast<int>(UniformIndex(rng, 4)));
    labels.push_back(UniformIndex(rng, 2) == 0 ? 1 : -1);
  }
  const std::vector<double> rates = OutOfFoldGraspRates(grasps, labels, 5, 11);
  ASSERT_EQ(rates.size(), grasps.size());
  // flipping one row's label leaves that row's own value as it was, and changes others'
  for (int i : {0, 17, 59}) {
    std::vector<int> flipped = labels;
    flipped[static_cast<std::size_t>(i)] *= -1;
    const std::vector<double> again = OutOfFoldGraspRates(grasps, flipped, 5, 11);
    EXPECT_DOUBLE_EQ(again[static_cast<std::size_t>(i)], rates[static_cast<std::size_t>(i)]);
    EXPECT_NE(again, rates);
  }
  // the seed deals the folds; the same seed, the same values
  EXPECT_EQ(OutOfFoldGraspRates(grasps, labels, 5, 11), rates);
  EXPECT_NE(OutOfFoldGraspRates(grasps, labels, 5, 12), rates);
  EXPECT_THROW(OutOfFoldGraspRates(grasps, labels, 1, 11), std::invalid_argument);
  EXPECT_THROW(OutOfFoldGraspRates(grasps, labels, 61, 11), std::invalid_argument);
}

// Rows whose swept volume says nothing: grasp 7 always fails, every other grasp mostly succeeds.
std::vector<SweptVolumeFeatures> GraspDecides(int m, Rng& rng, std::vector<int>& labels) {
  std::vector<SweptVolumeFeatures> rows(static_cast<std::size_t>(m));
  for (SweptVolumeFeatures& f : rows) {
    f.histogram.assign(25, 0);
    f.grasp = static_cast<int>(UniformIndex(rng, 10));
    labels.push_back(f.grasp == 7 ? -1 : (UniformIndex(rng, 10) < 8 ? 1 : -1));
  }
  return rows;
}

TEST(GraspSuccessRecord, AModelWithTheRecordRanksTheGraspThatAlwaysFailsLastAndKeepsIt) {
  Rng rng(8);
  std::vector<int> labels;
  const std::vector<SweptVolumeFeatures> rows = GraspDecides(400, rng, labels);
  const GraspSuccessOptions options{5, 4, 4.0};
  const Dataset svm_data = MakeDataset(ModelKind::kLinearSvm, {}, rows, labels, {}, options);
  ASSERT_TRUE(svm_data.grasp_record);
  EXPECT_EQ(svm_data.x.cols(), 3);  // Σh, Σd, the grasp's rate
  EXPECT_EQ(svm_data.grasp_record->picks.size(), 10u);
  BoostParams bp;
  bp.rounds = 20;
  std::vector<std::unique_ptr<Discriminator>> models;
  models.push_back(TrainLinearSvm(svm_data, SvmParams{}));
  models.push_back(
      TrainBoostedTrees(MakeDataset(ModelKind::kBoostedTrees, {}, rows, labels, {}, options), bp));
  SweptVolumeFeatures bad = rows[0];
  bad.grasp = 7;
  SweptVolumeFeatures good = rows[0];
  good.grasp = 3;
  for (const auto& model : models) {
    ASSERT_TRUE(model->grasp_record()) << ModelKindName(model->kind());
    EXPECT_LT(model->Predict(bad).score, model->Predict(good).score);
    const std::vector<uint8_t> bytes = model->Serialize();
    EXPECT_EQ(bytes[8], 4);  // a model with a grasp record is version 4
    const auto loaded = DeserializeModel(bytes);
    ASSERT_TRUE(loaded->grasp_record());
    EXPECT_EQ(*loaded->grasp_record(), *model->grasp_record());
    EXPECT_FALSE(loaded->extra_features());
    EXPECT_EQ(loaded->Predict(bad).score, model->Predict(bad).score);
    EXPECT_EQ(loaded->WithThreshold(0.3)->grasp_record(), model->grasp_record());
    // evaluated on the same rows, a trained model reads its own record, not the folds'
    const Dataset evaluated = MakeDatasetFor(*model, rows, labels);
    EXPECT_DOUBLE_EQ(evaluated.x(0, evaluated.x.cols() - 1),
                     model->grasp_record()->Rate(rows[0].grasp));
  }
  // a record whose counts were tampered with (successes above picks) is refused by name
  std::vector<uint8_t> bytes = models[0]->Serialize();
  const std::size_t first_grasp = 8 + 4 + 4 + 8 + 4 + 8 + 8 + 4;  // its picks, then successes
  const int32_t many = 1000;
  std::memcpy(bytes.data() + first_grasp + 4, &many, 4);
  testing::ResealModel(bytes);
  try {
    DeserializeModel(bytes);
    ADD_FAILURE() << "no error";
  } catch (const ModelFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("grasp 0 has 1000 successes"), std::string::npos)
        << e.what();
  }
  // truncated inside the record
  bytes.resize(first_grasp + 2);
  EXPECT_THROW(DeserializeModel(bytes), ModelFormatError);
}

// Models written by binpick and kept in tests/data: their bytes stay readable as they were
// written (the seeds of the model fuzz target too).
TEST(GraspSuccessRecord, ModelFilesWrittenByBinpickReadBack) {
  auto read = [](const std::string& name) {
    std::ifstream in(std::string(BINPICK_TEST_DATA_DIR) + "/" + name, std::ios::binary);
    return std::vector<uint8_t>((std::istreambuf_iterator<char>(in)),
                                std::istreambuf_iterator<char>());
  };
  const auto with_record = DeserializeModel(read("model-svm-grasp-record.bpm"));
  EXPECT_EQ(with_record->kind(), ModelKind::kLinearSvm);
  ASSERT_TRUE(with_record->grasp_record());
  EXPECT_EQ(with_record->grasp_record()->picks.size(), 169u);  // the shafts' database
  EXPECT_EQ(with_record->grasp_record()->prior_picks, 4.0);
  EXPECT_EQ(with_record->grasp_record()->picks[135], 16);  // the flange grasp: 0 of 16
  EXPECT_EQ(with_record->grasp_record()->successes[135], 0);
  EXPECT_EQ(with_record->input_dim(), 3);
  const auto paper = DeserializeModel(read("model-svm.bpm"));
  EXPECT_FALSE(paper->grasp_record());
  EXPECT_EQ(paper->input_dim(), 2);
  SweptVolumeFeatures f;
  f.histogram.assign(25, 0);
  f.grasp = 135;
  SweptVolumeFeatures other = f;
  other.grasp = 52;
  EXPECT_LT(with_record->Predict(f).score, with_record->Predict(other).score);
  EXPECT_EQ(paper->Predict(f).score, paper->Predict(other).score);
}

}  // namespace
}  // namespace binpick::core
