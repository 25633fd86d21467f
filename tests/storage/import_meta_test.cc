// The import meta file's parser (storage/import_meta.h): the documented example reads whole,
// and every bad field is one line naming the file and the value.
#include "storage/import_meta.h"

#include <fstream>
#include <sstream>
#include <stdexcept>

#include <gtest/gtest.h>

namespace binpick::storage {
namespace {

std::string Example() {
  std::ifstream in(std::string(BINPICK_TEST_DATA_DIR) + "/import-meta.json");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(ImportMeta, TheDocumentedExampleReadsWhole) {
  const ImportMeta m = ParseImportMeta(Example(), "m.json", core::GripperModel{});
  EXPECT_EQ(m.outcome, Outcome::kFailure);
  EXPECT_EQ(m.label, Label::kFailure);
  EXPECT_EQ(m.source, TrialSource::kReal);
  ASSERT_TRUE(m.grasp);
  EXPECT_NEAR(m.grasp->X_WG.translation().z(), 0.15, 1e-12);
  EXPECT_NEAR(m.grasp->grasp_opening, 0.046, 1e-12);
  ASSERT_TRUE(m.target);
  EXPECT_EQ(m.target->part, "l_bracket");
  EXPECT_FALSE(m.target->mesh);
  EXPECT_NEAR(m.target->X_WO.translation().z(), 0.0185, 1e-12);
  EXPECT_NEAR(m.target->error, 0.002, 1e-12);
  ASSERT_EQ(m.contacts.size(), 1u);
  EXPECT_EQ(m.contacts[0].phase, "approach");
  EXPECT_EQ(m.contacts[0].peak_force, 9.5);
  ASSERT_TRUE(m.pick);
  EXPECT_EQ(m.pick->result, core::PickResult::kDropped);
  EXPECT_EQ(m.pick->lost_phase, core::PickPhase::kLift);
  EXPECT_EQ(m.pick->lost_slip, 0.004);
  // a finger pressed a neighbour with 9.5 N on approach: that comes first in the rule
  EXPECT_EQ(m.pick->cause, core::PickCause::kNeighbourOnApproach) << m.pick->cause_text;
}

TEST(ImportMeta, AnEmptyObjectSetsNothing) {
  const ImportMeta m = ParseImportMeta("{}", "m.json", core::GripperModel{});
  EXPECT_FALSE(m.outcome || m.label || m.source || m.grasp || m.target || m.pick);
  EXPECT_TRUE(m.contacts.empty());
}

TEST(ImportMeta, BadFieldsAreOneLineErrorsNamingTheFile) {
  const auto expect = [](const std::string& text, const std::string& why) {
    try {
      (void)ParseImportMeta(text, "m.json", core::GripperModel{});
      ADD_FAILURE() << "accepted: " << text;
    } catch (const std::invalid_argument& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.rfind("m.json", 0), 0u) << what;
      EXPECT_NE(what.find(why), std::string::npos) << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    }
  };
  expect("{", "is not valid JSON");
  expect("[1]", "must hold a JSON object");
  expect(R"({"outcome": "maybe"})", "outcome must be success, failure or unknown");
  expect(R"({"outcome": 3})", "a field of the wrong type");
  expect(R"({"label": "yes"})", "label must be");
  expect(R"({"source": "dream"})", "source must be");
  expect(R"({"target": {"position": [0, 0]}})", "needs \"position\" [x, y, z]");
  expect(R"({"target": {"position": [0, 0, 0], "quaternion": [1, 0, 0, "a"]}})",
         "a field of the wrong type");
  expect(R"({"target": {"position": [0, 0, 0], "quaternion": [1, 0, 0, 0], "error": -1}})",
         "target error -1.000000 must be a length >= 0");
  expect(R"({"contacts": 4})", "contacts must be a list");
  expect(R"({"contacts": [{"finger": 2}]})", "contact finger 2 must be -1, 0 (the palm) or 1");
  expect(R"({"contacts": [{"phase": "flight"}]})", "contact phase 'flight'");
  expect(R"({"outcome": "failure", "result": "teleported"})", "result 'teleported' must be");
  expect(R"({"outcome": "failure", "result": "success"})",
         "result success contradicts the outcome failure");
  expect(R"({"outcome": "failure", "result": "blocked"})",
         "stop_phase is given exactly when the result is blocked");
  expect(R"({"outcome": "failure", "result": "missed", "lost_phase": "orbit"})",
         "lost_phase must be approach, closing, lift or transfer");
}

}  // namespace
}  // namespace binpick::storage
