#include "core/features.h"

#include <gtest/gtest.h>

#include "core/random.h"
#include "tests/core/test_fixtures.h"

namespace binpick::core {
namespace {

using testing::kGraspOpening;
using testing::RoundGripper;

Grasp GraspAt(const Pose& X_WG) { return Grasp{X_WG, 0.06, kGraspOpening}; }

// points given in G, with the (d, h) bin each lands in, worked out by hand
struct HandPoint {
  Eigen::Vector3d p_G;
  double d;
  double h;
  int jy;
  int jz;
};
const std::vector<HandPoint> kHandPoints = {
    {{0.0, 0.015, 0.12}, 0.0, 0.02, 0, 2},      // inner face at the grasp
    {{0.0, 0.034, 0.135}, 0.006, 0.005, 0, 0},  // near the bottom
    {{0.0, 0.02, 0.105}, 0.005, 0.035, 0, 3},  {{0.0, 0.027, 0.11}, 0.012, 0.03, 1, 3},
    {{0.005, 0.035, 0.06}, 0.005, 0.08, 0, 4},  // h = 0.08 is past the last bin: clamped to 4
    {{0.0, -0.027, 0.11}, 0.012, 0.03, 1, 3},   // the other finger
    {{0.0, 0.0, 0.12}, -1, -1, -1, -1},         // between the fingers: not counted
    {{0.0, 0.05, 0.12}, -1, -1, -1, -1},        // outside
};

std::vector<Eigen::Vector3f> ToWorld(const Pose& X_WG, const std::vector<Eigen::Vector3d>& p_G) {
  std::vector<Eigen::Vector3f> out;
  for (const auto& p : p_G) out.push_back((X_WG * p).cast<float>());
  return out;
}

TEST(FeatureExtractor, HandMadeCloudGivesHandComputedFeatures) {
  const FeatureExtractor extractor(RoundGripper(), FeatureConfig{});
  std::vector<Eigen::Vector3d> p_G;
  for (const auto& hp : kHandPoints) p_G.push_back(hp.p_G);
  const auto cloud = ToWorld(Pose::Identity(), p_G);
  const CloudIndex index(cloud);
  std::vector<ClassifiedPoint> found;
  const SweptVolumeFeatures f =
      extractor.Compute(index, GraspAt(Pose::Identity()), nullptr, &found);

  std::vector<int> expected_hist(25, 0);
  double sum_d = 0;
  double sum_h = 0;
  int n = 0;
  for (const auto& hp : kHandPoints) {
    if (hp.jy < 0) continue;
    ++expected_hist[hp.jz * 5 + hp.jy];
    sum_d += hp.d;
    sum_h += hp.h;
    ++n;
  }
  EXPECT_EQ(f.n, 6);
  EXPECT_EQ(f.n, n);
  EXPECT_NEAR(f.sum_d, sum_d, 1e-6);  // the cloud is float: about 1e-9 m per point
  EXPECT_NEAR(f.sum_h, sum_h, 1e-6);
  EXPECT_EQ(f.histogram, expected_hist);
  EXPECT_EQ(found.size(), 6u);
  EXPECT_EQ(f.removed_as_target, 0);
}

TEST(FeatureExtractor, EmptyVolumeGivesZeroFeatures) {
  const FeatureExtractor extractor(RoundGripper(), FeatureConfig{});
  const std::vector<Eigen::Vector3f> cloud = {{0, 0, 0.12f}, {1, 1, 1}};
  const SweptVolumeFeatures f = extractor.Compute(CloudIndex(cloud), GraspAt(Pose::Identity()));
  EXPECT_EQ(f.n, 0);
  EXPECT_EQ(f.sum_h, 0.0);
  EXPECT_EQ(f.sum_d, 0.0);
  EXPECT_EQ(f.histogram, std::vector<int>(25, 0));
  // an empty cloud too
  const SweptVolumeFeatures g =
      extractor.Compute(CloudIndex(std::vector<Eigen::Vector3f>{}), GraspAt(Pose::Identity()));
  EXPECT_EQ(g.n, 0);
}

TEST(FeatureExtractor, ConfigurableBins) {
  FeatureConfig config;
  config.bins_y = 2;
  config.bins_z = 3;
  config.bin_width_y = 0.005;
  config.bin_width_z = 0.02;
  const FeatureExtractor extractor(RoundGripper(), config);
  // d = 0.012 -> floor(2.4) = 2 clamps to 1; h = 0.03 -> 1
  const std::vector<Eigen::Vector3f> cloud = {{0, 0.027f, 0.11f}};
  const SweptVolumeFeatures f = extractor.Compute(CloudIndex(cloud), GraspAt(Pose::Identity()));
  std::vector<int> expected(6, 0);
  expected[1 * 2 + 1] = 1;
  EXPECT_EQ(f.histogram, expected);
}

// random points in a box around the swept volume, in G
std::vector<Eigen::Vector3d> RandomPointsNearVolume(Rng& rng, int count) {
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < count; ++i) {
    p.emplace_back(UniformReal(rng, -0.02, 0.02), UniformReal(rng, -0.05, 0.05),
                   UniformReal(rng, 0.03, 0.16));
  }
  return p;
}

TEST(FeatureExtractor, RigidMotionOfGraspAndSceneLeavesFeaturesUnchanged) {
  const FeatureExtractor extractor(RoundGripper(), FeatureConfig{});
  Rng rng(7);
  const auto p_G = RandomPointsNearVolume(rng, 3000);
  const SweptVolumeFeatures reference =
      extractor.Compute(CloudIndex(ToWorld(Pose::Identity(), p_G)), GraspAt(Pose::Identity()));
  ASSERT_GT(reference.n, 100);
  for (int trial = 0; trial < 5; ++trial) {
    Pose X_WG = Pose::Identity();
    X_WG.linear() = Eigen::Quaterniond(StandardNormal(rng), StandardNormal(rng),
                                       StandardNormal(rng), StandardNormal(rng))
                        .normalized()
                        .toRotationMatrix();
    X_WG.translation() =
        Eigen::Vector3d(UniformReal(rng, -1, 1), UniformReal(rng, -1, 1), UniformReal(rng, 0, 1));
    const SweptVolumeFeatures moved =
        extractor.Compute(CloudIndex(ToWorld(X_WG, p_G)), GraspAt(X_WG));
    // float rounding of the moved cloud can move a point across a boundary; allow one
    EXPECT_NEAR(moved.n, reference.n, 1);
    EXPECT_NEAR(moved.sum_h, reference.sum_h, 0.12);
    EXPECT_NEAR(moved.sum_d, reference.sum_d, 0.02);
    int diff = 0;
    for (int b = 0; b < 25; ++b) diff += std::abs(moved.histogram[b] - reference.histogram[b]);
    EXPECT_LE(diff, 2);
  }
}

TEST(FeatureExtractor, IndexedQueryEqualsBruteForce) {
  const GripperModel gripper = RoundGripper();
  const FeatureExtractor extractor(gripper, FeatureConfig{});
  Rng rng(11);
  std::vector<Eigen::Vector3f> cloud;
  for (int i = 0; i < 20000; ++i) {
    cloud.emplace_back(UniformReal(rng, -0.2, 0.2), UniformReal(rng, -0.2, 0.2),
                       UniformReal(rng, 0, 0.3));
  }
  const CloudIndex index(cloud, 0.013);
  for (int trial = 0; trial < 10; ++trial) {
    Pose X_WG = Pose::Identity();
    X_WG.linear() = Eigen::AngleAxisd(UniformReal(rng, 0, 6.28),
                                      Eigen::Vector3d(UniformReal(rng, -1, 1), 1, 0.5).normalized())
                        .toRotationMatrix();
    X_WG.translation() = Eigen::Vector3d(UniformReal(rng, -0.1, 0.1), UniformReal(rng, -0.1, 0.1),
                                         UniformReal(rng, 0, 0.2));
    const Grasp grasp = GraspAt(X_WG);
    const SweptVolumeFeatures f = extractor.Compute(index, grasp);
    // brute force: every point through SweptVolume::Classify
    const SweptVolume volume(gripper, grasp.preshape_opening, grasp.grasp_opening);
    std::vector<ClassifiedPoint> all;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      if (auto v = volume.Classify(X_WG.inverse() * cloud[i].cast<double>()))
        all.push_back({static_cast<uint32_t>(i), *v, false});
    }
    const SweptVolumeFeatures g = FeaturesFromPoints(all, extractor.config());
    EXPECT_EQ(f.n, g.n);
    EXPECT_NEAR(f.sum_h, g.sum_h, 1e-9);
    EXPECT_NEAR(f.sum_d, g.sum_d, 1e-9);
    EXPECT_EQ(f.histogram, g.histogram);
  }
}

