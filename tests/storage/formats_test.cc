#include "storage/formats.h"

#include <gtest/gtest.h>

namespace binpick::storage {
namespace {

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "no error";
}

TEST(GraspsJson, ParsesOpeningsAndJointAngles) {
  const core::GripperModel gripper;
  const auto grasps = ParseGraspsJson(R"({"format":"binpick-grasps","version":1,"grasps":[
      {"position":[0.1,0.2,0.3],"quaternion":[0,1,0,0],"grasp_opening":0.03},
      {"position":[0,0,0],"quaternion":[2,0,0,0],"finger_joint_angles":[0.5,0.5],"preshape_opening":0.05}]})",
                                      gripper);
  ASSERT_EQ(grasps.size(), 2u);
  EXPECT_TRUE(grasps[0].X_WG.translation().isApprox(Eigen::Vector3d(0.1, 0.2, 0.3)));
  // quaternion (w x y z) = (0 1 0 0): half a turn about x
  EXPECT_TRUE(
      grasps[0].X_WG.linear().isApprox(Eigen::Vector3d(1, -1, -1).asDiagonal().toDenseMatrix()));
  EXPECT_EQ(grasps[0].preshape_opening, gripper.preshape_opening);
  EXPECT_NEAR(grasps[1].grasp_opening, 2 * 0.04 * std::sin(0.5), 1e-12);
  EXPECT_EQ(grasps[1].preshape_opening, 0.05);
  // the file written back parses to the same grasps
  const auto again = ParseGraspsJson(GraspsToJson(grasps), gripper);
  EXPECT_TRUE(again[1].X_WG.isApprox(grasps[1].X_WG));
  EXPECT_EQ(again[1].grasp_opening, grasps[1].grasp_opening);
}

TEST(GraspsJson, ErrorsNameTheGraspAndField) {
  const core::GripperModel g;
  EXPECT_NE(ErrorOf([&] { ParseGraspsJson("[", g); }).find("not valid JSON"), std::string::npos);
  EXPECT_NE(ErrorOf([&] {
              ParseGraspsJson(R"({"format":"binpick-grasps","version":1,"grasps":[
      {"position":[0,0],"quaternion":[1,0,0,0],"grasp_opening":0.01}]})",
                              g);
            }).find("grasps[0].position"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] {
              ParseGraspsJson(R"({"format":"binpick-grasps","version":1,"grasps":[
      {"position":[0,0,0],"quaternion":[0,0,0,0],"grasp_opening":0.01}]})",
                              g);
            }).find("not a rotation"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] {
              ParseGraspsJson(R"({"format":"binpick-grasps","version":1,"grasps":[
      {"position":[0,0,0],"quaternion":[1,0,0,0],"grasp_opening":0.5}]})",
                              g);
            }).find("grasp_opening 0.5"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] {
              ParseGraspsJson(R"({"format":"binpick-grasps","version":1,"grasps":[
      {"position":[0,0,0],"quaternion":[1,0,0,0]}]})",
                              g);
            }).find("needs \"grasp_opening\""),
            std::string::npos);
}

TEST(GraspDatabaseJson, RoundTripIsExactAndErrorsNameTheGrasp) {
  GraspDatabaseFile db;
  db.part = "l_bracket";
  db.gripper = "g";
  db.seed = 7;
  core::GraspRecord r;
  r.X_OG = core::PoseFromPositionQuaternion({0.01, -0.02, 0.1234567890123},
                                            Eigen::Quaterniond(0.3, 0.1, -0.7, 0.2));
  r.finger_joint_angles = {0.25, 0.25};
  r.stability = 3.14159;
  db.grasps = {r, r};
  db.widths = {0.03, 0.02};
  const GraspDatabaseFile back = ParseGraspDatabaseJson(GraspDatabaseToJson(db));
  EXPECT_EQ(back.part, "l_bracket");
  EXPECT_EQ(back.seed, 7u);
  ASSERT_EQ(back.grasps.size(), 2u);
  EXPECT_TRUE(back.grasps[1].X_OG.isApprox(r.X_OG, 1e-15));
  EXPECT_EQ(back.grasps[1].finger_joint_angles, r.finger_joint_angles);
  EXPECT_EQ(back.grasps[1].stability, r.stability);
  EXPECT_EQ(back.widths, db.widths);
  std::string text = GraspDatabaseToJson(db);
  const size_t at = text.rfind("\"quaternion\"");
  text.replace(at, 12, "\"quaternio\"");
  try {
    (void)ParseGraspDatabaseJson(text);
    FAIL() << "a grasp without a quaternion was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("grasps[1]"), std::string::npos) << e.what();
  }
}

