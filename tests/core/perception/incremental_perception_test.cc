// Incremental perception (PoseEstimator::EstimateSegments with a PriorPerception): on a pile
// from which one part was taken and nothing else moved, the poses it keeps are the whole
// pipeline's, and it finds every part the whole pipeline finds; a kept pose that fails its gate on
// the new frame is estimated again; a prior that does not fit the frame is refused by name.
// Simulated bracket piles, seeded.
#include <algorithm>
#include <optional>
#include <set>
#include <vector>

#include <gtest/gtest.h>

#include "core/camera.h"
#include "core/part_model.h"
#include "core/perception/pose_estimation.h"
#include "core/perception/segmentation.h"
#include "core/sim/simulated_cell.h"
#include "tests/core/perception/piles.h"

namespace binpick::core {
namespace {

using testing::BinInside;
using testing::BinSegmentation;
using testing::kBracketExtents;

bool Within(const Pose& a, const Pose& b, double metres, double degrees) {
  const PoseError e = ComparePoses(a, b, PartSymmetry{});
  return e.translation <= metres && e.rotation <= degrees * M_PI / 180;
}

// The parts (indices into `truth`) that an accepted estimate is within 5 mm and 5° of.
std::set<size_t> Found(const std::vector<std::optional<PoseEstimate>>& estimates,
                       const std::vector<Pose>& truth) {
  std::set<size_t> found;
  for (const auto& e : estimates) {
    if (!e || !e->accepted) continue;
    for (size_t q = 0; q < truth.size(); ++q) {
      if (Within(e->X_WO, truth[q], 0.005, 5)) found.insert(q);
    }
  }
  return found;
}

// One bracket pile (seed 7006), its first frame perceived by the whole pipeline, and the
// estimator (frame perception, the bin given), shared by the tests of this file.
class IncrementalPerceptionTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    sim::CellConfig config;
    config.part = MakeBuiltInPart("l_bracket");
    cell_ = std::move(sim::SimulatedCell::Create(config)).value().release();
    ASSERT_TRUE(cell_->NewPile(7006).ok());
    PoseEstimationConfig c;
    c.frame_ranking = true;
    c.container_W = BinInside();
    estimator_ = new PoseEstimator(config.part.mesh, c);
    segmentation_ = new SegmentationConfig(BinSegmentation(config.bin, kBracketExtents));
    before_ = new Perceived(Perceive(cell_->Capture().value(), nullptr));
  }
  static void TearDownTestSuite() {
    delete before_;
    delete segmentation_;
    delete estimator_;
    delete cell_;
  }

  struct Perceived {
    DepthImage frame;
    std::vector<Segment> segments;
    std::vector<std::optional<PoseEstimate>> estimates;
  };
  static Perceived Perceive(const DepthImage& frame, const PriorPerception* prior) {
    Perceived p{frame, SegmentFrame(frame, *segmentation_), {}};
    p.estimates = estimator_->EstimateSegments(frame, DepthImageToCloud(frame), p.segments, prior);
    return p;
  }
  static PriorPerception PriorOf(const Perceived& p) {
    PriorPerception prior;
    prior.frame = &p.frame;
    prior.segments = p.segments;
    prior.estimates = p.estimates;
    return prior;
  }

  static sim::SimulatedCell* cell_;
  static PoseEstimator* estimator_;
  static SegmentationConfig* segmentation_;
  static Perceived* before_;
};
sim::SimulatedCell* IncrementalPerceptionTest::cell_ = nullptr;
PoseEstimator* IncrementalPerceptionTest::estimator_ = nullptr;
SegmentationConfig* IncrementalPerceptionTest::segmentation_ = nullptr;
IncrementalPerceptionTest::Perceived* IncrementalPerceptionTest::before_ = nullptr;