TEST(FeatureExtractor, RemovesTargetPointsWithinThreshold) {
  const FeatureExtractor extractor(RoundGripper(), FeatureConfig{});
  // a target box between the fingers whose +y face is at y = 0.015 (the inner face at grasp)
  const TargetSurface surface(MakeBoxMesh({0.02, 0.03, 0.04}));
  TargetInstance target{&surface, Pose::Identity()};
  target.X_WO.translation() = Eigen::Vector3d(0, 0, 0.12);
  const std::vector<Eigen::Vector3f> cloud = {
      {0, 0.0155f, 0.12f},  // 0.5 mm off the face: target
      {0, 0.0179f, 0.12f},  // 2.9 mm: target
      {0, 0.0181f, 0.12f},  // 3.1 mm: a neighbour's point
      {0, 0.03f, 0.12f},    // far from the target
  };
  std::vector<ClassifiedPoint> found;
  const SweptVolumeFeatures f =
      extractor.Compute(CloudIndex(cloud), GraspAt(Pose::Identity()), &target, &found);
  EXPECT_EQ(f.removed_as_target, 2);
  EXPECT_EQ(f.n, 2);
  ASSERT_EQ(found.size(), 4u);
  for (const ClassifiedPoint& p : found) EXPECT_EQ(p.is_target, p.index < 2) << "point " << p.index;
}

