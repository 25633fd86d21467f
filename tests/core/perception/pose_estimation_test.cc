// Pose estimation (CVFH/CRH + ICP): a part rendered alone at known poses must be found within
// 2 mm and 2°, a wrong shape must fail the error gate, and symmetric parts compare modulo their
// axis. The scenes are rendered by the sensor model with a fixed seed.
#include "core/perception/pose_estimation.h"

#include <functional>
#include <optional>
#include <utility>

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <Eigen/Geometry>

#include "core/camera.h"
#include "core/depth_sensor.h"
#include "core/part_model.h"
#include "core/perception/segmentation.h"
#include "core/sim/simulated_cell.h"
#include "tests/core/perception/piles.h"

namespace binpick::core {
namespace {

// a camera 0.6 m above the origin looking straight down (x right, y down in the image)
Pose DownCamera() {
  Pose X_WC = Pose::Identity();
  X_WC.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  X_WC.translation() = Eigen::Vector3d(0, 0, 0.6);
  return X_WC;
}

Pose PoseOf(double roll, double pitch, double yaw, const Eigen::Vector3d& p) {
  Pose X = Pose::Identity();
  X.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  X.translation() = p;
  return X;
}

DepthImage Render(const TriangleMesh& mesh, const Pose& X_WO, uint64_t seed) {
  DepthSensorModel sensor;
  const PlacedMesh placed{&mesh, X_WO, 0};
  Rng rng(seed);
  return RenderDepth(sensor, DownCamera(), {&placed, 1}, &rng).image;
}

// ctest runs each test in a process of its own: each estimator (1.5 s of CPU) is built when a
// test first asks for it, and kept for the others of the process
class PoseEstimationTest : public ::testing::Test {
 protected:
  static void TearDownTestSuite() {
    delete estimator_;
    delete frame_estimator_;
    delete bracket_;
    estimator_ = frame_estimator_ = nullptr;
    bracket_ = nullptr;
  }
  static const PartModel& Bracket() {
    if (!bracket_) bracket_ = new PartModel(MakeBuiltInPart("l_bracket"));
    return *bracket_;
  }
  /// cloud perception (the default)
  static const PoseEstimator& Cloud() {
    if (!estimator_) estimator_ = new PoseEstimator(Bracket().mesh, PoseEstimationConfig{});
    return *estimator_;
  }
  /// frame ranking
  static const PoseEstimator& Frame() {
    if (!frame_estimator_) {
      PoseEstimationConfig by_frame;
      by_frame.frame_ranking = true;
      frame_estimator_ = new PoseEstimator(Cloud(), by_frame);  // the views copied
    }
    return *frame_estimator_;
  }
  static PartModel* bracket_;
  static PoseEstimator* estimator_;
  static PoseEstimator* frame_estimator_;
};
PartModel* PoseEstimationTest::bracket_ = nullptr;
PoseEstimator* PoseEstimationTest::estimator_ = nullptr;
PoseEstimator* PoseEstimationTest::frame_estimator_ = nullptr;

// Poses of a bracket alone above the floor: flat, on its side, tilted.
std::vector<Pose> IsolatedTruths() {
  return {
      PoseOf(0, 0, 0.3, {0.01, -0.02, 0.02}),
      PoseOf(M_PI / 2, 0, 1.0, {-0.03, 0.01, 0.03}),
      PoseOf(0.4, 0.3, -2.0, {0.0, 0.03, 0.025}),
      PoseOf(M_PI / 2 + 0.3, 0.2, 2.5, {0.02, 0.0, 0.03}),
      PoseOf(-M_PI / 2, 0.5, 0.0, {0.0, 0.0, 0.03}),
      PoseOf(0.3, -0.4, 0.7, {0.01, 0.01, 0.02}),
  };
}

// The estimate of the bracket rendered alone at `truth` (noise from `seed`), and whether it is
// within 2 mm and 3° of it. (The yaw of a bracket lying flat is fixed only by the outlines of
// its horizontal faces: 2.6°.)
std::pair<std::optional<PoseEstimate>, bool> EstimateAlone(const PoseEstimator& estimator,
                                                           const TriangleMesh& mesh,
                                                           const Pose& truth, uint64_t seed) {
  const DepthImage frame = Render(mesh, truth, seed);
  const auto points = DepthImageToCloud(frame);
  EXPECT_GT(points.size(), 500u);
  auto estimate = estimator.Estimate(points, frame.X_WC, &frame);
  if (!estimate) return {std::nullopt, false};
  const PoseError e = ComparePoses(estimate->X_WO, truth, PartSymmetry{});
  const bool within = e.translation < 0.002 && e.rotation < 3 * M_PI / 180;
  return {std::move(estimate), within};
}

TEST_F(PoseEstimationTest, FindsAnIsolatedBracketOrSaysItIsAmbiguous) {
  EXPECT_EQ(Cloud().num_views(), 162);
  const std::vector<Pose> truths = IsolatedTruths();
  int k = 0, right = 0;
  for (const Pose& truth : truths) {
    const auto [estimate, within] = EstimateAlone(Cloud(), Bracket().mesh, truth, 100 + k++);
    ASSERT_TRUE(estimate) << k;
    // the gate's promise: an accepted pose is right; a wrong one is flagged
    if (estimate->accepted) {
      EXPECT_TRUE(within) << "pose " << k;
      EXPECT_LT(estimate->error, 0.0015) << k;  // about the sensor's noise and quantisation
      EXPECT_GT(estimate->inlier_fraction, 0.95) << k;
      EXPECT_LT(estimate->violations, 0.05) << k;
    } else {
      EXPECT_TRUE(estimate->ambiguous || estimate->violations > 0.15) << k;
    }
    right += estimate->accepted && within;
  }
  EXPECT_GE(right, 4);
  // the truth itself scores as well as the noise allows
  const DepthImage frame = Render(Bracket().mesh, truths[2], 5);
  const auto points = DepthImageToCloud(frame);
  const PoseEstimate at_truth = Cloud().Evaluate(points, truths[2], &frame);
  EXPECT_LT(at_truth.error, 0.0012);
  EXPECT_LT(at_truth.violations, 0.02);
  // and a pose 2 cm off does not
  Pose off = truths[2];
  off.translation().x() += 0.02;
  EXPECT_FALSE(Cloud().Evaluate(points, off, &frame).accepted);
}

TEST_F(PoseEstimationTest, AnEstimatorWithItsViewsCopiedGivesWhatABuiltOneGives) {
  PoseEstimationConfig by_frame;
  by_frame.frame_ranking = true;
  const PoseEstimator built(Bracket().mesh, by_frame);
  const PoseEstimator copied(Cloud(), by_frame);
  EXPECT_EQ(copied.num_views(), built.num_views());
  EXPECT_TRUE(copied.config().frame_ranking);
  int k = 0;
  for (const Pose& truth : IsolatedTruths()) {
    const DepthImage frame = Render(Bracket().mesh, truth, 300 + k++);
    const auto points = DepthImageToCloud(frame);
    const auto a = built.Estimate(points, frame.X_WC, &frame);
    const auto b = copied.Estimate(points, frame.X_WC, &frame);
    ASSERT_EQ(a.has_value(), b.has_value()) << k;
    if (!a) continue;
    EXPECT_TRUE(a->X_WO.isApprox(b->X_WO, 0)) << k;  // bit for bit
    EXPECT_EQ(a->error, b->error) << k;
    EXPECT_EQ(a->accepted, b->accepted) << k;
  }
  // the settings the views are made of cannot change: each is named
  PoseEstimationConfig other = by_frame;
  other.voxel = 0.003;
  try {
    const PoseEstimator bad(Cloud(), other);
    ADD_FAILURE() << "a different voxel was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("config.voxel"), std::string::npos) << e.what();
  }
  other = by_frame;
  other.symmetry.axis_O = Eigen::Vector3d::UnitZ();
  EXPECT_THROW(PoseEstimator(Cloud(), other), std::invalid_argument);
  other = by_frame;
  other.max_error = -1;  // and an invalid config is refused as the constructor refuses it
  EXPECT_THROW(PoseEstimator(Cloud(), other), std::invalid_argument);
}

TEST_F(PoseEstimationTest, AnEstimatorReadFromSavedViewsGivesWhatABuiltOneGives) {
  const std::vector<uint8_t> saved = Cloud().SaveViews();
  PoseEstimationConfig by_frame;
  by_frame.frame_ranking = true;
  const PoseEstimator read_cloud(Bracket().mesh, PoseEstimationConfig{}, saved);
  const PoseEstimator read_frame(Bracket().mesh, by_frame, saved);  // other estimation settings
  EXPECT_EQ(read_cloud.num_views(), Cloud().num_views());
  EXPECT_EQ(read_cloud.SaveViews(), saved);  // every byte read back
  int k = 0;
  for (const Pose& truth : IsolatedTruths()) {
    const DepthImage frame = Render(Bracket().mesh, truth, 400 + k++);
    const auto points = DepthImageToCloud(frame);
    for (const auto& [built, read] : {std::pair{&Cloud(), &read_cloud}, {&Frame(), &read_frame}}) {
      const auto a = built->Estimate(points, frame.X_WC, &frame);
      const auto b = read->Estimate(points, frame.X_WC, &frame);
      ASSERT_EQ(a.has_value(), b.has_value()) << k;
      if (!a) continue;
      EXPECT_TRUE(a->X_WO.isApprox(b->X_WO, 0)) << k;  // bit for bit
      EXPECT_EQ(a->error, b->error) << k;
      EXPECT_EQ(a->inlier_fraction, b->inlier_fraction) << k;
      EXPECT_EQ(a->accepted, b->accepted) << k;
    }
  }
  // what is not this part's database, whole and unchanged, is refused, saying why
  const auto refused = [&](std::span<const uint8_t> bytes, const TriangleMesh& mesh,
                           const PoseEstimationConfig& config) -> std::string {
    try {
      const PoseEstimator bad(mesh, config, bytes);
      return "";
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
  };
  const std::span<const uint8_t> all(saved);
  for (const size_t n : {size_t{0}, size_t{7}, size_t{30}, saved.size() / 2, saved.size() - 1}) {
    EXPECT_NE(refused(all.first(n), Bracket().mesh, {}), "") << n << " bytes";
  }
  EXPECT_NE(refused(all.first(10), Bracket().mesh, {}).find("truncated"), std::string::npos);
  std::vector<uint8_t> flipped = saved;
  flipped[flipped.size() / 3] ^= 0x10;
  EXPECT_NE(refused(flipped, Bracket().mesh, {}).find("checksum"), std::string::npos);
  std::vector<uint8_t> renamed = saved;
  renamed[0] = 'X';
  EXPECT_NE(refused(renamed, Bracket().mesh, {}).find("magic"), std::string::npos);
  std::vector<uint8_t> later = saved;
  later[8] = 9;  // the format number
  EXPECT_NE(refused(later, Bracket().mesh, {}).find("format 9"), std::string::npos);
  const PartModel shaft = MakeBuiltInPart("flanged_shaft");
  EXPECT_NE(refused(saved, shaft.mesh, {}).find("another mesh"), std::string::npos);
  PoseEstimationConfig other;
  other.cvfh_angle = 0.2;
  EXPECT_NE(refused(saved, Bracket().mesh, other).find("config.cvfh_angle"), std::string::npos);
  other = {};
  other.max_error = -1;  // an invalid config, as the building constructor refuses it
  EXPECT_NE(refused(saved, Bracket().mesh, other).find("max_error"), std::string::npos);
}

TEST_F(PoseEstimationTest, FrameRankingFindsAnIsolatedBracket) {
  const std::vector<Pose> truths = IsolatedTruths();
  int k = 0, right = 0;
  for (const Pose& truth : truths) {
    const auto [estimate, within] = EstimateAlone(Frame(), Bracket().mesh, truth, 100 + k++);
    ASSERT_TRUE(estimate) << k;
    if (estimate->accepted) {
      EXPECT_TRUE(within) << "pose " << k;
      // polished against the frame's pixels: well inside the 2 mm and 3° (measured: at most
      // 0.45 mm and 1.7°, the flat bracket, since the segment's planes are laid on; without
      // them at most 0.21 mm and 0.69°, and that bracket 0.16 mm and 0.58°)
      const PoseError e = ComparePoses(estimate->X_WO, truth, PartSymmetry{});
      EXPECT_LT(e.translation, 0.0005) << k;
      EXPECT_LT(e.rotation, 2 * M_PI / 180) << k;
      // of the model's pixels at the pose (the sensor drops returns at steep faces)
      EXPECT_GT(estimate->explained, 0.7) << k;
      EXPECT_GT(estimate->explained_pixels, 500) << k;
    }
    right += estimate->accepted && within;
  }
  EXPECT_EQ(right, 6);
}

using testing::BinInside;
using testing::BinSegmentation;
using testing::kBracketExtents;
using testing::TruthOfEachPoint;

TEST_F(PoseEstimationTest, APoseThroughTheFloorOrAWallIsImpossible) {
  PoseEstimationConfig config;
  config.container_W = BinInside();
  const PoseEstimator in_bin(Bracket().mesh, config);
  // lying flat on the floor: its base's underside at z = 0 (the bounding box is 40 mm high)
  const Pose on_floor = PoseOf(0, 0, 0.3, {0.01, -0.02, 0.02});
  // the same 10 mm lower, seen as such (the rendering has no floor): it fits the points as
  // well, and only the container says it cannot be there
  Pose sunk = on_floor;
  sunk.translation().z() -= 0.010;
  // over the +x wall's top, 30 mm above it: a part may overhang the rim
  const Pose over_rim = PoseOf(0, 0, 0, {0.085, 0, 0.08 + 0.02 + 0.03});
  // against the +x wall, 5 mm through it (the base is 60 mm long along x)
  const Pose through_wall = PoseOf(0, 0, 0, {0.085 - 0.030 + 0.005, 0, 0.02});
  struct Case {
    Pose X_WO;
    double outside;  // expected [m]
  };
  for (const Case& c :
       {Case{on_floor, 0}, Case{sunk, 0.010}, Case{over_rim, 0}, Case{through_wall, 0.005}}) {
    const DepthImage frame = Render(Bracket().mesh, c.X_WO, 11);
    const auto points = DepthImageToCloud(frame);
    const PoseEstimate e = in_bin.Evaluate(points, c.X_WO, &frame);
    EXPECT_NEAR(e.outside, c.outside, 1e-9) << c.X_WO.translation().transpose();
    EXPECT_LT(e.error, 0.0012);  // the points fit either way
    EXPECT_EQ(e.accepted, c.outside == 0) << c.X_WO.translation().transpose();
    // without a container nothing is outside
    EXPECT_EQ(Cloud().Evaluate(points, c.X_WO, &frame).outside, 0);
  }
  // the estimate of the sunk part is not accepted: every pose that fits it is through the floor
  const DepthImage frame = Render(Bracket().mesh, sunk, 12);
  const auto estimate = in_bin.Estimate(DepthImageToCloud(frame), frame.X_WC, &frame);
  ASSERT_TRUE(estimate);
  EXPECT_GT(estimate->outside, config.container_margin);
  EXPECT_FALSE(estimate->accepted);
}

TEST_F(PoseEstimationTest, AWrongShapeIsNotAccepted) {
  // a 60 mm cube is no L-bracket: no pose of the bracket explains what the camera saw
  const TriangleMesh cube = MakeBoxMesh({0.06, 0.06, 0.06});
  const DepthImage frame = Render(cube, PoseOf(0, 0, 0.2, {0, 0, 0.03}), 7);
  for (const PoseEstimator* estimator : {&Cloud(), &Frame()}) {
    const auto estimate = estimator->Estimate(DepthImageToCloud(frame), frame.X_WC, &frame);
    ASSERT_TRUE(estimate);
    EXPECT_FALSE(estimate->accepted);
  }
}

TEST_F(PoseEstimationTest, TooFewPointsGiveNoEstimate) {
  const std::vector<Eigen::Vector3f> few = {{0, 0, 0}, {0.001f, 0, 0}, {0, 0.001f, 0}};
  EXPECT_FALSE(Cloud().Estimate(few, DownCamera()));
}

TEST_F(PoseEstimationTest, SegmentsAreEstimatedInParallelLikeOneByOne) {
  const Pose a = PoseOf(0.4, 0.3, -2.0, {-0.07, 0, 0.02}),
             b = PoseOf(0.3, -0.4, 0.7, {0.07, 0.01, 0.02});
  DepthSensorModel sensor;
  const PlacedMesh placed[2] = {{&Bracket().mesh, a, 0}, {&Bracket().mesh, b, 1}};
  Rng rng(3);
  const DepthFrame frame = RenderDepth(sensor, DownCamera(), placed, &rng);
  const auto cloud = DepthImageToCloud(frame.image);
  SegmentationConfig seg;
  seg.box_inside = {{-0.2, -0.2, -0.05}, {0.2, 0.2, 0.3}};
  seg.box_margin = 0;
  seg.part_extents = kBracketExtents;
  const auto segments = SegmentCloud(cloud, seg);
  ASSERT_GE(segments.size(), 2u);
  const auto estimates = Cloud().EstimateSegments(frame.image, cloud, segments);
  ASSERT_EQ(estimates.size(), segments.size());
  int estimated = 0, part_sized = 0;
  for (size_t s = 0; s < segments.size(); ++s) {
    part_sized += segments[s].part_sized;
    if (!segments[s].part_sized) {
      EXPECT_FALSE(estimates[s]);
      continue;
    }
    std::vector<Eigen::Vector3f> points;
    for (const int i : segments[s].indices) points.push_back(cloud[static_cast<size_t>(i)]);
    const auto alone = Cloud().Estimate(points, frame.image.X_WC, &frame.image);
    const auto again = Cloud().Estimate(points, frame.image.X_WC, &frame.image);
    ASSERT_EQ(alone.has_value(), again.has_value());
    if (alone) {
      EXPECT_EQ(alone->error, again->error) << "the same input twice";
    }
    ASSERT_EQ(estimates[s].has_value(), alone.has_value());
    if (!alone) continue;
    ++estimated;
    EXPECT_TRUE(estimates[s]->X_WO.isApprox(alone->X_WO, 1e-12)) << s;
    EXPECT_EQ(estimates[s]->error, alone->error);
    EXPECT_EQ(estimates[s]->accepted, alone->accepted);
  }
  EXPECT_GE(estimated, 1);
  EXPECT_EQ(estimated, part_sized);  // every part-sized segment of two whole parts has one
}

TEST_F(PoseEstimationTest, APartCutInTwoSegmentsIsEstimatedOnceFromBoth) {
  // a bracket lying on its base, the upright up: seen from above, its base and the top of its
  // upright are 32 mm apart in depth, two segments of the frame. The estimate joins them, and
  // the part is not estimated a second time from the smaller one
  Pose truth = PoseOf(0, 0, 0.4, {0.0, 0.0, 0.020});
  const TriangleMesh floor = MakeBoxMesh({0.3, 0.3, 0.01});
  const PlacedMesh scene[2] = {{&floor, PoseOf(0, 0, 0, {0, 0, -0.005}), -1},
                               {&Bracket().mesh, truth, 0}};
  DepthSensorModel sensor;
  Rng rng(21);
  const DepthFrame frame = RenderDepth(sensor, DownCamera(), scene, &rng);
  const auto cloud = DepthImageToCloud(frame.image);
  SegmentationConfig seg;
  seg.box_inside = {{-0.14, -0.14, 0.0}, {0.14, 0.14, 1}};
  seg.part_extents = kBracketExtents;
  const auto segments = SegmentFrame(frame.image, seg);
  ASSERT_EQ(segments.size(), 2u);  // the base, then the upright's top
  ASSERT_TRUE(segments[0].part_sized);
  // On two threads the base alone is estimated while the pair is (as a rule: a thread takes it
  // when the other takes the pair) and dropped when the pair is accepted; on one it is never
  // estimated. The result is the same.
  for (const int threads : {1, 2}) {
    SCOPED_TRACE(threads);
    std::vector<std::optional<PoseEstimate>> estimates;
    tbb::task_arena(threads).execute(
        [&] { estimates = Frame().EstimateSegments(frame.image, cloud, segments); });
    ASSERT_TRUE(estimates[0]);
    EXPECT_TRUE(estimates[0]->accepted);
    EXPECT_EQ(estimates[0]->joined, 1);
    const PoseError e = ComparePoses(estimates[0]->X_WO, truth, PartSymmetry{});
    EXPECT_LT(e.translation, 0.002);
    EXPECT_LT(e.rotation, 2 * M_PI / 180);
    EXPECT_GT(estimates[0]->explained, 0.9);  // of the model's pixels at the pose
    // the upright's top alone is not estimated again (its pixels are claimed), or not accepted
    EXPECT_TRUE(!estimates[1] || !estimates[1]->accepted);
  }
}

// Simulated piles estimated both ways against the simulator's ground truth: frame perception
// finds more parts, and accepts fewer wrong poses, than segment-only perception. (The bench,
// binpick_pose_bench, measures the same over ten piles.)
TEST_F(PoseEstimationTest, FramePerceptionFindsMorePartsInPilesThanCloudPerception) {
  sim::CellConfig config;
  config.part = Bracket();
  auto cell = std::move(sim::SimulatedCell::Create(config)).value();
  const SegmentationConfig seg = BinSegmentation(config.bin, kBracketExtents);
  PoseEstimationConfig in_bin_config = Frame().config();
  in_bin_config.container_W = BinInside();
  const PoseEstimator in_bin(Frame(), in_bin_config);
  struct Tally {
    int right = 0, accepted = 0;
  } frame_tally, cloud_tally, in_bin_tally;
  for (uint64_t seed = 5000; seed < 5004; ++seed) {
    ASSERT_TRUE(cell->NewPile(seed).ok());
    const DepthImage image = cell->Capture().value();
    const auto cloud = DepthImageToCloud(image);
    const std::vector<int> truth = TruthOfEachPoint(*cell, image);
    const std::vector<Pose> poses = cell->PartPoses();
    auto score = [&](const std::vector<Segment>& segments, const PoseEstimator& estimator,
                     Tally& tally) {
      const auto estimates = estimator.EstimateSegments(image, cloud, segments);
      for (size_t s = 0; s < segments.size(); ++s) {
        if (!estimates[s] || !estimates[s]->accepted) continue;
        ++tally.accepted;
        EXPECT_LE(estimates[s]->outside, estimator.config().container_margin);
        const int part = MajorityLabel(segments[s].indices, [&](int i) {
                           return truth[static_cast<size_t>(i)];
                         }).value_or(-1);
        if (part < 0) continue;
        const PoseError e =
            ComparePoses(estimates[s]->X_WO, poses[static_cast<size_t>(part)], PartSymmetry{});
        tally.right += e.translation <= 0.005 && e.rotation <= 5 * M_PI / 180;
      }
    };
    score(SegmentFrame(image, seg), Frame(), frame_tally);
    score(SegmentFrame(image, seg), in_bin, in_bin_tally);
    score(SegmentCloud(cloud, seg), Cloud(), cloud_tally);
  }
  // measured on these four piles: frame 27 right of 29 accepted, cloud 5 of 7 (frame 13 of 15
  // before its estimates were polished, the model's faces laid onto plane segments and the
  // part-sized test tried turned boxes)
  EXPECT_GE(frame_tally.right, cloud_tally.right + 15);
  EXPECT_LE(frame_tally.accepted - frame_tally.right, frame_tally.accepted / 4);
  // the bin's floor and walls rule out the half turns that put a hidden leg through them
  // (measured: 27 right of 27 accepted)
  EXPECT_GE(in_bin_tally.right, frame_tally.right);
  EXPECT_LT(in_bin_tally.accepted - in_bin_tally.right, frame_tally.accepted - frame_tally.right);
}

// Pile `seed` of brackets in the simulated cell, its largest part-sized frame segment of part
// `part` estimated by frame perception (the bin given) with `change` applied to the
// configuration: the estimate, and the part's true pose.
std::pair<std::optional<PoseEstimate>, Pose> EstimatePartOfPile(
    const PartModel& bracket, const PoseEstimationConfig& frame_config, uint64_t seed, int part,
    const std::function<void(PoseEstimationConfig&)>& change) {
  sim::CellConfig config;
  config.part = bracket;
  auto cell = std::move(sim::SimulatedCell::Create(config)).value();
  EXPECT_TRUE(cell->NewPile(seed).ok());
  const DepthImage image = cell->Capture().value();
  const auto cloud = DepthImageToCloud(image);
  const std::vector<int> truth = TruthOfEachPoint(*cell, image);
  const SegmentationConfig seg = BinSegmentation(config.bin, kBracketExtents);
  const std::vector<Segment> segments = SegmentFrame(image, seg);
  int of_part = -1;
  for (size_t s = 0; s < segments.size() && of_part < 0; ++s) {
    const int majority = MajorityLabel(segments[s].indices, [&](int i) {
                           return truth[static_cast<size_t>(i)];
                         }).value_or(-1);
    if (majority == part && segments[s].part_sized) of_part = static_cast<int>(s);
  }
  EXPECT_GE(of_part, 0) << "no part-sized segment of part " << part;
  if (of_part < 0) return {std::nullopt, Pose::Identity()};
  PoseEstimationConfig c = frame_config;
  c.container_W = BinInside();
  change(c);
  const PoseEstimator estimator(bracket.mesh, c);
  return {estimator.EstimateSegments(image, cloud, segments)[static_cast<size_t>(of_part)],
          cell->PartPoses()[static_cast<size_t>(part)]};
}

// A bracket of the bench's pile 7006 lies with its base towards the camera; its segment is
// mostly that base's top face. The best of the starts lays the base's bottom face there, the
// part turned over about its length, and that explains the segment as well. Only the winner's
// half turn through the middle of the base (frame_winner_turns) reaches the truth, whose
// upright the frame sees beyond the segment. The segment's planes find it too, so both runs
// go without them. (Measured before the planes: 0.2 mm and 0.2° off with the turns; 32 mm and
// 179.6° off, and accepted, without them.)
TEST_F(PoseEstimationTest, TheWinnerTurnedOverThroughItsPlateFindsABracketSeenByItsBase) {
  auto estimate_with = [&](int turns) {
    return EstimatePartOfPile(Bracket(), Frame().config(), 7006, 6, [&](PoseEstimationConfig& c) {
      c.frame_winner_turns = turns;
      c.frame_planes = 0;
    });
  };
  const auto [with_turns, X_WO] = estimate_with(1);
  ASSERT_TRUE(with_turns);
  const PoseError e = ComparePoses(with_turns->X_WO, X_WO, PartSymmetry{});
  EXPECT_TRUE(with_turns->accepted);
  EXPECT_LT(e.translation, 0.002);
  EXPECT_LT(e.rotation, 2 * M_PI / 180);
  const auto without = estimate_with(0).first;
  ASSERT_TRUE(without);
  const PoseError w = ComparePoses(without->X_WO, X_WO, PartSymmetry{});
  EXPECT_GT(w.rotation, M_PI / 2) << "the starts found it: this test no longer shows the turns";
  // the frame tells them apart: the truth explains the upright's pixels too
  EXPECT_GT(with_turns->explained_pixels, without->explained_pixels + 500);
}

// A bracket seen from its side, its base and upright in one segment of 1,165 points (pile 7004,
// part 0, 58 % visible): the model's faces laid onto the segment's planes find it; without them
// the best pose is a half turn (on the bench with 6 refined and 6 polished poses: 17 mm and
// 179° off, rejected).
TEST_F(PoseEstimationTest, FacesLaidOntoTheSegmentsPlanesFindABracketSeenFromItsSide) {
  auto estimate_with = [&](int planes) {
    return EstimatePartOfPile(Bracket(), Frame().config(), 7004, 0,
                              [&](PoseEstimationConfig& c) { c.frame_planes = planes; });
  };
  const auto [with_planes, X_WO] = estimate_with(2);
  ASSERT_TRUE(with_planes);
  EXPECT_TRUE(with_planes->accepted);
  const PoseError e = ComparePoses(with_planes->X_WO, X_WO, PartSymmetry{});
  EXPECT_LT(e.translation, 0.002);
  EXPECT_LT(e.rotation, 2 * M_PI / 180);
  const auto without = estimate_with(0).first;
  ASSERT_TRUE(without);
  const PoseError w = ComparePoses(without->X_WO, X_WO, PartSymmetry{});
  EXPECT_FALSE(without->accepted && w.translation <= 0.005 && w.rotation <= 5 * M_PI / 180)
      << "found without the planes: this test no longer shows them";
  EXPECT_GT(with_planes->explained_pixels, without->explained_pixels + 300);
}

// `estimate` is accepted, within 2 mm and 2° of the truth X_WO.
void ExpectAcceptedWithin2mmAnd2Degrees(const PoseEstimate& estimate, const Pose& X_WO) {
  EXPECT_TRUE(estimate.accepted);
  const PoseError e = ComparePoses(estimate.X_WO, X_WO, PartSymmetry{});
  EXPECT_LT(e.translation, 0.002);
  EXPECT_LT(e.rotation, 2 * M_PI / 180);
}

// A bracket of pile 8003 (part 8, 89 % visible) whose segment carries a neighbour's sliver: 259
// of its 1,201 points. At its pose, 15 % of the segment's points are off the model, fewer than
// the 90 % the inlier gate asks for. They lie on pixels that an accepted neighbour explains, so
// once every other candidate is judged they count as explained and the pose is accepted.
// (Measured before that second judgement: 0.2 mm and 0.1° off, rejected.)
TEST_F(PoseEstimationTest, ANeighboursSliverInTheSegmentCountsAgainstTheInlierGateNoMore) {
  const auto [estimate, X_WO] =
      EstimatePartOfPile(Bracket(), Frame().config(), 8003, 8, [](auto&) {});
  ASSERT_TRUE(estimate);
  ExpectAcceptedWithin2mmAnd2Degrees(*estimate, X_WO);
  EXPECT_LT(estimate->inlier_fraction, Frame().config().frame_min_inliers)
      << "the pose passes the gate alone: this test no longer shows the neighbour's points";
  EXPECT_GT(estimate->neighbour_fraction, 0.1);
  EXPECT_LT(estimate->neighbour_fraction, 0.25);
}

// A bracket of pile 9004 (part 0, 73 % visible) shows the bottom of its base and the outside of
// its upright, one plane each. A quarter of it is hidden, so the base's visible face is a
// rectangle with a piece cut off, and its principal axes are not along its edges: of the model's
// faces laid along them, the nearest the truth was 19.6° off. Laid along the least box of the
// plane's points, one starts at the truth. (Measured before: 27.7 mm and 151° off, rejected.)
TEST_F(PoseEstimationTest, AFaceLaidAlongTheLeastBoxOfAPartlyHiddenPlaneFindsTheBracket) {
  const auto [estimate, X_WO] =
      EstimatePartOfPile(Bracket(), Frame().config(), 9004, 0, [](auto&) {});
  ASSERT_TRUE(estimate);
  ExpectAcceptedWithin2mmAnd2Degrees(*estimate, X_WO);
}

// Frame perception's candidates are estimated in parallel and committed in order: a pile's
// estimates on one thread and on two are the same, claims and joined pairs included. Pile 7006
// has both: pieces of parts already found, and parts cut in two.
TEST_F(PoseEstimationTest, FramePerceptionGivesTheSameEstimatesOnOneThreadAsOnTwo) {
  sim::CellConfig config;
  config.part = Bracket();
  auto cell = std::move(sim::SimulatedCell::Create(config)).value();
  ASSERT_TRUE(cell->NewPile(7006).ok());
  const DepthImage image = cell->Capture().value();
  const auto cloud = DepthImageToCloud(image);
  const SegmentationConfig seg = BinSegmentation(config.bin, kBracketExtents);
  const std::vector<Segment> segments = SegmentFrame(image, seg);
  PoseEstimationConfig c = Frame().config();
  c.container_W = BinInside();
  const PoseEstimator estimator(Bracket().mesh, c);
  auto estimate_on = [&](int threads) {
    std::vector<std::optional<PoseEstimate>> estimates;
    tbb::task_arena(threads).execute(
        [&] { estimates = estimator.EstimateSegments(image, cloud, segments); });
    return estimates;
  };
  const auto one = estimate_on(1);
  const auto two = estimate_on(2);
  ASSERT_EQ(one.size(), segments.size());
  ASSERT_EQ(two.size(), segments.size());
  int accepted = 0, joined = 0, part_sized_without = 0;
  for (size_t s = 0; s < segments.size(); ++s) {
    ASSERT_EQ(one[s].has_value(), two[s].has_value()) << "segment " << s;
    if (!one[s]) {
      part_sized_without += segments[s].part_sized;
      continue;
    }
    EXPECT_TRUE(one[s]->X_WO.isApprox(two[s]->X_WO, 1e-12)) << "segment " << s;
    EXPECT_EQ(one[s]->accepted, two[s]->accepted) << "segment " << s;
    EXPECT_EQ(one[s]->claimed, two[s]->claimed) << "segment " << s;
    EXPECT_EQ(one[s]->joined, two[s]->joined) << "segment " << s;
    EXPECT_EQ(one[s]->explained_pixels, two[s]->explained_pixels) << "segment " << s;
    accepted += one[s]->accepted;
    joined += one[s]->joined >= 0;
  }
  // what makes the order matter is there: several parts found, a pair joined, and part-sized
  // segments left unestimated because their pixels were claimed (measured: 7, 2 and 3)
  EXPECT_GE(accepted, 5);
  EXPECT_GE(joined, 1);
  EXPECT_GE(part_sized_without, 1);
}

// Frame perception on piles of flanged shafts, the bin given: a half-visible shaft is often seen
// only in pieces (its side, its end, the flange's rim), and its cylindrical bands are laid onto
// the pieces that are cylinders. Every half-visible shaft counts, found when an accepted
// estimate is within 5 mm and 5° of its axis.
TEST(PoseEstimationShafts, FramePerceptionFindsNineInTenHalfVisibleShaftsInPiles) {
  sim::CellConfig config;
  config.part = MakeBuiltInPart("flanged_shaft");
  auto cell = std::move(sim::SimulatedCell::Create(config)).value();
  PoseEstimationConfig pose;
  pose.frame_ranking = true;
  pose.symmetry.axis_O = config.part.symmetry_axis;
  pose.container_W = BinInside();
  const PoseEstimator estimator(config.part.mesh, pose);
  const SegmentationConfig seg = BinSegmentation(config.bin, Eigen::Vector3d(0.070, 0.040, 0.040));
  int half_visible = 0, found = 0, accepted = 0, wrong = 0;
  for (uint64_t seed = 5000; seed < 5003; ++seed) {
    ASSERT_TRUE(cell->NewPile(seed).ok());
    const DepthImage image = cell->Capture().value();
    const auto cloud = DepthImageToCloud(image);
    const std::vector<Pose> poses = cell->PartPoses();
    const std::vector<double> visible = cell->VisibleFractions();
    const std::vector<Segment> segments = SegmentFrame(image, seg);
    const auto estimates = estimator.EstimateSegments(image, cloud, segments);
    std::vector<bool> right_for(poses.size(), false);
    for (const auto& e : estimates) {
      if (!e || !e->accepted) continue;
      ++accepted;
      bool right = false;
      for (size_t q = 0; q < poses.size(); ++q) {
        const PoseError d = ComparePoses(e->X_WO, poses[q], pose.symmetry);
        if (d.translation <= 0.005 && d.rotation <= 5 * M_PI / 180) right = right_for[q] = true;
      }
      wrong += !right;
    }
    for (size_t q = 0; q < poses.size(); ++q) {
      if (visible[q] < 0.5) continue;
      ++half_visible;
      found += right_for[q];
    }
  }
  // measured on these three piles: 21 of 23, none of 25 accepted wrong (without the bands: 18
  // of 23, and this fails)
  EXPECT_GE(10 * found, 9 * half_visible) << found << " of " << half_visible;
  EXPECT_EQ(wrong, 0) << " of " << accepted;
}

TEST(ComparePoses, SymmetricPartsCompareTheirAxes) {
  PartSymmetry axial;
  axial.axis_O = Eigen::Vector3d::UnitZ();
  const Pose truth = PoseOf(0.3, 0.2, 0.1, {0.1, 0.2, 0.3});
  Pose spun = truth;
  spun.linear() =
      truth.linear() * Eigen::AngleAxisd(1.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_NEAR(ComparePoses(spun, truth, axial).rotation, 0, 1e-9);
  EXPECT_NEAR(ComparePoses(spun, truth, PartSymmetry{}).rotation, 1.3, 1e-9);
  Pose tilted = truth;
  tilted.linear() =
      truth.linear() * Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()).toRotationMatrix();
  tilted.translation() += Eigen::Vector3d(0.003, 0, 0.004);
  const PoseError e = ComparePoses(tilted, truth, axial);
  EXPECT_NEAR(e.rotation, 0.1, 1e-9);
  EXPECT_NEAR(e.translation, 0.005, 1e-9);
}

TEST(TessellatedSphere, HasTheIcosphereVertexCounts) {
  EXPECT_EQ(TessellatedSphere(0).size(), 12u);
  EXPECT_EQ(TessellatedSphere(1).size(), 42u);
  EXPECT_EQ(TessellatedSphere(2).size(), 162u);
  for (const auto& v : TessellatedSphere(2)) EXPECT_NEAR(v.norm(), 1, 1e-12);
  EXPECT_THROW(TessellatedSphere(-1), std::invalid_argument);
}

TEST(PoseEstimationConfig, RejectsBadValuesByName) {
  auto expect_named = [](const PoseEstimationConfig& c, const std::string& name) {
    try {
      c.Validate();
      ADD_FAILURE() << name << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  PoseEstimationConfig c;
  c.max_error = 0;
  expect_named(c, "max_error");
  c = PoseEstimationConfig{};
  c.frame_refined = 0;
  expect_named(c, "frame_refined");
  c = PoseEstimationConfig{};
  c.frame_max_violations = 1.5;
  expect_named(c, "frame_max_violations");
  c = PoseEstimationConfig{};
  c.flipped = -1;
  expect_named(c, "flipped");
  c = PoseEstimationConfig{};
  c.frame_polished = -1;
  expect_named(c, "frame_polished");
  c = PoseEstimationConfig{};
  c.frame_winner_turns = -1;
  expect_named(c, "frame_winner_turns");
  c = PoseEstimationConfig{};
  c.frame_planes = -1;
  expect_named(c, "frame_planes");
  c = PoseEstimationConfig{};
  c.container_W = Box{{0, 0, 0}, {0.1, 0.1, 0}};
  expect_named(c, "container_W");
  c = PoseEstimationConfig{};
  c.container_margin = -0.001;
  expect_named(c, "container_margin");
  c = PoseEstimationConfig{};
  c.pair_fraction = 0;
  expect_named(c, "pair_fraction");
}

TEST(PoseEstimationConfig, TheDatabaseKeyChangesWithTheMeshAndEveryDatabaseSettingOnly) {
  TriangleMesh mesh;
  mesh.vertices = {{0, 0, 0}, {0.01, 0, 0}, {0, 0.01, 0}};
  mesh.faces = {{0, 1, 2}};
  const PoseEstimationConfig base;
  const auto key = PoseEstimator::DatabaseKey(mesh, base);
  EXPECT_EQ(PoseEstimator::DatabaseKey(mesh, base), key);
  // settings ICP, the gates and frame ranking use: the same database
  PoseEstimationConfig other = base;
  other.max_error = 0.004;
  other.frame_ranking = true;
  other.refined = 3;
  other.container_W = Box{{0, 0, 0}, {0.1, 0.1, 0.1}};
  EXPECT_EQ(PoseEstimator::DatabaseKey(mesh, other), key);
  // each setting the database is made of: another key
  std::vector<std::pair<std::string, PoseEstimationConfig>> changed(10, {"", base});
  changed[0].first = "sphere_subdivisions", changed[0].second.sphere_subdivisions = 3;
  changed[1].first = "view_distance", changed[1].second.view_distance = 0.6;
  changed[2].first = "voxel", changed[2].second.voxel = 0.003;
  changed[3].first = "normal_radius", changed[3].second.normal_radius = 0.006;
  changed[4].first = "cvfh_angle", changed[4].second.cvfh_angle = 0.14;
  changed[5].first = "cvfh_cluster_tolerance", changed[5].second.cvfh_cluster_tolerance = 0.007;
  changed[6].first = "model_points", changed[6].second.model_points = 4000;
  changed[7].first = "seed", changed[7].second.seed = 2;
  changed[8].first = "symmetry point", changed[8].second.symmetry.point_O = {0, 0, 0.001};
  changed[9].first = "symmetry axis", changed[9].second.symmetry.axis_O = Eigen::Vector3d::UnitZ();
  for (const auto& [name, c] : changed) {
    EXPECT_NE(PoseEstimator::DatabaseKey(mesh, c), key) << name;
  }
  TriangleMesh moved = mesh;
  moved.vertices[2].y() = 0.02;
  EXPECT_NE(PoseEstimator::DatabaseKey(moved, base), key);
  TriangleMesh turned = mesh;
  turned.faces = {{0, 2, 1}};
  EXPECT_NE(PoseEstimator::DatabaseKey(turned, base), key);
}

TEST(FailedPoseGates, NameEveryGateARejectedEstimateFailedByItsValues) {
  using Gates = std::vector<std::string_view>;
  PoseEstimationConfig segment;  // cloud perception: judged by the segment
  PoseEstimate e;
  e.error = 0.001;
  e.inlier_fraction = 0.95;
  e.accepted = true;
  EXPECT_EQ(FailedPoseGates(e, segment), Gates{});
  e.accepted = false;
  EXPECT_EQ(FailedPoseGates(e, segment), Gates{"other"});  // rejected, every stored value passes
  e.error = segment.max_error + 0.001;
  e.violations = segment.max_violations + 0.01;
  e.outside = segment.container_margin + 0.001;
  e.ambiguous = true;
  e.claimed = true;
  EXPECT_EQ(FailedPoseGates(e, segment),
            (Gates{"error", "violations", "outside", "ambiguous", "claimed"}));
  // by the frame: its own (lower) violations gate, and the inlier gate with the neighbours' share
  PoseEstimationConfig frame;
  frame.frame_ranking = true;
  PoseEstimate f;
  f.error = 0.001;
  f.violations = (frame.frame_max_violations + frame.max_violations) / 2;  // between the two
  f.inlier_fraction = frame.frame_min_inliers - 0.05;
  EXPECT_EQ(FailedPoseGates(f, segment), Gates{"other"});
  EXPECT_EQ(FailedPoseGates(f, frame), (Gates{"violations", "inliers"}));
  f.neighbour_fraction = 0.1;
  EXPECT_EQ(FailedPoseGates(f, frame), Gates{"violations"});
}

}  // namespace
}  // namespace binpick::core
