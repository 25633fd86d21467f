#pragma once
// The store tests' fixtures: a new store on either back end, and analytic trials to write.
#include <optional>

#include <gtest/gtest.h>

#include "core/random.h"
#include "storage/store.h"
#include "tests/test_dir.h"
#include "tests/test_postgres.h"

namespace binpick::storage::store_testing {

enum class BackEnd { kSqlite, kPostgres };

// a new store's location on either back end: a file in a fresh folder, or a fresh database
class StoreFixture {
 protected:
  void Init(BackEnd b) {
    if (b == BackEnd::kSqlite) {
      path_ = dir_ / "s.db";
    } else {
      database_.emplace();
      path_ = database_->url();
      // without a database there is nothing to test: stop here rather than in a null store
      if (path_.empty()) GTEST_FAIL() << "no test database";
    }
  }
  std::unique_ptr<Store> Create() {
    auto s = Store::Open(path_, Store::Mode::kCreate);
    EXPECT_TRUE(s) << s.error();
    return std::move(s).value();
  }
  binpick::testing::TestDir test_dir_{"binpick_store_"};
  const std::filesystem::path& dir_ = test_dir_.path();
  std::optional<binpick::testing::TestDatabase> database_;
  std::filesystem::path path_;
};

// what only a store file has: its header, PRAGMAs and the migrations of older files
class StoreTest : public ::testing::Test, public StoreFixture {
 protected:
  void SetUp() override { Init(BackEnd::kSqlite); }
};

// the store's semantics, the same on both back ends
class AnyStoreTest : public ::testing::TestWithParam<BackEnd>, public StoreFixture {
 protected:
  void SetUp() override { Init(GetParam()); }
};
inline core::SweptVolumeFeatures SomeFeatures(int n) {
  core::SweptVolumeFeatures f;
  f.n = n;
  f.sum_h = 0.01 * n;
  f.sum_d = 0.002 * n;
  f.histogram.assign(25, 0);
  f.histogram[n % 25] = n;
  f.removed_as_target = 3;
  return f;
}

inline core::Pose SomePose(double a) {
  core::Pose X = core::Pose::Identity();
  X.linear() = Eigen::AngleAxisd(a, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  X.translation() = Eigen::Vector3d(a, -a, 2 * a);
  return X;
}

// a depth image of a plane 0.8 m below a camera looking straight down, with a box on it
inline core::DepthImage SomeDepth(int width, int height, core::Rng& rng) {
  core::DepthImage d;
  d.camera = {width,
              height,
              570.3 * width / 640.0,
              570.3 * width / 640.0,
              (width - 1) / 2.0,
              (height - 1) / 2.0};
  d.X_WC = core::Pose::Identity();
  d.X_WC.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;  // z down, y flipped
  d.X_WC.translation() = Eigen::Vector3d(0, 0, 0.8);
  d.depth.resize(static_cast<std::size_t>(width) * height);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const bool box = std::abs(u - width / 2) < width / 6 && std::abs(v - height / 2) < height / 6;
      const double z = (box ? 0.75 : 0.8) + 0.001 * core::StandardNormal(rng);
      d.depth[static_cast<std::size_t>(v) * width + u] =
          core::UniformUnit(rng) < 0.01 ? 0 : static_cast<uint16_t>(std::lround(z * 1000));
    }
  }
  return d;
}

inline TrialRecord FullTrial(core::Rng& rng) {
  TrialRecord t;
  t.source = TrialSource::kSimulated;
  t.source_detail = "sim cell";
  t.seed = 1234567890123ULL;
  t.depth = SomeDepth(64, 48, rng);
  t.segments = {{{3, 4, 5, 900, 1000}, {0.01, 0.02, 0.03}, {0.06, 0.03, 0.01}, true},
                {{7, 8}, {0.1, 0.2, 0.3}, {0.002, 0.001, 0}, false}};
  PartPoseRecord p0;
  p0.X_WO = SomePose(0.1);
  p0.error = 0.004;
  p0.X_WO_true = SomePose(0.11);
  p0.segment = 0;
  p0.inlier_fraction = 0.97;
  p0.violations = 0.02;
  p0.outside = 0.0;
  p0.rejected_by.emplace();  // accepted: no failed gate
  PartPoseRecord p1;
  p1.X_WO = SomePose(0.2);
  p1.error = 0.009;
  p1.accepted = false;
  p1.violations = 0.25;
  p1.outside = 0.004;
  p1.rejected_by = std::vector<std::string>{"error", "violations", "outside"};
  t.poses = {p0, p1};
  t.mode = TrialMode::kDiscriminator;
  t.status = TrialStatus::kExecuted;
  t.pile_seed = 77;
  t.pile_pick = 2;
  t.timings = {{"segment", 0.05}, {"pose", 0.4}, {"execute", 0.7}};
  for (int i = 0; i < 6; ++i) {
    CandidateRecord c;
    c.object = i % 2;
    c.grasp = i;
    c.grasp_W = {SomePose(0.3 + i), 0.06, 0.03 + 0.001 * i};
    c.stability = 1.0 - 0.1 * i;
    c.subset = i / 2;
    c.reachable = i != 3;
    c.fate = i == 0   ? core::CandidateFate::kChosen
             : i == 3 ? core::CandidateFate::kUnreachable
                      : core::CandidateFate::kLaterSubset;
    if (c.reachable) c.features = SomeFeatures(i + 1);
    if (i == 1) c.prediction = core::Prediction{false, -0.25};
    if (i == 2) c.fate = core::CandidateFate::kCollidesWithBox;
    if (i == 0) c.joints = {0.1, -0.2, 0.3, -0.4, 0.5, -0.6};
    t.candidates.push_back(c);
  }
  t.chosen_candidate = 0;
  t.executed_grasp = t.candidates[0].grasp_W;
  t.features = t.candidates[0].features;
  t.outcome = Outcome::kFailure;
  t.label = Label::kFailure;
  t.contacts = {{1, 1, "approach", 0.25, {}, {}, {}},
                {-1, 1, "closing", 0.6, {}, {}, {}},
                {0, 0, "lift", 0.9, {}, {}, {}}};
  return t;
}

}  // namespace binpick::storage::store_testing
