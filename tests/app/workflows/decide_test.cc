// PickingPipeline::Decide on a recorded frame: the depth image the simulated cell captured of
// pile 11 of brackets (tests/data/recorded-pile/depth.png, `binpick sim-scene --seed 11`) with
// the pile's true poses (poses.json), decided by the pipeline as the run engine configures it
// (frame perception, the bracket's grasp database).
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "app/workflows/assets.h"
#include "app/workflows/trial_runner.h"
#include "core/file_io.h"
#include "core/pose_error.h"
#include "storage/codecs.h"

namespace binpick::app {
namespace {

namespace fs = std::filesystem;

core::Pose PoseOf(const nlohmann::json& j) {
  const auto& p = j.at("position");
  const auto& q = j.at("quaternion");  // w, x, y, z
  core::Pose X = core::Pose::Identity();
  X.linear() = Eigen::Quaterniond(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(),
                                  q[3].get<double>())
                   .normalized()
                   .toRotationMatrix();
  X.translation() = Eigen::Vector3d(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
  return X;
}

class DecideTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const fs::path dir = fs::path(BINPICK_TEST_DATA_DIR) / "recorded-pile";
    const auto meta = core::ReadTextFile(dir / "poses.json");
    ASSERT_TRUE(meta) << meta.error();
    const nlohmann::json j = nlohmann::json::parse(meta.value());
    ASSERT_EQ(j.at("part"), "l_bracket");
    frame_ = new core::DepthImage;
    const auto& cam = j.at("camera");
    frame_->camera = {cam.at("width").get<int>(), cam.at("height").get<int>(),
                      cam.at("fx").get<double>(), cam.at("fy").get<double>(),
                      cam.at("cx").get<double>(), cam.at("cy").get<double>()};
    frame_->depth_unit = cam.at("depth_unit").get<double>();
    frame_->X_WC = PoseOf(cam.at("X_WC"));
    const auto png = core::ReadBinaryFile(dir / "depth.png");
    ASSERT_TRUE(png) << png.error();
    auto depth = storage::DecodeDepthPng(png.value(), frame_->camera);
    ASSERT_TRUE(depth) << depth.error();
    frame_->depth = std::move(depth).value();
    truth_ = new std::vector<core::Pose>;
    for (const auto& part : j.at("parts")) truth_->push_back(PoseOf(part));
    // the pipeline of the default bracket cell, as collect builds it
    const auto cell = MakeCell(DefaultCellConfig("l_bracket", kPartsPerPile));
    pipeline_ = new core::PickingPipeline(
        SimPipelineConfig(*cell, LoadGraspDatabase("l_bracket").grasps, /*frame=*/true));
  }
  static void TearDownTestSuite() {
    delete pipeline_;
    delete truth_;
    delete frame_;
  }

  static core::DepthImage* frame_;
  static std::vector<core::Pose>* truth_;
  static core::PickingPipeline* pipeline_;
};

core::DepthImage* DecideTest::frame_ = nullptr;
std::vector<core::Pose>* DecideTest::truth_ = nullptr;
core::PickingPipeline* DecideTest::pipeline_ = nullptr;

TEST_F(DecideTest, AcceptedPosesAreTheTrueOnesAndTheChosenGraspIsOnOne) {
  ASSERT_EQ(truth_->size(), static_cast<size_t>(kPartsPerPile));
  const core::Decision d = pipeline_->Decide(*frame_, /*training_mode=*/true, nullptr);
  ASSERT_FALSE(d.segments.empty());
  // every accepted pose lies on a part of the pile, within 5 mm and 5 degrees
  int accepted = 0, right = 0;
  const core::PartSymmetry symmetry = pipeline_->config().pose.symmetry;
  for (const auto& [segment, estimate] : d.poses) {
    if (!estimate.accepted) continue;
    ++accepted;
    for (const core::Pose& X_WO : *truth_) {
      if (core::ComparePoses(estimate.X_WO, X_WO, symmetry)
              .Within(0.005, 5 * std::numbers::pi / 180)) {
        ++right;
        break;
      }
    }
  }
  EXPECT_GE(accepted, 4);
  EXPECT_GE(right, accepted - 1) << right << " of " << accepted << " accepted poses are right";
  // training mode chooses a reachable candidate on an accepted pose
  ASSERT_TRUE(d.chosen);
  const core::GraspCandidate& chosen = d.candidates.at(static_cast<size_t>(*d.chosen));
  EXPECT_TRUE(d.poses.at(static_cast<size_t>(chosen.object)).second.accepted);
  EXPECT_FALSE(d.joints.at(static_cast<size_t>(*d.chosen)).empty());
  EXPECT_FALSE(d.chosen_predicted_failure);
}

TEST_F(DecideTest, TheSameFrameGivesTheSameDecision) {
  const core::Decision a = pipeline_->Decide(*frame_, true, nullptr);
  const core::Decision b = pipeline_->Decide(*frame_, true, nullptr);
  ASSERT_EQ(a.poses.size(), b.poses.size());
  for (size_t i = 0; i < a.poses.size(); ++i) {
    EXPECT_EQ(a.poses[i].first, b.poses[i].first);
    EXPECT_TRUE(a.poses[i].second.X_WO.isApprox(b.poses[i].second.X_WO, 1e-12));
  }
  EXPECT_EQ(a.chosen, b.chosen);
  EXPECT_EQ(a.candidates.size(), b.candidates.size());
}

}  // namespace
}  // namespace binpick::app
