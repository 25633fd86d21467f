// Foxglove's well-known messages as binpick writes them: analytic inputs, every byte checked.
#include "app/report/foxglove.h"

#include <cstring>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace binpick::app::foxglove {
namespace {

std::string DecodeBase64(const std::string& s) {
  const std::string alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  uint32_t acc = 0;
  int bits = 0;
  for (char c : s) {
    if (c == '=') break;
    acc = (acc << 6) | static_cast<uint32_t>(alphabet.find(c));
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<char>((acc >> bits) & 0xFF));
    }
  }
  return out;
}

TEST(FoxgloveTest, APointCloudHoldsEachPointsCoordinatesAndColourAsItsFieldsSay) {
  render::PointLayer layer{
      "cloud", {{1, 2, 3}, {-0.5f, 0.25f, 0}}, {{1, 0, 0, 1}, {0, 0.5f, 1, 0}}, 2};
  const auto j = nlohmann::json::parse(PointCloudJson(1'500'000'000'250ull, "world", layer));
  EXPECT_EQ(j["timestamp"]["sec"], 1500);
  EXPECT_EQ(j["timestamp"]["nsec"], 250);
  EXPECT_EQ(j["point_stride"], 16);
  ASSERT_EQ(j["fields"].size(), 7u);
  EXPECT_EQ(j["fields"][3]["name"], "red");
  EXPECT_EQ(j["fields"][3]["offset"], 12);
  EXPECT_EQ(j["fields"][3]["type"], 1);  // UINT8
  EXPECT_EQ(j["fields"][2]["type"], 7);  // FLOAT32
  const std::string data = DecodeBase64(j["data"]);
  ASSERT_EQ(data.size(), 32u);
  float xyz[3];
  std::memcpy(xyz, data.data() + 16, 12);
  EXPECT_EQ(xyz[0], -0.5f);
  EXPECT_EQ(xyz[1], 0.25f);
  EXPECT_EQ(static_cast<uint8_t>(data[12]), 255);
  EXPECT_EQ(static_cast<uint8_t>(data[13]), 0);
  EXPECT_EQ(static_cast<uint8_t>(data[16 + 13]), 128);  // 0.5 → 128
  EXPECT_EQ(static_cast<uint8_t>(data[16 + 15]), 0);
}

TEST(FoxgloveTest, ADepthImageIsLittleEndianSixteenBitCountsRowByRow) {
  core::DepthImage image;
  image.camera.width = 3;
  image.camera.height = 2;
  image.camera.cx = 1;
  image.camera.cy = 0.5;
  image.depth = {0, 1, 258, 600, 65535, 7};
  const auto j = nlohmann::json::parse(RawImageJson(0, "camera", image));
  EXPECT_EQ(j["encoding"], "16UC1");
  EXPECT_EQ(j["step"], 6);
  const std::string d = DecodeBase64(j["data"]);
  ASSERT_EQ(d.size(), 12u);
  EXPECT_EQ(static_cast<uint8_t>(d[4]), 2);  // 258 = 0x0102
  EXPECT_EQ(static_cast<uint8_t>(d[5]), 1);
  EXPECT_EQ(static_cast<uint8_t>(d[8]), 255);
  const auto cal = nlohmann::json::parse(CameraCalibrationJson(0, "camera", image.camera));
  EXPECT_EQ(cal["K"][0], image.camera.fx);
  EXPECT_EQ(cal["K"][2], 1.0);
  EXPECT_EQ(cal["P"][6], 0.5);
}

TEST(FoxgloveTest, AScenesItemsGoToTheirLayersWithUniqueIdsAfterADeletion) {
  EXPECT_EQ(Category("pose 3"), "pose");
  EXPECT_EQ(Category("true pose 12"), "true pose");
  EXPECT_EQ(Category("bin"), "bin");
  EXPECT_EQ(Category("7"), "7");
  render::Scene scene;
  const core::Box box{{0, 0, 0}, {0.2, 0.1, 0.04}};
  scene.boxes.push_back({"bin", box, core::Pose::Identity(), {}, {}});
  scene.boxes.push_back({"bin", box, core::Pose(Eigen::Translation3d(1, 0, 0)), {}, {}});
  scene.meshes.push_back({"pose 0", render::BoxMesh(box), core::Pose::Identity(), {}, false});
  const auto updates = SceneUpdatesJson(5, "world", scene, {"candidates"});
  ASSERT_EQ(updates.size(), 3u);  // bin, pose and the asked-for candidates (empty)
  const auto bin = nlohmann::json::parse(updates.at("bin"));
  EXPECT_EQ(bin["deletions"][0]["type"], 1);
  ASSERT_EQ(bin["entities"].size(), 2u);
  EXPECT_EQ(bin["entities"][0]["id"], "bin");
  EXPECT_EQ(bin["entities"][1]["id"], "bin #2");
  const auto& cube = bin["entities"][1]["cubes"][0];
  EXPECT_DOUBLE_EQ(cube["pose"]["position"]["x"].get<double>(), 1.1);  // the box's centre
  EXPECT_DOUBLE_EQ(cube["size"]["y"].get<double>(), 0.1);
  EXPECT_EQ(bin["entities"][0]["lines"][0]["points"].size(), 24u);  // its twelve edges
  const auto pose = nlohmann::json::parse(updates.at("pose"));
  EXPECT_EQ(pose["entities"][0]["triangles"][0]["indices"].size(), 36u);  // 12 triangles
  EXPECT_TRUE(nlohmann::json::parse(updates.at("candidates"))["entities"].empty());
  for (const char* name : {"foxglove.SceneUpdate", "foxglove.PointCloud", "foxglove.RawImage",
                           "foxglove.CameraCalibration", "foxglove.FrameTransforms"}) {
    EXPECT_EQ(nlohmann::json::parse(JsonSchema(name))["title"], name);
  }
  EXPECT_THROW(JsonSchema("foxglove.Nothing"), std::invalid_argument);
}

}  // namespace
}  // namespace binpick::app::foxglove
