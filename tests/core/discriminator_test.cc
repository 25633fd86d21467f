#include "core/discriminator.h"

#include <algorithm>
#include <cstring>

#include <gtest/gtest.h>
#include <zlib.h>

#include "core/linear_svm.h"
#include "core/random.h"
#include "core/random_forest.h"
#include "tests/core/test_fixtures.h"

namespace binpick::core {
namespace {

std::vector<SweptVolumeFeatures> RandomFeatures(int m, Rng& rng, std::vector<int>& labels) {
  std::vector<SweptVolumeFeatures> rows;
  for (int i = 0; i < m; ++i) {
    SweptVolumeFeatures f;
    f.histogram.resize(25);
    for (int& c : f.histogram) c = static_cast<int>(UniformIndex(rng, 10));
    f.n = 0;
    for (int c : f.histogram) f.n += c;
    f.sum_h = 0.01 * f.n * UniformUnit(rng);
    f.sum_d = 0.005 * f.n * UniformUnit(rng);
    labels.push_back(f.histogram[0] + f.histogram[6] < 9 ? 1 : -1);
    rows.push_back(f);
  }
  return rows;
}

class ModelFormatTest : public ::testing::Test {
 protected:
  void SetUp() override {
    Rng rng(3);
    features_ = RandomFeatures(120, rng, labels_);
    ForestParams p;
    p.num_trees = 15;
    forest_ = TrainRandomForest(MakeDataset(ModelKind::kRandomForest, {}, features_, labels_), p);
    svm_ = TrainLinearSvm(MakeDataset(ModelKind::kLinearSvm, {}, features_, labels_), SvmParams{});
  }
  std::string ErrorOf(const std::vector<uint8_t>& bytes) {
    try {
      DeserializeModel(bytes);
    } catch (const ModelFormatError& e) {
      return e.what();
    }
    return "no error";
  }
  std::vector<SweptVolumeFeatures> features_;
  std::vector<int> labels_;
  std::unique_ptr<RandomForest> forest_;
  std::unique_ptr<LinearSvm> svm_;
};

TEST_F(ModelFormatTest, RoundTripGivesIdenticalPredictions) {
  for (const Discriminator* model : {static_cast<const Discriminator*>(forest_.get()),
                                     static_cast<const Discriminator*>(svm_.get())}) {
    const std::vector<uint8_t> bytes = model->Serialize();
    const auto loaded = DeserializeModel(bytes);
    ASSERT_EQ(loaded->kind(), model->kind());
    EXPECT_EQ(loaded->Serialize(), bytes);
    for (const SweptVolumeFeatures& f : features_) {
      const Prediction a = model->Predict(f);
      const Prediction b = loaded->Predict(f);
      EXPECT_EQ(a.success, b.success);
      EXPECT_EQ(a.score, b.score);
    }
  }
}

TEST_F(ModelFormatTest, TruncatedModelIsAClearError) {
  std::vector<uint8_t> bytes = forest_->Serialize();
  for (std::size_t keep :
       {std::size_t{0}, std::size_t{5}, std::size_t{20}, bytes.size() / 2, bytes.size() - 1}) {
    std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(keep));
    const std::string e = ErrorOf(cut);
    EXPECT_NE(e, "no error") << keep;
    EXPECT_TRUE(e.find("truncated") != std::string::npos || e.find("magic") != std::string::npos)
        << e;
  }
}

TEST_F(ModelFormatTest, CorruptedByteIsDetected) {
  std::vector<uint8_t> bytes = svm_->Serialize();
  bytes[bytes.size() / 2] ^= 0x10;
  EXPECT_NE(ErrorOf(bytes).find("checksum"), std::string::npos);
}

TEST_F(ModelFormatTest, OtherVersionIsRefusedByName) {
  std::vector<uint8_t> bytes = svm_->Serialize();
  bytes[8] = 5;  // the version field follows the 8-byte magic
  EXPECT_NE(ErrorOf(bytes).find("version 5 is not supported"), std::string::npos);
}

// The decision threshold travels with the model: a model at another threshold predicts success
// exactly where its score reaches it, and keeps it through its bytes.
TEST_F(ModelFormatTest, ThresholdDecidesAndRoundTrips) {
  EXPECT_EQ(svm_->threshold(), 0.0);
  EXPECT_EQ(forest_->threshold(), 0.5);
  for (const Discriminator* model : {static_cast<const Discriminator*>(forest_.get()),
                                     static_cast<const Discriminator*>(svm_.get())}) {
    std::vector<double> scores;
    for (const SweptVolumeFeatures& f : features_) scores.push_back(model->Predict(f).score);
    std::sort(scores.begin(), scores.end());
    const double t = scores[scores.size() / 2];  // the median score: some above, some below
    const std::unique_ptr<Discriminator> strict = model->WithThreshold(t);
    EXPECT_EQ(strict->threshold(), t);
    EXPECT_EQ(model->threshold(), DefaultThreshold(model->kind()));  // the original unchanged
    const auto loaded = DeserializeModel(strict->Serialize());
    EXPECT_EQ(loaded->threshold(), t);
    int above = 0;
    for (const SweptVolumeFeatures& f : features_) {
      const Prediction p = loaded->Predict(f);
      EXPECT_EQ(p.score, model->Predict(f).score);  // the score does not depend on it
      EXPECT_EQ(p.success, p.score >= t);
      above += p.success;
    }
    EXPECT_GE(above, 1);
    EXPECT_LT(above, static_cast<int>(features_.size()));
  }
  EXPECT_THROW(svm_->WithThreshold(std::nan("")), std::invalid_argument);
}

// Version 1 (no threshold field) still reads, with each kind's default threshold.
TEST_F(ModelFormatTest, VersionOneReadsWithTheDefaultThreshold) {
  const std::unique_ptr<Discriminator> svm = svm_->WithThreshold(1.5);
  for (const Discriminator* model : {static_cast<const Discriminator*>(forest_.get()),
                                     static_cast<const Discriminator*>(svm.get())}) {
    std::vector<uint8_t> v2 = model->Serialize();
    // v1: magic, version 1, kind, length, payload, CRC: drop v2's 8 threshold bytes at 16
    std::vector<uint8_t> v1(v2.begin(), v2.begin() + 16);
    v1.insert(v1.end(), v2.begin() + 24, v2.end() - 4);
    v1[8] = 1;
    const uint32_t crc =
        static_cast<uint32_t>(crc32(crc32(0L, Z_NULL, 0), v1.data(), static_cast<uInt>(v1.size())));
    v1.resize(v1.size() + 4);
    std::memcpy(v1.data() + v1.size() - 4, &crc, 4);
    const auto loaded = DeserializeModel(v1);
    EXPECT_EQ(loaded->kind(), model->kind());
    EXPECT_EQ(loaded->threshold(), DefaultThreshold(model->kind()));
    EXPECT_EQ(loaded->Predict(features_[3]).score, model->Predict(features_[3]).score);
  }
}

TEST_F(ModelFormatTest, NotAModelIsRefused) {
  const std::string text = "hello, I am not a model";
  EXPECT_NE(ErrorOf(std::vector<uint8_t>(text.begin(), text.end())).find("magic"),
            std::string::npos);
}

TEST_F(ModelFormatTest, ModelRefusesAnotherHistogramLayout) {
  SweptVolumeFeatures f;
  f.histogram.assign(16, 0);
  EXPECT_THROW(forest_->Predict(f), std::invalid_argument);
}

TEST(ModelKind, NamesRoundTrip) {
  EXPECT_EQ(ParseModelKind(ModelKindName(ModelKind::kLinearSvm)), ModelKind::kLinearSvm);
  EXPECT_EQ(ParseModelKind(ModelKindName(ModelKind::kRandomForest)), ModelKind::kRandomForest);
  EXPECT_FALSE(ParseModelKind("svn"));
}

TEST(MakeDataset, BuildsTheKindsFeatureVectors) {
  SweptVolumeFeatures f;
  f.sum_h = 0.5;
  f.sum_d = 0.25;
  f.histogram.assign(25, 0);
  f.histogram[7] = 3;
  const std::vector<SweptVolumeFeatures> rows = {f};
  const std::vector<int> labels = {-1};
  const Dataset svm = MakeDataset(ModelKind::kLinearSvm, {}, rows, labels);
  EXPECT_EQ(svm.x.cols(), 2);
  EXPECT_EQ(svm.x(0, 0), 0.5);
  EXPECT_EQ(svm.x(0, 1), 0.25);
  const Dataset rf = MakeDataset(ModelKind::kRandomForest, {}, rows, labels);
  EXPECT_EQ(rf.x.cols(), 25);
  EXPECT_EQ(rf.x(0, 7), 3);
  EXPECT_THROW(MakeDataset(ModelKind::kRandomForest, {}, rows, std::vector<int>{}),
               std::invalid_argument);
  EXPECT_THROW(MakeDataset(ModelKind::kRandomForest, {4, 4, 0.01, 0.01}, rows, labels),
               std::invalid_argument);
}

// Rows whose label only the palm's count tells: the paper's features are drawn from one law for
// both classes, and a pick fails exactly when the palm's sweep holds 10 points or more.
std::vector<SweptVolumeFeatures> PalmDecides(int m, Rng& rng, std::vector<int>& labels) {
  std::vector<SweptVolumeFeatures> rows = RandomFeatures(m, rng, labels);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const int palm = UniformIndex(rng, 2) == 0 ? 0 : 10 + static_cast<int>(UniformIndex(rng, 30));
    rows[i].extra = {palm};
    labels[i] = palm == 0 ? 1 : -1;
  }
  return rows;
}

