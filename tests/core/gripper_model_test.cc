#include "core/gripper_model.h"

#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

namespace binpick::core {
namespace {

std::string ReadAsset(const std::string& name) {
  std::ifstream in(std::string(BINPICK_ASSETS_DIR) + "/" + name);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(GripperModel, AssetFileMatchesTheDocumentedDefaults) {
  const GripperModel g = ParseGripperModelJson(ReadAsset("grippers/hironx.json"));
  const GripperModel d;
  EXPECT_EQ(g.finger_width, d.finger_width);
  EXPECT_EQ(g.finger_thickness, d.finger_thickness);
  EXPECT_EQ(g.finger_length, d.finger_length);
  EXPECT_EQ(g.preshape_opening, d.preshape_opening);
  EXPECT_EQ(g.approach_distance, d.approach_distance);
  EXPECT_EQ(g.margin, 0.002);
  EXPECT_EQ(g.tip_z(), d.tip_z());
}

TEST(GripperModel, JsonRoundTrip) {
  GripperModel g;
  g.finger_length = 0.05;
  g.margin = 0.003;
  const GripperModel h = ParseGripperModelJson(GripperModelToJson(g));
  EXPECT_EQ(h.finger_length, 0.05);
  EXPECT_EQ(h.margin, 0.003);
}

TEST(GripperModel, OpeningFromJointAngles) {
  GripperModel g;
  EXPECT_NEAR(g.OpeningFromJointAngles(std::vector<double>{0.5, 0.5}), 2 * 0.04 * std::sin(0.5),
              1e-15);
  EXPECT_THROW(g.OpeningFromJointAngles(std::vector<double>{0.5}), std::invalid_argument);
  EXPECT_THROW(g.OpeningFromJointAngles(std::vector<double>{0.5, 1.5}), std::invalid_argument);
}

TEST(GripperModel, BadFilesNameTheProblem) {
  auto error = [](const std::string& text) {
    try {
      ParseGripperModelJson(text);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error("{").find("not valid JSON"), std::string::npos);
  EXPECT_NE(error(R"({"format":"x","version":1})").find("format"), std::string::npos);
  EXPECT_NE(error(R"({"format":"binpick-gripper","version":7})").find("version 7"),
            std::string::npos);
  EXPECT_NE(error(R"({"format":"binpick-gripper","version":1,"finger":{"width":-1}})")
                .find("finger.width"),
            std::string::npos);
  EXPECT_NE(error(R"({"format":"binpick-gripper","version":1,"margin":"big"})").find("margin"),
            std::string::npos);
  EXPECT_NE(error(R"({"format":"binpick-gripper","version":1,"preshape_opening":0.5})")
                .find("preshape_opening"),
            std::string::npos);
}

}  // namespace
}  // namespace binpick::core