// The feature sets beyond the paper on the hand-made cloud (RoundGripper: fingers 20 mm wide,
// 10 mm thick, 40 mm long from z 0.10 to their tips at z 0.14; preshape 60 mm, grasp 30 mm),
// with points beyond the tips added.
TEST(ExtraFeatures, HandMadeCloudGivesHandComputedExtraFeatures) {
  const FeatureExtractor extractor(RoundGripper(), FeatureConfig{});
  std::vector<Eigen::Vector3d> p_G;
  for (const auto& hp : kHandPoints) p_G.push_back(hp.p_G);
  p_G.push_back({0.0, 0.02, 0.145});   // 5 mm beyond the +y tip
  p_G.push_back({0.0, -0.03, 0.146});  // 6 mm beyond the -y tip (past the 2 mm margin)
  p_G.push_back({0.0, 0.02, 0.155});   // 15 mm beyond: too far
  p_G.push_back({0.0, 0.0, 0.145});    // between the fingers' tips
  p_G.push_back({0.0, 0.0, 0.07});     // in the palm's approach sweep, between the fingers
  p_G.push_back({0.0, 0.0, 0.02});     // below it (it starts at 0.08 - 0.05 - 0.002)
  p_G.push_back({0.03, 0.0, 0.07});    // beside it (the palm is 30 mm wide)
  const auto cloud = ToWorld(Pose::Identity(), p_G);
  const CloudIndex index(cloud);
  const Grasp grasp = GraspAt(Pose::Identity());
  const std::vector<int> paper = extractor.Compute(index, grasp).histogram;
  auto extra = [&](ExtraFeatures set) {
    const std::vector<int> v = ComputeExtraFeatures(set, extractor, cloud, index, grasp, nullptr);
    EXPECT_EQ(static_cast<int>(v.size()), ExtraFeaturesSize(set, extractor.config()));
    return v;
  };
  // per finger: the five +y points, then the one -y point (d 12 mm, h 30 mm: slot 3·5 + 1)
  const std::vector<int> per_finger = extra(ExtraFeatures::kPerFinger);
  std::vector<int> plus(per_finger.begin(), per_finger.begin() + 25);
  std::vector<int> minus(per_finger.begin() + 25, per_finger.end());
  std::vector<int> minus_expected(25, 0);
  minus_expected[16] = 1;
  EXPECT_EQ(minus, minus_expected);
  for (size_t k = 0; k < 25; ++k) EXPECT_EQ(plus[k] + minus[k], paper[k]) << k;
  // along the width: x in [-12, 12] mm (margin included) in 4.8 mm bins; x = 0 is bin 2,
  // x = 5 mm bin 3
  const std::vector<int> width = extra(ExtraFeatures::kAlongWidth);
  EXPECT_EQ(std::vector<int>(width.begin(), width.begin() + 25), paper);
  EXPECT_EQ(std::vector<int>(width.begin() + 25, width.end()), (std::vector<int>{0, 0, 5, 1, 0}));
  // beyond the tips: one point per finger within 10 mm
  const std::vector<int> below = extra(ExtraFeatures::kBelowTips);
  EXPECT_EQ(std::vector<int>(below.begin(), below.begin() + 25), paper);
  EXPECT_EQ(below[25], 1);
  EXPECT_EQ(below[26], 1);
  // the palm's sweep (x ±17 mm, y ±42 mm, z 28..102 mm with the margin): the point added at
  // z 70 mm and the hand point at (5, 35, 60) mm, which is in the +y finger's approach too
  const std::vector<int> palm = extra(ExtraFeatures::kPalm);
  EXPECT_EQ(std::vector<int>(palm.begin(), palm.begin() + 25), paper);
  EXPECT_EQ(palm[25], 2);
  // fitted bins: d in 4 mm bins ((30 + 10) / 2 / 5), h in 18 mm bins ((40 + 50) / 5)
  const std::vector<int> fitted = extra(ExtraFeatures::kFittedBins);
  EXPECT_EQ(fitted[0 * 5 + 1], 1);  // d 6 mm, h 5 mm
  EXPECT_EQ(fitted[1 * 5 + 0], 1);  // d 0, h 20 mm
  EXPECT_EQ(fitted[1 * 5 + 1], 1);  // d 5 mm, h 35 mm
  EXPECT_EQ(fitted[4 * 5 + 1], 1);  // d 5 mm, h 80 mm: inside the last bin, not past it
  int total = 0;
  for (const int c : fitted) total += c;
  EXPECT_EQ(total, 6);
  for (const ExtraFeatures set : AllExtraFeatures()) {
    EXPECT_FALSE(ExtraFeaturesName(set).empty());
    EXPECT_EQ(ParseExtraFeatures(ExtraFeaturesName(set)), set);
  }
  EXPECT_FALSE(ParseExtraFeatures("paper"));
  // what a model reads: the counts the appending sets add, alone
  std::vector<ClassifiedPoint> points;
  extractor.Compute(index, grasp, nullptr, &points);
  EXPECT_EQ(
      AppendedFeatures(ExtraFeatures::kAlongWidth, extractor, cloud, index, grasp, nullptr, points),
      (std::vector<int>{0, 0, 5, 1, 0}));
  EXPECT_EQ(
      AppendedFeatures(ExtraFeatures::kBelowTips, extractor, cloud, index, grasp, nullptr, points),
      (std::vector<int>{1, 1}));
  EXPECT_EQ(AppendedFeatures(ExtraFeatures::kPalm, extractor, cloud, index, grasp, nullptr, points),
            (std::vector<int>{2}));
  EXPECT_EQ(AppendedFeaturesSize(ExtraFeatures::kAlongWidth), 5);
  EXPECT_THROW(
      AppendedFeatures(ExtraFeatures::kPerFinger, extractor, cloud, index, grasp, nullptr, points),
      std::invalid_argument);
  EXPECT_THROW(AppendedFeaturesSize(ExtraFeatures::kFittedBins), std::invalid_argument);
}

TEST(FeatureConfig, RejectsBadValues) {
  FeatureConfig c;
  c.bins_y = 0;
  EXPECT_THROW(c.Validate(), std::invalid_argument);
  c = {};
  c.bin_width_z = -0.01;
  EXPECT_THROW(c.Validate(), std::invalid_argument);
  c = {};
  c.target_distance = NAN;
  EXPECT_THROW(FeatureExtractor(RoundGripper(), c), std::invalid_argument);
}

}  // namespace
}  // namespace binpick::core
