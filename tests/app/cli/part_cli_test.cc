// binpick part new and part check, run as a new user would: a CAD export in millimetres made
// into a part that check and collect accept, a PLY mesh named by the part file's mesh field,
// and each mistake refused in one line with nothing written.
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/file_io.h"
#include "core/part_model.h"
#include "storage/cloud_io.h"
#include "storage/store.h"
#include "tests/app/cli/cli_runner.h"
#include "tests/test_dir.h"

namespace {

namespace fs = std::filesystem;
using binpick::testing::Binpick;
using binpick::testing::CliRun;

class PartCliTest : public ::testing::Test {
 protected:
  std::string P(const std::string& name) const { return (dir_ / name).string(); }
  // the L-bracket's mesh as a CAD tool exports it: millimetres, its origin at a corner
  std::string BracketInMillimetres() {
    binpick::core::TriangleMesh mesh = binpick::core::MakeBuiltInPart("l_bracket").mesh;
    for (Eigen::Vector3d& v : mesh.vertices) v = 1000 * v + Eigen::Vector3d(30, 15, 20);
    EXPECT_TRUE(binpick::storage::WriteMeshStl(P("bracket_mm.stl"), mesh));
    return P("bracket_mm.stl");
  }
  static nlohmann::json ReadJson(const std::string& file) {
    return nlohmann::json::parse(binpick::core::ReadTextFile(file).value());
  }
  static void WriteJson(const std::string& file, const nlohmann::json& j) {
    ASSERT_TRUE(binpick::core::WriteTextFileAtomic(file, j.dump(2)));
  }
  static void ExpectOneLine(const CliRun& r, const std::string& names) {
    EXPECT_EQ(r.code, 1) << r.out << r.err;
    EXPECT_NE(r.err.find(names), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
  binpick::testing::TestDir test_dir_{"binpick_partcli_"};
  const fs::path& dir_ = test_dir_.path();
};

TEST_F(PartCliTest, AMeshInMillimetresBecomesAPartThatCheckAndCollectAccept) {
  const std::string mesh = BracketInMillimetres();
  const CliRun made = Binpick("part new " + mesh + " --name my_bracket --units mm --out " +
                              P("parts") + " --no-picture --grasps 300");
  ASSERT_EQ(made.code, 0) << made.out << made.err;
  EXPECT_NE(made.out.find("O moved to the centre of volume"), std::string::npos) << made.out;
  EXPECT_NE(made.out.find("symmetry: none"), std::string::npos) << made.out;
  EXPECT_NE(made.out.find("mass 59.6 g"), std::string::npos) << made.out;  // 22.08 cm³ of Al
  for (const char* f : {"my_bracket.json", "my_bracket.stl", "my_bracket.grasps.json"}) {
    EXPECT_TRUE(fs::exists(dir_ / "parts" / f)) << f;
  }
  const nlohmann::json part = ReadJson(P("parts/my_bracket.json"));
  EXPECT_EQ(part["name"], "my_bracket");
  EXPECT_EQ(part["units"], "m");
  EXPECT_FALSE(part.contains("symmetry_axis"));
  EXPECT_NEAR(part["mass"].get<double>(), 0.0596, 0.002);
  const CliRun checked = Binpick("part check " + P("parts/my_bracket.json"));
  EXPECT_EQ(checked.code, 0) << checked.out << checked.err;
  EXPECT_NE(checked.out.find("no errors"), std::string::npos) << checked.out;
  // the part is picked by path, and the store keeps it under its name
  const CliRun collected = Binpick("collect " + P("s.db") + " --trials 2 --fresh-pile --seed 3 " +
                                   "--workers 1 --part-type " + P("parts/my_bracket.json"));
  ASSERT_EQ(collected.code, 0) << collected.err;
  auto store =
      binpick::storage::Store::Open(P("s.db"), binpick::storage::Store::Mode::kOpenExisting);
  ASSERT_TRUE(store);
  const auto part_id = store.value()->FindPart("my_bracket");
  ASSERT_TRUE(part_id);
  EXPECT_EQ(store.value()->TrialCount(), 2);
  ASSERT_TRUE(store.value()->PartModelJson(*part_id));
  std::optional<int64_t> executed;
  for (int64_t id : {1, 2}) {
    if (store.value()->LoadTrial(id, false)->status == binpick::storage::TrialStatus::kExecuted)
      executed = id;
  }
  ASSERT_TRUE(executed) << collected.out;
  // with the part file gone and the source tree's assets hidden, everything that reads the
  // store still has the part: its mesh, pieces and symmetry are in the store
  fs::rename(dir_ / "parts", dir_ / "gone");
  fs::create_directories(dir_ / "no-assets");
  ::setenv("BINPICK_ASSETS", P("no-assets").c_str(), 1);
  const CliRun replayed =
      Binpick("replay " + P("s.db") + " " + std::to_string(*executed) + " --json");
  const CliRun failures = Binpick("failures " + P("s.db") + " --json");
  const CliRun report = Binpick("report " + P("s.db") + " --out " + P("rep") + " --gallery 2");
  const CliRun copied = Binpick("copy " + P("s.db") + " " + P("copy.db"));
  ::unsetenv("BINPICK_ASSETS");
  EXPECT_EQ(replayed.code, 0) << replayed.err;
  EXPECT_EQ(failures.code, 0) << failures.err;
  EXPECT_EQ(report.code, 0) << report.err;
  EXPECT_TRUE(fs::exists(dir_ / "rep" / "index.html"));
  EXPECT_EQ(copied.code, 0) << copied.err;
  // a report that fails leaves no folder behind
  ExpectOneLine(Binpick("report " + P("s.db") + " --out " + P("bad") + " --model 99"),
                "no model 99");
  EXPECT_FALSE(fs::exists(dir_ / "bad"));
  auto copy =
      binpick::storage::Store::Open(P("copy.db"), binpick::storage::Store::Mode::kOpenExisting);
  ASSERT_TRUE(copy);
  EXPECT_EQ(copy.value()->PartModelJson(*part_id), store.value()->PartModelJson(*part_id));
}

TEST_F(PartCliTest, APlyMeshNamedByTheMeshFieldIsReadAndStoredAsPly) {
  ASSERT_EQ(Binpick("part new " + BracketInMillimetres() + " --name plyx --units mm --out " +
                    P("p") + " --no-picture")
                .code,
            0);
  // the same mesh as an ASCII PLY under another name, and the part file pointing at it
  const binpick::core::TriangleMesh mesh = binpick::storage::ReadMesh(P("p/plyx.stl")).value();
  {
    std::ofstream ply(P("p/another_name.ply"));
    ply << "ply\nformat ascii 1.0\nelement vertex " << mesh.vertices.size()
        << "\nproperty float x\nproperty float y\nproperty float z\nelement face "
        << mesh.faces.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
    for (const Eigen::Vector3d& v : mesh.vertices)
      ply << v.x() << " " << v.y() << " " << v.z() << "\n";
    for (const Eigen::Vector3i& f : mesh.faces)
      ply << "3 " << f[0] << " " << f[1] << " " << f[2] << "\n";
  }
  fs::remove(P("p/plyx.stl"));
  nlohmann::json part = ReadJson(P("p/plyx.json"));
  part["mesh"] = "another_name.ply";
  WriteJson(P("p/plyx.json"), part);
  const CliRun checked = Binpick("part check " + P("p/plyx.json"));
  EXPECT_EQ(checked.code, 0) << checked.out << checked.err;
  EXPECT_NE(checked.out.find("mesh another_name.ply"), std::string::npos) << checked.out;
  const CliRun collected = Binpick("collect " + P("ply.db") + " --trials 1 --fresh-pile --seed 3 " +
                                   "--workers 1 --part-type " + P("p/plyx.json"));
  ASSERT_EQ(collected.code, 0) << collected.err;
  auto store =
      binpick::storage::Store::Open(P("ply.db"), binpick::storage::Store::Mode::kOpenExisting);
  ASSERT_TRUE(store);
  const auto id = store.value()->FindPart("plyx");
  ASSERT_TRUE(id);
  EXPECT_EQ(store.value()->PartMesh(*id)->first, "ply");
}

TEST_F(PartCliTest, EachMistakeIsOneLineAndNothingIsWritten) {
  const std::string mesh = BracketInMillimetres();
  // millimetres taken for metres
  const CliRun metres =
      Binpick("part new " + mesh + " --name big --out " + P("big") + " --no-picture");
  ExpectOneLine(metres, "errors above; nothing written");
  EXPECT_NE(metres.out.find("it looks like millimetres (binpick part new --units mm)"),
            std::string::npos)
      << metres.out;
  EXPECT_FALSE(fs::exists(P("big")));
  ExpectOneLine(Binpick("part new " + mesh + " --name 'a b' --units mm"), "--name 'a b'");
  ExpectOneLine(Binpick("part new " + P("missing.stl") + " --name m --units mm --out " + P("m")),
                "missing.stl");
  ASSERT_EQ(
      Binpick("part new " + mesh + " --name ok --units mm --out " + P("ok") + " --no-picture").code,
      0);
  ExpectOneLine(Binpick("part new " + mesh + " --name ok --units mm --out " + P("ok")),
                "exists already (--force replaces it)");
  // a part file in millimetres
  nlohmann::json part = ReadJson(P("ok/ok.json"));
  part["units"] = "mm";
  WriteJson(P("ok/mm.json"), part);
  const CliRun mm = Binpick("part check " + P("ok/mm.json"));
  EXPECT_EQ(mm.code, 1);
  EXPECT_NE(mm.out.find("part field 'units' is 'mm'"), std::string::npos) << mm.out;
  // a name that is not the file's stem, and a grasp database planned for another name
  part["units"] = "m";
  part["name"] = "of_ok";
  WriteJson(P("ok/ok.json"), part);
  const CliRun renamed = Binpick("part check " + P("ok/ok.json"));
  EXPECT_EQ(renamed.code, 1) << renamed.out;
  EXPECT_NE(renamed.out.find("warning: name 'of_ok' is not the file's stem 'ok'"),
            std::string::npos)
      << renamed.out;
  EXPECT_NE(renamed.out.find("was planned for part 'ok', not 'of_ok'"), std::string::npos)
      << renamed.out;
  // a wrong symmetry axis
  part["name"] = "ok";
  part["symmetry_axis"] = {1, 0, 0};
  WriteJson(P("ok/ok.json"), part);
  const CliRun axis = Binpick("part check " + P("ok/ok.json"));
  EXPECT_EQ(axis.code, 1);
  EXPECT_NE(axis.out.find("error: symmetry_axis (1.000, 0.000, 0.000) does not map the mesh"),
            std::string::npos)
      << axis.out;
}

}  // namespace