TEST_F(IncrementalPerceptionTest, KeptPosesAreTheWholePipelinesWhereThePickChangedNothingElse) {
  const std::vector<Pose> truth = cell_->PartPoses();
  const std::set<size_t> found_before = Found(before_->estimates, truth);
  ASSERT_GE(found_before.size(), 5u);
  // the part taken: the first one found; the others stay where they were (not settled again)
  const size_t taken = *found_before.begin();
  std::vector<Pose> rest;
  for (size_t q = 0; q < truth.size(); ++q) {
    if (q != taken) rest.push_back(truth[q]);
  }
  ASSERT_TRUE(cell_->SetPile(rest, 7007, /*settle=*/false).ok());
  const DepthImage after = cell_->Capture().value();
  const std::vector<Pose> truth_after = cell_->PartPoses();
  cell_->SetPile(truth, 7006, false);

  const PriorPerception prior = PriorOf(*before_);
  const Perceived whole = Perceive(after, nullptr);
  const Perceived kept = Perceive(after, &prior);
  int kept_accepted = 0, estimated = 0;
  for (size_t s = 0; s < kept.estimates.size(); ++s) {
    const auto& e = kept.estimates[s];
    if (!e) continue;
    estimated += !e->kept;
    if (!e->kept || !e->accepted) continue;
    ++kept_accepted;
    // the taken part's pose is never kept
    EXPECT_FALSE(Within(e->X_WO, truth[taken], 0.005, 5)) << "segment " << s;
    // a kept pose is the whole pipeline's estimate of the same part, to a fraction of the
    // 5 mm and 5° that count as right (the two differ by the new frame's noise only)
    bool matched = false;
    for (const auto& w : whole.estimates) {
      matched |= w && w->accepted && Within(e->X_WO, w->X_WO, 0.001, 1);
    }
    EXPECT_TRUE(matched) << "segment " << s;
  }
  EXPECT_GE(kept_accepted, 3);
  EXPECT_GE(estimated, 1);  // the region the taken part left is estimated
  // it finds every part the whole pipeline finds
  const std::set<size_t> found_whole = Found(whole.estimates, truth_after);
  const std::set<size_t> found_kept = Found(kept.estimates, truth_after);
  EXPECT_TRUE(
      std::includes(found_kept.begin(), found_kept.end(), found_whole.begin(), found_whole.end()))
      << found_kept.size() << " found, " << found_whole.size() << " by the whole pipeline";
}

TEST_F(IncrementalPerceptionTest, AKeptPoseThatFailsItsGateIsEstimatedAgain) {
  // the earlier perception with one accepted pose moved 2 cm: on an unchanged pile, that one
  // fails its gates on the new frame and is estimated again; the others are kept
  Perceived corrupted = *before_;
  std::optional<size_t> moved;
  for (size_t s = 0; s < corrupted.estimates.size() && !moved; ++s) {
    if (corrupted.estimates[s] && corrupted.estimates[s]->accepted) moved = s;
  }
  ASSERT_TRUE(moved);
  const Pose original = corrupted.estimates[*moved]->X_WO;
  corrupted.estimates[*moved]->X_WO.translation() += Eigen::Vector3d(0.02, 0, 0);
  const PriorPerception prior = PriorOf(corrupted);
  const Perceived again = Perceive(cell_->Capture().value(), &prior);
  ASSERT_EQ(again.segments.size(), before_->segments.size());
  int kept = 0;
  for (size_t s = 0; s < again.estimates.size(); ++s) {
    const auto& e = again.estimates[s];
    if (!e) continue;
    kept += e->kept;
    if (before_->estimates[s] && before_->estimates[s]->accepted && s != *moved) {
      // kept, or tracked where grazing returns flickered on its rim: the same pose, to within
      // the frame's noise and a polish
      EXPECT_TRUE(e->accepted && Within(e->X_WO, before_->estimates[s]->X_WO, 0.003, 3))
          << "segment " << s;
    }
  }
  const auto& re = again.estimates[*moved];
  ASSERT_TRUE(re);
  EXPECT_FALSE(re->kept);
  EXPECT_TRUE(re->accepted);
  EXPECT_TRUE(Within(re->X_WO, original, 0.002, 2));
  EXPECT_GE(kept, 4);
}

TEST_F(IncrementalPerceptionTest, APriorThatDoesNotFitTheFrameIsRefusedByName) {
  const DepthImage& frame = before_->frame;
  const std::vector<Eigen::Vector3f> cloud = DepthImageToCloud(frame);
  PriorPerception prior = PriorOf(*before_);
  prior.estimates = std::span(before_->estimates).first(before_->estimates.size() - 1);
  EXPECT_THROW(
      try {
        estimator_->EstimateSegments(frame, cloud, before_->segments, &prior);
      } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("estimates for"), std::string::npos) << e.what();
        throw;
      },
      std::invalid_argument);
  DepthImage moved = frame;
  moved.X_WC.translation().z() += 0.01;
  prior = PriorOf(*before_);
  prior.frame = &moved;
  EXPECT_THROW(
      try {
        estimator_->EstimateSegments(frame, cloud, before_->segments, &prior);
      } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("camera"), std::string::npos) << e.what();
        throw;
      },
      std::invalid_argument);
  prior = PriorOf(*before_);
  prior.max_changed = 1.5;
  EXPECT_THROW(estimator_->EstimateSegments(frame, cloud, before_->segments, &prior),
               std::invalid_argument);
}

}  // namespace
}  // namespace binpick::core