TEST(FeatureCsv, RoundTripKeepsEveryValue) {
  FeatureTable t;
  core::SweptVolumeFeatures f;
  f.n = 3;
  f.sum_h = 0.123456789012345;
  f.sum_d = 1e-5;
  f.histogram.assign(25, 0);
  f.histogram[24] = 3;
  t.rows = {f, core::SweptVolumeFeatures{0, 0, 0, std::vector<int>(25, 0), 0, {}}};
  t.labels = {1, -1};
  const FeatureTable back = ParseFeatureCsv(FeatureTableToCsv(t));
  ASSERT_EQ(back.rows.size(), 2u);
  EXPECT_EQ(back.rows[0].sum_h, f.sum_h);
  EXPECT_EQ(back.rows[0].sum_d, f.sum_d);
  EXPECT_EQ(back.rows[0].histogram, f.histogram);
  EXPECT_EQ(back.labels, t.labels);
  EXPECT_EQ(back.layout, t.layout);
}

TEST(FeatureCsv, ErrorsNameLineAndColumn) {
  FeatureTable t;
  t.rows = {core::SweptVolumeFeatures{1, 0.1, 0.1, std::vector<int>(25, 0), 0, {}}};
  t.labels = {1};
  std::string csv = FeatureTableToCsv(t);
  EXPECT_NE(ErrorOf([&] { ParseFeatureCsv("n,sum_h\n1,2\n"); }).find("header needs"),
            std::string::npos);
  std::string wrong_label = csv;
  wrong_label.replace(wrong_label.rfind("success"), 7, "maybe");
  EXPECT_NE(ErrorOf([&] { ParseFeatureCsv(wrong_label); }).find("line 3: label 'maybe'"),
            std::string::npos);
  std::string nan_value = csv;
  nan_value.replace(nan_value.find("\n1,") + 3, 3, "nan");
  EXPECT_NE(ErrorOf([&] { ParseFeatureCsv(nan_value); }).find("column sum_h"), std::string::npos);
  EXPECT_NE(ErrorOf([&] { ParseFeatureCsv(csv + "1,2\n"); }).find("line 4 has 2 cells"),
            std::string::npos);
}

}  // namespace
}  // namespace binpick::storage

namespace binpick::storage {
namespace {
// An input the fuzzer found (feature-csv): a bin count far beyond an int was cast to one.
TEST(FeatureCsvFuzzFindings, BinCountsOutsideAnIntAreErrors) {
  try {
    ParseFeatureCsv(
        "#bins_z=6666666666666666666666666666666666666666666666666666666666666666666666"
        "666666666666666666666661110\nn,sum_h,sum_d,label\n");
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("must be a whole number of bins, 1 to 1000"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(ParseFeatureCsv("#bins_y=2.5\nn,sum_h,sum_d,label\n"), std::invalid_argument);
}

// Another (grasps-json): a number beyond a double escaped as nlohmann's out_of_range.
TEST(FeatureCsvFuzzFindings, AGraspsFileWithANumberBeyondADoubleIsAnInvalidArgument) {
  const std::string text = R"({"format": "binpick-grasps", "version": 1, "grasps": [{"position": )"
                           R"([1.7e57268, 0, 0], "quaternion": [1, 0, 0, 0]}]})";
  EXPECT_THROW(ParseGraspsJson(text, core::GripperModel{}), std::invalid_argument);
  EXPECT_THROW(ParseGraspDatabaseJson(R"({"format": 1e99999})"), std::invalid_argument);
  EXPECT_THROW(core::ParseGripperModelJson(R"({"finger_width": 1e99999})"), std::invalid_argument);
}
}  // namespace
}  // namespace binpick::storage