TEST(ExtraFeatureModels, LearnWhatOnlyTheExtraSetTellsAndKeepItThroughTheirBytes) {
  Rng rng(5);
  std::vector<int> labels;
  const std::vector<SweptVolumeFeatures> rows = PalmDecides(200, rng, labels);
  std::vector<SweptVolumeFeatures> paper_rows = rows;
  for (SweptVolumeFeatures& f : paper_rows) f.extra.clear();
  ForestParams fp;
  fp.num_trees = 10;
  const std::vector<std::unique_ptr<Discriminator>> models = [&] {
    std::vector<std::unique_ptr<Discriminator>> out;
    out.push_back(TrainLinearSvm(
        MakeDataset(ModelKind::kLinearSvm, {}, rows, labels, ExtraFeatures::kPalm), SvmParams{}));
    out.push_back(TrainRandomForest(
        MakeDataset(ModelKind::kRandomForest, {}, rows, labels, ExtraFeatures::kPalm), fp));
    return out;
  }();
  const auto paper_svm =
      TrainLinearSvm(MakeDataset(ModelKind::kLinearSvm, {}, paper_rows, labels), SvmParams{});
  auto correct = [&](const Discriminator& m, const std::vector<SweptVolumeFeatures>& r) {
    int n = 0;
    for (std::size_t i = 0; i < r.size(); ++i) n += m.Predict(r[i]).success == (labels[i] > 0);
    return n;
  };
  EXPECT_LT(correct(*paper_svm, paper_rows), 140);  // near chance without the palm
  EXPECT_EQ(DeserializeModel(paper_svm->Serialize())->Serialize()[8], 2);  // paper: version 2
  for (const auto& model : models) {
    EXPECT_EQ(model->extra_features(), ExtraFeatures::kPalm);
    EXPECT_EQ(correct(*model, rows), 200) << ModelKindName(model->kind());
    const std::vector<uint8_t> bytes = model->Serialize();
    EXPECT_EQ(bytes[8], 3);  // a model on an extra set is version 3
    const auto loaded = DeserializeModel(bytes);
    EXPECT_EQ(loaded->extra_features(), ExtraFeatures::kPalm);
    EXPECT_EQ(loaded->WithThreshold(0.25)->extra_features(), ExtraFeatures::kPalm);
    for (const SweptVolumeFeatures& f : rows)
      EXPECT_EQ(loaded->Predict(f).score, model->Predict(f).score);
    // the paper's features alone are not what it reads: refused by name
    try {
      model->Predict(paper_rows[0]);
      ADD_FAILURE() << "no error";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("palm"), std::string::npos) << e.what();
    }
    EXPECT_THROW(paper_svm->Predict(rows[0]), std::invalid_argument);  // and the other way round
  }
  // the set's field names a set that replaces the histogram (fitted-bins, 0): refused
  std::vector<uint8_t> bytes = models[0]->Serialize();
  std::memset(bytes.data() + 24, 0, 4);
  testing::ResealModel(bytes);
  try {
    DeserializeModel(bytes);
    ADD_FAILURE() << "no error";
  } catch (const ModelFormatError& e) {
    EXPECT_NE(std::string(e.what()).find("extra feature set 0"), std::string::npos) << e.what();
  }
}

TEST(ExtraFeatureModels, DatasetsRefuseRowsWithoutTheSetsCounts) {
  SweptVolumeFeatures f;
  f.histogram.assign(25, 0);
  const std::vector<int> labels = {1};
  EXPECT_THROW(MakeDataset(ModelKind::kLinearSvm, {}, std::vector{f}, labels, ExtraFeatures::kPalm),
               std::invalid_argument);
  f.extra = {1, 2};
  const Dataset d =
      MakeDataset(ModelKind::kRandomForest, {}, std::vector{f}, labels, ExtraFeatures::kBelowTips);
  EXPECT_EQ(d.x.cols(), 27);
  EXPECT_EQ(d.x(0, 26), 2);
  EXPECT_EQ(d.Subset(std::vector{0}).extra, ExtraFeatures::kBelowTips);
  EXPECT_THROW(MakeDataset(ModelKind::kLinearSvm, {}, std::vector{f}, labels),
               std::invalid_argument);
  EXPECT_THROW(
      MakeDataset(ModelKind::kLinearSvm, {}, std::vector{f}, labels, ExtraFeatures::kPerFinger),
      std::invalid_argument);  // replaces the histogram: no model reads it
}

}  // namespace
}  // namespace binpick::core
