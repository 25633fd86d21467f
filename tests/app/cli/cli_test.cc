// Runs the binpick executable as a user would and checks exit codes and outputs.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <span>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "core/discriminator.h"
#include "tests/app/cli/cli_runner.h"
#include "tests/test_dir.h"

namespace {

using binpick::testing::Binpick;
using binpick::testing::CliRun;

class CliTest : public ::testing::Test {
 protected:
  std::string P(const std::string& name) const { return (dir_ / name).string(); }
  binpick::testing::TestDir test_dir_{"binpick_cli_"};
  const std::filesystem::path& dir_ = test_dir_.path();
};

TEST_F(CliTest, HelpOnEverySubcommandExitsZero) {
  for (const char* sub : {"", "features", "train", "evaluate", "synth", "demo", "make-assets",
                          "plan-grasps", "sim-scene", "sim-grasp"}) {
    const CliRun r = Binpick(std::string(sub) + " --help");
    EXPECT_EQ(r.code, 0) << sub;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << sub;
  }
}

// The version comes from project(VERSION) in CMakeLists.txt, in one place.
TEST_F(CliTest, VersionIsTheProjectsVersion) {
  const CliRun r = Binpick("--version");
  EXPECT_EQ(r.code, 0);
  EXPECT_EQ(r.out, std::string("binpick ") + BINPICK_PROJECT_VERSION + "\n");
}

TEST_F(CliTest, UsageErrorsExitTwo) {
  EXPECT_EQ(Binpick("").code, 2);
  EXPECT_EQ(Binpick("frobnicate").code, 2);
  EXPECT_EQ(Binpick("features --grasps g.json").code, 2);            // --cloud missing
  EXPECT_EQ(Binpick("train --kind tree --data d --out m").code, 2);  // bad kind
  const CliRun r =
      Binpick("features --cloud c.pcd --grasps g.json --target-mesh m.stl");  // pose missing
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("target-pose"), std::string::npos);
}

TEST_F(CliTest, FailuresExitOneWithOneLine) {
  const CliRun r = Binpick("features --cloud " + P("missing.pcd") + " --grasps " + P("g.json"));
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, "binpick: error: no such cloud file: " + P("missing.pcd") + "\n");
  std::ofstream(P("bad.bpm")) << "garbage";
  std::ofstream(P("d.csv")) << "n,sum_h,sum_d,label\n";
  const CliRun e = Binpick("evaluate --model " + P("bad.bpm") + " --data " + P("d.csv"));
  EXPECT_EQ(e.code, 1);
  EXPECT_NE(e.err.find("bad magic"), std::string::npos);
}

// --target-precision sets the threshold to the cross-validated operating point; a target no
// threshold reaches, one outside (0, 1] or one without cross-validation writes nothing.
TEST_F(CliTest, TrainSetsTheOperatingPointForATargetPrecision) {
  ASSERT_EQ(Binpick("synth --trials 300 --seed 5 --out " + P("d.csv")).code, 0);
  for (const char* kind : {"svm", "rf", "gbt"}) {
    const std::string model = P(std::string(kind) + "-op.bpm");
    const CliRun t =
        Binpick(std::string("train --kind ") + kind + " --data " + P("d.csv") + " --out " + model +
                " --trees 40 --rounds 40 --cv 5 --target-precision 0.8");
    ASSERT_EQ(t.code, 0) << t.err;
    EXPECT_NE(t.out.find("(set for precision 0.8)"), std::string::npos) << t.out;
    // the cross-validated precision printed at the threshold reaches the target
    const size_t at = t.out.find("cross-validated precision ");
    ASSERT_NE(at, std::string::npos) << t.out;
    EXPECT_GE(std::stod(t.out.substr(at + 26)), 80.0) << t.out;
    std::ifstream in(model, std::ios::binary);
    const std::string bytes(std::istreambuf_iterator<char>(in), {});
    const auto m = binpick::core::DeserializeModel(
        std::span(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()));
    EXPECT_NE(m->threshold(), binpick::core::DefaultThreshold(m->kind())) << kind;
    // evaluate uses the stored threshold: fewer predicted successes than at the default
    const CliRun e = Binpick("evaluate --json --model " + model + " --data " + P("d.csv"));
    ASSERT_EQ(e.code, 0) << e.err;
    const auto j = nlohmann::json::parse(e.out);
    EXPECT_EQ(j["threshold"].get<double>(), m->threshold());
  }
  // every row alike but the label: every threshold lets half the failures through
  std::ofstream flat(P("flat.csv"));
  flat << "# binpick-features v1 bins_y=5 bins_z=5 bin_width_y=0.01 bin_width_z=0.01\n"
       << "n,sum_h,sum_d";
  for (int h = 0; h < 5; ++h) {
    for (int d = 0; d < 5; ++d) flat << ",hist_h" << h << "_d" << d;
  }
  flat << ",label\n";
  for (int i = 0; i < 60; ++i) {
    flat << "4,0.1,0.05,4";
    for (int b = 1; b < 25; ++b) flat << ",0";
    flat << (i % 2 ? ",success\n" : ",failure\n");
  }
  flat.close();
  const CliRun none = Binpick("train --kind svm --data " + P("flat.csv") + " --out " +
                              P("none.bpm") + " --target-precision 0.9");
  EXPECT_EQ(none.code, 1);
  EXPECT_NE(none.err.find("no decision threshold reaches precision 0.9"), std::string::npos)
      << none.err;
  EXPECT_FALSE(std::filesystem::exists(P("none.bpm")));
  const CliRun no_cv = Binpick("train --kind svm --data " + P("d.csv") + " --out " + P("none.bpm") +
                               " --cv 0 --target-precision 0.9");
  EXPECT_EQ(no_cv.code, 1);
  EXPECT_NE(no_cv.err.find("needs cross-validation"), std::string::npos) << no_cv.err;
  for (const char* bad : {"0", "1.5", "-0.2", "x"}) {
    const CliRun b = Binpick("train --kind svm --data " + P("d.csv") + " --out " + P("none.bpm") +
                             " --target-precision " + bad);
    EXPECT_EQ(b.code, 2) << bad;
    EXPECT_NE(b.err.find("--target-precision"), std::string::npos) << bad << ": " << b.err;
  }
  EXPECT_FALSE(std::filesystem::exists(P("none.bpm")));
}

// What train cannot do is one line and exit 1, nothing written: more folds than the smaller
// class, counts that are negative or fractional, negative sums, more features per split than
// there are features.
TEST_F(CliTest, TrainRefusesWhatItCannotDoInOneLine) {
  ASSERT_EQ(Binpick("synth --trials 12 --seed 2 --out " + P("few.csv")).code, 0);
  const CliRun folds =
      Binpick("train --kind svm --data " + P("few.csv") + " --out " + P("x.bpm") + " --cv 11");
  EXPECT_EQ(folds.code, 1);
  EXPECT_NE(folds.err.find("--cv 11"), std::string::npos) << folds.err;
  EXPECT_EQ(
      Binpick("train --kind svm --data " + P("few.csv") + " --out " + P("x.bpm") + " --cv 1").code,
      1);
  std::vector<std::string> lines;  // the layout comment, the header, then the rows
  {
    std::ifstream in(P("few.csv"));
    for (std::string l; std::getline(in, l);) lines.push_back(l);
  }
  ASSERT_GE(lines.size(), 3u);
  const std::string row = lines[2];
  auto with = [&](const std::string& name, const std::string& first_row) {
    std::ofstream out(P(name));
    for (size_t i = 0; i < lines.size(); ++i) out << (i == 2 ? first_row : lines[i]) << "\n";
  };
  const std::string tail = row.substr(row.find(','));  // the row after its n
  with("negative.csv", "-3" + tail);
  with("fraction.csv", "2.5" + tail);
  const size_t h = row.find(',') + 1, d = row.find(',', h);
  with("sum.csv", row.substr(0, h) + "-0.1" + row.substr(d));
  for (const char* bad : {"negative.csv", "fraction.csv", "sum.csv"}) {
    const CliRun r =
        Binpick(std::string("train --kind rf --data ") + P(bad) + " --out " + P("x.bpm"));
    EXPECT_EQ(r.code, 1) << bad;
    EXPECT_NE(r.err.find("line 3"), std::string::npos) << bad << ": " << r.err;
  }
  const CliRun split = Binpick("train --kind rf --data " + P("few.csv") + " --out " + P("x.bpm") +
                               " --cv 0 --features-per-split 26");
  EXPECT_EQ(split.code, 1);
  EXPECT_NE(split.err.find("--features-per-split 26"), std::string::npos) << split.err;
  EXPECT_FALSE(std::filesystem::exists(P("x.bpm")));
}

TEST_F(CliTest, SynthTrainEvaluateFeatures) {
  const CliRun s =
      Binpick("synth --trials 120 --seed 3 --out " + P("d.csv") + " --scene-dir " + P("scene"));
  ASSERT_EQ(s.code, 0) << s.err;
  for (const char* kind : {"svm", "rf"}) {
    const std::string model = P(std::string(kind) + ".bpm");
    const CliRun t = Binpick(std::string("train --kind ") + kind + " --data " + P("d.csv") +
                             " --out " + model + " --trees 50 --cv 4");
    ASSERT_EQ(t.code, 0) << t.err;
    EXPECT_NE(t.out.find("4-fold cross-validation"), std::string::npos);
    const CliRun e = Binpick("evaluate --json --cv 3 --model " + model + " --data " + P("d.csv"));
    ASSERT_EQ(e.code, 0) << e.err;
    const auto j = nlohmann::json::parse(e.out);
    EXPECT_EQ(j["kind"], kind);
    EXPECT_EQ(j["samples"], 120);
    const auto& cm = j["confusion"];
    EXPECT_EQ(cm["succeeded_identified_success"].template get<int>() +
                  cm["succeeded_identified_failure"].template get<int>() +
                  cm["failed_identified_success"].template get<int>() +
                  cm["failed_identified_failure"].template get<int>(),
              120);
    EXPECT_EQ(j["cross_validation"]["folds"], 3);
  }
  // the same seed gives the same model file
  ASSERT_EQ(
      Binpick("train --kind rf --trees 50 --data " + P("d.csv") + " --out " + P("rf2.bpm")).code,
      0);
  ASSERT_EQ(
      Binpick("train --kind rf --trees 50 --data " + P("d.csv") + " --out " + P("rf3.bpm")).code,
      0);
  std::ifstream a(P("rf2.bpm"), std::ios::binary);
  std::ifstream b(P("rf3.bpm"), std::ios::binary);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(a), {}),
            std::string(std::istreambuf_iterator<char>(b), {}));

  std::ifstream pose_file(P("scene/target_pose.txt"));
  std::string pose;
  pose_file >> pose;
  const CliRun f = Binpick("features --json --cloud " + P("scene/cloud.pcd") + " --grasps " +
                           P("scene/grasps.json") + " --target-mesh " + P("scene/target.stl") +
                           " --target-pose " + pose);
  ASSERT_EQ(f.code, 0) << f.err;
  const auto j = nlohmann::json::parse(f.out);
  ASSERT_EQ(j["grasps"].size(), 1u);
  const auto& g = j["grasps"][0];
  int total = 0;
  for (const auto& row : g["histogram"]) {
    for (const auto& c : row) total += c.template get<int>();
  }
  EXPECT_EQ(total, g["n"].template get<int>());
  // without the target its points count too
  const CliRun no_target = Binpick("features --json --cloud " + P("scene/cloud.pcd") +
                                   " --grasps " + P("scene/grasps.json"));
  ASSERT_EQ(no_target.code, 0);
  EXPECT_EQ(nlohmann::json::parse(no_target.out)["grasps"][0]["n"].template get<int>(),
            g["n"].template get<int>() + g["removed_as_target"].template get<int>());
}

}  // namespace
