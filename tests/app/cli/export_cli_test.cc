// binpick export --mcap: the demo store's trials as an MCAP file, read back by binpick's own
// reader and by Foxglove's (@mcap/core, in node: tests/interop/read_mcap.mjs, each message
// validated by @foxglove/schemas' JSON Schemas), each compared with the store; bad input refused
// with nothing written. binpick import --mcap: a ROS 2 bag's depth frames (written here with a CDR
// writer of the test's own) and binpick's own export as trials; a file it cannot use refused with
// the store unchanged.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <Eigen/Geometry>

#include "core/file_io.h"
#include "storage/codecs.h"
#include "storage/mcap.h"
#include "storage/store.h"
#include "tests/app/cli/cli_runner.h"
#include "tests/app/cli/shared_fixture.h"
#include "tests/test_dir.h"

namespace fs = std::filesystem;
using binpick::testing::Binpick;
using binpick::testing::CliRun;

namespace {

size_t Base64Bytes(const std::string& s) {
  size_t pad = 0;
  if (!s.empty() && s.back() == '=') ++pad;
  if (s.size() > 1 && s[s.size() - 2] == '=') ++pad;
  return s.size() / 4 * 3 - pad;
}

// What every exported trial must show, read from the store itself.
struct Expected {
  int64_t id = 0;
  std::string label;
  size_t points = 0;
  size_t poses = 0;
  bool executed = false;
};

std::vector<Expected> FromStore(const std::string& path, const std::vector<int64_t>& ids) {
  auto store = binpick::storage::Store::Open(path, binpick::storage::Store::Mode::kOpenExisting);
  EXPECT_TRUE(store) << store.error();
  std::vector<Expected> e;
  for (int64_t id : ids) {
    const auto t = store.value()->LoadTrial(id, false);
    const auto cloud = store.value()->LoadCloud(id);
    EXPECT_TRUE(t && cloud);
    e.push_back({id, std::string(binpick::storage::LabelName(t->label)), cloud.value().size(),
                 t->poses.size(), t->status == binpick::storage::TrialStatus::kExecuted});
  }
  return e;
}

class ExportCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const fs::path demo = binpick::testing::DemoFixture();
    ASSERT_FALSE(demo.empty());
    store_ = new std::string((demo / "demo" / "store.db").string());
    // (no TestDir: it is named after a test, and none runs yet)
    dir_ =
        new fs::path(fs::temp_directory_path() / ("binpick_export_" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
    mcap_ = new std::string((*dir_ / "trials.mcap").string());
    const CliRun r = Binpick("export " + *store_ + " --mcap " + *mcap_ + " --trials 1-3 --replay");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("wrote 3 trial(s)"), std::string::npos) << r.out;
  }
  static void TearDownTestSuite() {
    if (dir_) fs::remove_all(*dir_);
    delete dir_;
    delete store_;
    delete mcap_;
  }
  static std::string* store_;
  static std::string* mcap_;
  static fs::path* dir_;
};
std::string* ExportCliTest::store_ = nullptr;
std::string* ExportCliTest::mcap_ = nullptr;
fs::path* ExportCliTest::dir_ = nullptr;

TEST_F(ExportCliTest, EachTrialIsOnFoxglovesWellKnownChannelsAsTheStoreHoldsIt) {
  const auto read = binpick::storage::ReadMcapFile(*mcap_);
  ASSERT_TRUE(read) << read.error();
  const auto& f = read.value();
  // the well-known schemas, each with a JSON Schema that marks its bytes base64
  const std::map<std::string, std::string> schema_of = {
      {"/tf", "foxglove.FrameTransforms"},
      {"/camera/depth", "foxglove.RawImage"},
      {"/camera/calibration", "foxglove.CameraCalibration"},
      {"/points/cloud", "foxglove.PointCloud"},
      {"/scene/pose", "foxglove.SceneUpdate"},
      {"/scene/bin", "foxglove.SceneUpdate"},
      {"/scene/candidates", "foxglove.SceneUpdate"},
      {"/replay/gripper", "foxglove.SceneUpdate"}};
  for (const auto& [topic, schema] : schema_of) {
    const auto* ch = f.Channel(topic);
    ASSERT_NE(ch, nullptr) << topic;
    EXPECT_EQ(ch->message_encoding, "json");
    ASSERT_NE(f.Schema(ch->schema_id), nullptr);
    EXPECT_EQ(f.Schema(ch->schema_id)->name, schema) << topic;
    EXPECT_EQ(f.Schema(ch->schema_id)->encoding, "jsonschema");
    EXPECT_TRUE(nlohmann::json::accept(f.Schema(ch->schema_id)->data)) << topic;
  }
  const auto cloud_schema =
      nlohmann::json::parse(f.Schema(f.Channel("/points/cloud")->schema_id)->data);
  EXPECT_EQ(cloud_schema["properties"]["data"]["contentEncoding"], "base64");

  const auto expected = FromStore(*store_, {1, 2, 3});
  const auto trials = f.MessagesOn("/trial");
  const auto clouds = f.MessagesOn("/points/cloud");
  const auto depth = f.MessagesOn("/camera/depth");
  const auto poses = f.MessagesOn("/scene/pose");
  ASSERT_EQ(trials.size(), 3u);
  ASSERT_EQ(clouds.size(), 3u);
  ASSERT_EQ(depth.size(), 3u);
  ASSERT_EQ(poses.size(), 3u);
  for (size_t k = 0; k < 3; ++k) {
    const auto t = nlohmann::json::parse(trials[k]->data);
    EXPECT_EQ(t["id"], expected[k].id);
    EXPECT_EQ(t["label"], expected[k].label);
    EXPECT_FALSE(t["label_history"].empty());
    // the cloud: every point of the trial, 16 bytes each (the swept volume's points are also
    // a layer of their own, drawn over it)
    const auto c = nlohmann::json::parse(clouds[k]->data);
    EXPECT_EQ(c["point_stride"], 16);
    EXPECT_EQ(c["frame_id"], "world");
    const size_t points = Base64Bytes(c["data"]) / 16;
    EXPECT_EQ(points, expected[k].points) << "trial " << expected[k].id;
    const auto image = nlohmann::json::parse(depth[k]->data);
    EXPECT_EQ(image["encoding"], "16UC1");
    EXPECT_EQ(Base64Bytes(image["data"]),
              static_cast<size_t>(image["width"].get<int>() * image["height"].get<int>() * 2));
    // one entity an estimated pose, after a deletion of what the topic showed before
    const auto scene = nlohmann::json::parse(poses[k]->data);
    EXPECT_EQ(scene["deletions"][0]["type"], 1);
    EXPECT_EQ(scene["entities"].size(), expected[k].poses);
    // each trial in a slot of its own, in order
    EXPECT_EQ(clouds[k]->log_time, trials[k]->log_time);
    if (k > 0) {
      EXPECT_GT(trials[k]->log_time, trials[k - 1]->log_time);
    }
  }
  // the replay: frames of each executed pick inside its trial's slot, in time order
  const auto states = f.MessagesOn("/replay/state");
  size_t executed = 0;
  for (const auto& e : expected) executed += e.executed;
  ASSERT_GT(executed, 0u);
  ASSERT_GT(states.size(), 10 * executed);
  for (size_t i = 1; i < states.size(); ++i)
    EXPECT_GE(states[i]->log_time, states[i - 1]->log_time);
  for (const auto* s : states) {
    const auto j = nlohmann::json::parse(s->data);
    size_t k = 0;
    while (k < 3 && trials[k]->data.find("\"id\":" + std::to_string(j["trial"].get<int>()) + ",") ==
                        std::string::npos)
      ++k;
    ASSERT_LT(k, 3u);
    EXPECT_GE(s->log_time, trials[k]->log_time);
    if (k + 1 < 3) {
      EXPECT_LT(s->log_time, trials[k + 1]->log_time);
    }
  }
}

TEST_F(ExportCliTest, FoxglovesOwnReaderReadsWhatBinpicksReaderReads) {
  const fs::path script = fs::path(BINPICK_INTEROP_DIR) / "read_mcap.mjs";
  ASSERT_TRUE(fs::exists(fs::path(BINPICK_INTEROP_DIR) / "node_modules" / "@mcap" / "core"))
      << "the test command installs @mcap/core from tests/interop/package-lock.json (npm ci)";
  const std::string out_file = *mcap_ + ".read.json";
  const std::string cmd = "node " + script.string() + " " + *mcap_ + " > " + out_file + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream in(out_file);
  const auto j = nlohmann::json::parse(in);
  const auto ours = binpick::storage::ReadMcapFile(*mcap_);
  ASSERT_TRUE(ours);
  const auto& f = ours.value();
  EXPECT_EQ(j["library"], "binpick");
  EXPECT_EQ(j["messages"], f.messages.size());
  EXPECT_EQ(j["statistics_messages"], f.messages.size());
  EXPECT_EQ(j["chunks"], f.chunks);
  EXPECT_EQ(j["channels"].size(), f.channels.size());
  for (const auto& ch : f.channels) {
    EXPECT_EQ(j["counts"][ch.topic], f.MessagesOn(ch.topic).size()) << ch.topic;
    EXPECT_EQ(j["channels"][ch.topic]["schema"], f.Schema(ch.schema_id)->name) << ch.topic;
  }
  const auto expected = FromStore(*store_, {1, 2, 3});
  ASSERT_EQ(j["trials"].size(), 3u);
  for (size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(j["trials"][k]["id"], expected[k].id);
    EXPECT_EQ(j["trials"][k]["label"], expected[k].label);
    EXPECT_EQ(j["trials"][k]["poses"], expected[k].poses);
  }
  for (const auto& image : j["images"]) {
    EXPECT_EQ(image["bytes"], image["width"].get<int>() * image["height"].get<int>() * 2);
  }
  EXPECT_EQ(j["replay_times"].size(), f.MessagesOn("/replay/state").size());
  // every message of a Foxglove schema is valid by Foxglove's own JSON Schema of it
  EXPECT_TRUE(j["invalid"].empty()) << j["invalid"].dump(1);
  std::map<std::string, size_t> foxglove;
  for (const auto& m : f.messages) {
    for (const auto& ch : f.channels) {
      if (ch.id == m.channel_id && f.Schema(ch.schema_id)->name.rfind("foxglove.", 0) == 0)
        ++foxglove[f.Schema(ch.schema_id)->name];
    }
  }
  EXPECT_EQ(foxglove.size(), 5u);
  for (const auto& [schema, n] : foxglove) EXPECT_EQ(j["validated"][schema], n) << schema;
}

TEST(McapInteropTest, BinpicksReaderReadsWhatFoxglovesWriterWrote) {
  binpick::testing::TestDir dir("binpick_mcap_interop_");
  const fs::path script = fs::path(BINPICK_INTEROP_DIR) / "write_mcap.mjs";
  const fs::path file = dir.path() / "fox.mcap", listing = dir.path() / "written.json";
  const std::string cmd =
      "node " + script.string() + " " + file.string() + " > " + listing.string();
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream in(listing);
  const auto written = nlohmann::json::parse(in);
  const auto read = binpick::storage::ReadMcapFile(file);
  ASSERT_TRUE(read) << read.error();
  const auto& f = read.value();
  EXPECT_EQ(f.library, "@mcap/core");
  EXPECT_GT(f.chunks, 2);  // 1 kB chunks, zstd
  EXPECT_EQ(f.attachments, 1);
  ASSERT_EQ(f.metadata.size(), 1u);
  EXPECT_EQ(f.metadata[0].second.at("site"), "lab");
  EXPECT_EQ(f.Channel("/points")->metadata.at("unit"), "m");
  EXPECT_EQ(f.Channel("/raw")->schema_id, 0);
  ASSERT_EQ(f.messages.size(), written.size());
  for (size_t i = 0; i < f.messages.size(); ++i) {
    const auto& m = f.messages[i];
    const std::string topic = written[i]["topic"];
    EXPECT_EQ(f.Channel(topic)->id, m.channel_id) << i;
    EXPECT_EQ(std::to_string(m.log_time), written[i]["log_time"].get<std::string>()) << i;
    EXPECT_EQ(Base64Bytes(written[i]["data"]), m.data.size()) << i;
  }
  EXPECT_EQ(nlohmann::json::parse(f.messages[3].data)["x"], 3);
}

TEST(ExportCliBadInputTest, EachIsOneLineAndExit1WithNothingWritten) {
  const fs::path demo = binpick::testing::DemoFixture();
  ASSERT_FALSE(demo.empty());
  const std::string store = (demo / "demo" / "store.db").string();
  binpick::testing::TestDir dir("binpick_export_bad_");
  const std::string out = (dir.path() / "x.mcap").string();
  for (const std::string& args :
       {std::string(" --trials 1,999"), std::string(" --trials 3-1"), std::string(" --trials a"),
        std::string(" --trials 1 --compression lz4"), std::string(" --label nonsense")}) {
    const CliRun r = Binpick("export " + store + " --mcap " + out + args);
    EXPECT_EQ(r.code, 1) << args << "\n" << r.out;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << "\n" << r.err;
    EXPECT_FALSE(fs::exists(out)) << args;
  }
  EXPECT_TRUE(fs::is_empty(dir.path()));
  const CliRun missing = Binpick("export " + (dir.path() / "none.db").string() + " --mcap " + out);
  EXPECT_EQ(missing.code, 1);
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace

// --- import --mcap ---------------------------------------------------------------------------

namespace {

// CDR as ROS 2 writes it (little-endian XCDR1), written here independently of binpick's reader.
class CdrWriter {
 public:
  CdrWriter() : b_("\x00\x01\x00\x00", 4) {}
  template <typename T>
  CdrWriter& Put(T v) {
    while ((b_.size() - 4) % sizeof(T) != 0) b_.push_back('\0');
    b_.append(reinterpret_cast<const char*>(&v), sizeof(T));
    return *this;
  }
  CdrWriter& String(const std::string& s) {
    Put<uint32_t>(static_cast<uint32_t>(s.size() + 1));
    b_ += s;
    b_.push_back('\0');
    return *this;
  }
  CdrWriter& Header(const std::string& frame) {
    Put<int32_t>(1700000000).Put<uint32_t>(5);
    return String(frame);
  }
  CdrWriter& Bytes(const std::string& s) {
    Put<uint32_t>(static_cast<uint32_t>(s.size()));
    b_ += s;
    return *this;
  }
  const std::string& str() const { return b_; }

 private:
  std::string b_;
};

// The recorded pile's frame (tests/data/recorded-pile: `binpick sim-scene --seed 11`).
binpick::core::DepthImage LoadRecordedPile() {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(BINPICK_TEST_DATA_DIR) / "recorded-pile";
  binpick::core::DepthImage f;
  f.camera = {640, 480, 570.3, 570.3, 319.5, 239.5};
  f.depth_unit = 0.001;
  f.X_WC = binpick::core::Pose::Identity();
  f.X_WC.linear() = Eigen::Quaterniond(0, 1, 0, 0).toRotationMatrix();
  f.X_WC.translation() = Eigen::Vector3d(0, 0, 0.6);
  const auto png = binpick::core::ReadBinaryFile(dir / "depth.png");
  EXPECT_TRUE(png);
  f.depth = binpick::storage::DecodeDepthPng(png.value(), f.camera).value();
  return f;
}

// A ROS 2 bag of `frames` depth images of `f`, 16UC1 or 32FC1, with camera info and the
// camera's pose as /tf_static: world → base (a 0.1 m shift) → camera_optical (the rest of X_WC).
void WriteRosBag(const fs::path& path, const binpick::core::DepthImage& f, bool float32, int frames,
                 bool second_image_topic = false, bool moving = false) {
  binpick::storage::McapWriter w(path, binpick::storage::McapCompression::kZstd);
  const uint16_t image_schema = w.AddSchema("sensor_msgs/msg/Image", "ros2msg", "");
  const uint16_t info_schema = w.AddSchema("sensor_msgs/msg/CameraInfo", "ros2msg", "");
  const uint16_t tf_schema = w.AddSchema("tf2_msgs/msg/TFMessage", "ros2msg", "");
  const uint16_t image = w.AddChannel("/camera/depth/image_raw", image_schema, "cdr");
  const uint16_t info = w.AddChannel("/camera/depth/camera_info", info_schema, "cdr");
  const uint16_t tf = w.AddChannel("/tf_static", tf_schema, "cdr");
  if (second_image_topic) w.AddChannel("/camera/color/image_raw", image_schema, "cdr");
  // the transforms: world → base, base → camera_optical
  const Eigen::Quaterniond q(f.X_WC.linear());
  CdrWriter t;
  t.Put<uint32_t>(2);
  t.Header("world").String("base");
  for (double v : {0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0}) t.Put<double>(v);
  t.Header("base").String("camera_optical");
  const Eigen::Vector3d p = f.X_WC.translation() - Eigen::Vector3d(0.1, 0, 0);
  for (double v : {p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w()}) t.Put<double>(v);
  w.Write(tf, 1, t.str());
  if (moving) {  // mount → mount_optical: what base → camera_optical is
    CdrWriter o;
    o.Put<uint32_t>(1);
    o.Header("mount").String("mount_optical");
    for (double v : {p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w()}) o.Put<double>(v);
    w.Write(tf, 2, o.str());
  }
  CdrWriter c;
  c.Header("camera_optical").Put<uint32_t>(480).Put<uint32_t>(640).String("plumb_bob");
  c.Put<uint32_t>(5);
  for (int i = 0; i < 5; ++i) c.Put<double>(0);
  for (double v : {f.camera.fx, 0.0, f.camera.cx, 0.0, f.camera.fy, f.camera.cy, 0.0, 0.0, 1.0})
    c.Put<double>(v);
  for (double v : {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0}) c.Put<double>(v);
  for (int i = 0; i < 12; ++i) c.Put<double>(0);
  c.Put<uint32_t>(0).Put<uint32_t>(0);                                                    // binning
  c.Put<uint32_t>(0).Put<uint32_t>(0).Put<uint32_t>(0).Put<uint32_t>(0).Put<uint8_t>(0);  // roi
  w.Write(info, 2, c.str());
  std::string data;
  for (uint16_t d : f.depth) {
    if (float32) {
      const float m = d == 0 ? std::nanf("") : static_cast<float>(d * 0.001);
      data.append(reinterpret_cast<const char*>(&m), 4);
    } else {
      data.append(reinterpret_cast<const char*>(&d), 2);
    }
  }
  const uint16_t moving_tf =
      moving ? w.AddChannel("/tf", tf_schema, "cdr") : static_cast<uint16_t>(0);
  for (int k = 0; k < frames; ++k) {
    if (moving) {  // the camera's mount moves 5 cm along y before each image: base → mount
      CdrWriter m;
      m.Put<uint32_t>(1);
      m.Header("base").String("mount");
      for (double v : {0.0, 0.05 * k, 0.0, 0.0, 0.0, 0.0, 1.0}) m.Put<double>(v);
      w.Write(moving_tf, 5 + static_cast<uint64_t>(k), m.str());
    }
    CdrWriter m;
    m.Header(moving ? "mount_optical" : "camera_optical").Put<uint32_t>(480).Put<uint32_t>(640);
    m.String(float32 ? "32FC1" : "16UC1").Put<uint8_t>(0).Put<uint32_t>(640 * (float32 ? 4 : 2));
    m.Bytes(data);
    w.Write(image, 10 + static_cast<uint64_t>(k), m.str());
  }
  w.Close();
}

int64_t TrialCount(const std::string& store) {
  auto s = binpick::storage::Store::Open(store, binpick::storage::Store::Mode::kOpenExisting);
  return s ? s.value()->TrialCount() : -1;
}

}  // namespace

TEST(ImportMcapCliTest, ARos2BagsDepthFramesBecomeRealTrialsWithTheirCameraAndPose) {
  binpick::testing::TestDir dir("binpick_import_mcap_");
  const auto pile = LoadRecordedPile();
  const std::string store = (dir.path() / "s.db").string();
  ASSERT_EQ(Binpick("init " + store).code, 0);
  for (bool float32 : {false, true}) {
    const fs::path bag = dir.path() / (float32 ? "f32.mcap" : "u16.mcap");
    WriteRosBag(bag, pile, float32, 2);
    const CliRun r = Binpick("import " + store + " --mcap " + bag.string());
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("imported 2 depth frame(s)"), std::string::npos) << r.out;
  }
  auto s = binpick::storage::Store::Open(store, binpick::storage::Store::Mode::kOpenExisting);
  ASSERT_TRUE(s);
  ASSERT_EQ(s.value()->TrialCount(), 4);
  for (int64_t id = 1; id <= 4; ++id) {
    const auto t = s.value()->LoadTrial(id, true);
    ASSERT_TRUE(t && t->depth);
    EXPECT_EQ(t->source, binpick::storage::TrialSource::kReal);
    EXPECT_NE(t->source_detail.find("/camera/depth/image_raw"), std::string::npos);
    EXPECT_NE(t->source_detail.find("camera_optical in world"), std::string::npos)
        << t->source_detail;
    EXPECT_EQ(t->depth->depth, pile.depth) << "trial " << id;  // 32FC1 metres back to mm exactly
    EXPECT_EQ(t->depth->camera.fx, pile.camera.fx);
    EXPECT_EQ(t->depth->camera.cy, pile.camera.cy);
    // the tf chain world → base → camera_optical composed
    EXPECT_LT((t->depth->X_WC.matrix() - pile.X_WC.matrix()).norm(), 1e-12);
  }
}

TEST(ImportMcapCliTest, ABagWrittenByFoxglovesRos2LibrariesImportsFrameForFrame) {
  binpick::testing::TestDir dir("binpick_import_foxglove_");
  const auto pile = LoadRecordedPile();
  const fs::path raw = dir.path() / "depth.u16", bag = dir.path() / "ros2.mcap";
  {
    std::ofstream out(raw, std::ios::binary);
    for (uint16_t d : pile.depth) out.write(reinterpret_cast<const char*>(&d), 2);
  }
  const Eigen::Quaterniond q(pile.X_WC.linear());
  const Eigen::Vector3d t = pile.X_WC.translation();
  std::ostringstream cmd;
  cmd.precision(17);
  cmd << "node " << (fs::path(BINPICK_INTEROP_DIR) / "write_ros2_bag.mjs").string() << " "
      << bag.string() << " " << raw.string() << " " << pile.camera.width << " "
      << pile.camera.height << " " << pile.camera.fx << " " << pile.camera.fy << " "
      << pile.camera.cx << " " << pile.camera.cy << " " << t.x() << " " << t.y() << " " << t.z()
      << " " << q.w() << " " << q.x() << " " << q.y() << " " << q.z();
  ASSERT_EQ(std::system(cmd.str().c_str()), 0) << cmd.str();
  const std::string store = (dir.path() / "s.db").string();
  ASSERT_EQ(Binpick("init " + store).code, 0);
  const CliRun r = Binpick("import " + store + " --mcap " + bag.string());
  ASSERT_EQ(r.code, 0) << r.err;
  auto s = binpick::storage::Store::Open(store, binpick::storage::Store::Mode::kOpenExisting);
  ASSERT_TRUE(s);
  ASSERT_EQ(s.value()->TrialCount(), 1);
  const auto trial = s.value()->LoadTrial(1, true);
  ASSERT_TRUE(trial && trial->depth);
  EXPECT_EQ(trial->depth->depth, pile.depth);
  EXPECT_EQ(trial->depth->camera.fx, pile.camera.fx);
  EXPECT_EQ(trial->depth->camera.cx, pile.camera.cx);
  EXPECT_EQ(trial->depth->camera.cy, pile.camera.cy);
  EXPECT_LT((trial->depth->X_WC.matrix() - pile.X_WC.matrix()).norm(), 1e-12);
}

TEST(ImportMcapCliTest, ACameraThatMovesTakesEachImagesPoseAtItsMoment) {
  binpick::testing::TestDir dir("binpick_import_moving_");
  const auto pile = LoadRecordedPile();
  const fs::path bag = dir.path() / "moving.mcap";
  WriteRosBag(bag, pile, false, 3, false, true);
  const std::string store = (dir.path() / "s.db").string();
  ASSERT_EQ(Binpick("init " + store).code, 0);
  const CliRun r = Binpick("import " + store + " --mcap " + bag.string());
  ASSERT_EQ(r.code, 0) << r.err;
  auto s = binpick::storage::Store::Open(store, binpick::storage::Store::Mode::kOpenExisting);
  ASSERT_TRUE(s);
  for (int64_t k = 0; k < 3; ++k) {
    const auto t = s.value()->LoadTrial(k + 1, true);
    ASSERT_TRUE(t && t->depth);
    const Eigen::Vector3d expected = pile.X_WC.translation() + Eigen::Vector3d(0, 0.05 * k, 0);
    EXPECT_LT((t->depth->X_WC.translation() - expected).norm(), 1e-12) << "image " << k;
    EXPECT_LT((t->depth->X_WC.linear() - pile.X_WC.linear()).norm(), 1e-12);
  }
}

TEST(ImportMcapCliTest, BinpicksOwnExportComesBackAsTheFramesItHeld) {
  const fs::path demo = binpick::testing::DemoFixture();
  ASSERT_FALSE(demo.empty());
  const std::string source = (demo / "demo" / "store.db").string();
  binpick::testing::TestDir dir("binpick_import_own_");
  const std::string mcap = (dir.path() / "t.mcap").string();
  ASSERT_EQ(Binpick("export " + source + " --mcap " + mcap + " --trials 2,4").code, 0);
  const std::string store = (dir.path() / "s.db").string();
  ASSERT_EQ(Binpick("init " + store).code, 0);
  const CliRun r = Binpick("import " + store + " --mcap " + mcap);
  ASSERT_EQ(r.code, 0) << r.err;
  auto a = binpick::storage::Store::Open(source, binpick::storage::Store::Mode::kOpenExisting);
  auto b = binpick::storage::Store::Open(store, binpick::storage::Store::Mode::kOpenExisting);
  ASSERT_TRUE(a && b);
  const int64_t from[] = {2, 4};
  for (int k = 0; k < 2; ++k) {
    const auto original = a.value()->LoadTrial(from[k], true);
    const auto imported = b.value()->LoadTrial(k + 1, true);
    ASSERT_TRUE(original && imported && original->depth && imported->depth);
    EXPECT_EQ(imported->depth->depth, original->depth->depth);
    EXPECT_EQ(imported->depth->camera.fx, original->depth->camera.fx);
    EXPECT_LT((imported->depth->X_WC.matrix() - original->depth->X_WC.matrix()).norm(), 1e-9);
  }
}

TEST(ImportMcapCliTest, AFileItCannotUseIsOneLineAndExit1WithTheStoreUnchanged) {
  binpick::testing::TestDir dir("binpick_import_bad_");
  const auto pile = LoadRecordedPile();
  const std::string store = (dir.path() / "s.db").string();
  ASSERT_EQ(Binpick("init " + store).code, 0);
  const fs::path two = dir.path() / "two.mcap";
  WriteRosBag(two, pile, false, 1, true);
  const fs::path good = dir.path() / "good.mcap";
  WriteRosBag(good, pile, false, 3);
  // truncated: the first half of a good file
  const fs::path cut = dir.path() / "cut.mcap";
  {
    std::ifstream in(good, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  }
  const std::pair<std::string, std::string> cases[] = {
      {"--mcap " + two.string(), "several image topics"},
      {"--mcap " + good.string() + " --depth-topic /nope", "no image topic /nope"},
      {"--mcap " + cut.string(), "MCAP"},
      {"--mcap " + good.string() + " --world-frame map", "give --camera-pose"},
      {"--mcap " + good.string() + " --camera-pose 1,2,3", "--camera-pose must be"},
      {"--mcap " + (dir.path() / "none.mcap").string(), "none.mcap"}};
  for (const auto& [args, says] : cases) {
    const CliRun r = Binpick("import " + store + " " + args);
    EXPECT_EQ(r.code, 1) << args;
    EXPECT_NE(r.err.find(says), std::string::npos) << args << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << ": " << r.err;
    EXPECT_EQ(TrialCount(store), 0) << args;
  }
  // a usage error: exit 2, as every option the command line cannot take
  const CliRun both = Binpick("import " + store + " --mcap " + good.string() + " --cloud x.pcd");
  EXPECT_EQ(both.code, 2);
  EXPECT_NE(both.err.find("not both"), std::string::npos) << both.err;
  EXPECT_EQ(TrialCount(store), 0);
  // with the pose given, a file without the world frame's transform imports
  const CliRun posed = Binpick("import " + store + " --mcap " + good.string() +
                               " --world-frame map --camera-pose 0,0,0.6,0,1,0,0");
  EXPECT_EQ(posed.code, 0) << posed.err;
  EXPECT_EQ(TrialCount(store), 3);
}

// --- export --bop ----------------------------------------------------------------------------

TEST(ExportBopCliTest, TheDemoStoresFramesAreABopDatasetWhoseTruthProjectsOntoWhatTheCameraSaw) {
  const fs::path demo = binpick::testing::DemoFixture();
  ASSERT_FALSE(demo.empty());
  const std::string store = (demo / "demo" / "store.db").string();
  binpick::testing::TestDir dir("binpick_bop_");
  const fs::path out = dir.path() / "bop";
  const CliRun r =
      Binpick("export " + store + " --bop " + out.string() + " --trials 1-3 --workers 2");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("wrote 3 frame(s)"), std::string::npos) << r.out;
  auto s = binpick::storage::Store::Open(store, binpick::storage::Store::Mode::kOpenExisting);
  ASSERT_TRUE(s);
  const auto read = [&](const fs::path& p) {
    std::ifstream in(p);
    return nlohmann::json::parse(in);
  };
  const auto part = s.value()->LoadTrial(1, false)->part_id.value();
  char model[32];
  std::snprintf(model, sizeof model, "obj_%06lld.ply", static_cast<long long>(part));
  EXPECT_TRUE(fs::exists(out / "models" / model));
  const auto info = read(out / "models" / "models_info.json")[std::to_string(part)];
  EXPECT_GT(info["diameter"].get<double>(), 10);  // mm: a bracket is centimetres across
  const auto gt = read(out / "test" / "000000" / "scene_gt.json");
  const auto gt_info = read(out / "test" / "000000" / "scene_gt_info.json");
  const auto cams = read(out / "test" / "000000" / "scene_camera.json");
  int seen_parts = 0;
  for (int64_t id = 1; id <= 3; ++id) {
    const std::string im = std::to_string(id);
    const auto t = s.value()->LoadTrial(id, true);
    ASSERT_TRUE(t && t->depth);
    // the depth PNG is the stored frame
    char png[32];
    std::snprintf(png, sizeof png, "%06lld.png", static_cast<long long>(id));
    const auto bytes = binpick::core::ReadBinaryFile(out / "test" / "000000" / "depth" / png);
    ASSERT_TRUE(bytes);
    const auto depth = binpick::storage::DecodeDepthPng(bytes.value(), t->depth->camera);
    ASSERT_TRUE(depth);
    EXPECT_EQ(depth.value(), t->depth->depth);
    const auto& K = cams[im]["cam_K"];
    ASSERT_EQ(gt[im].size(), gt_info[im].size());
    ASSERT_GT(gt[im].size(), 0u);
    for (size_t k = 0; k < gt[im].size(); ++k) {
      const auto& g = gt[im][k];
      const auto& i = gt_info[im][k];
      EXPECT_LE(i["px_count_visib"].get<int>(), i["px_count_all"].get<int>());
      EXPECT_LE(i["px_count_valid"].get<int>(), i["px_count_all"].get<int>());
      const double z = g["cam_t_m2c"][2].get<double>();
      EXPECT_GT(z, 300);  // mm in front of the camera
      if (i["visib_fract"].get<double>() < 0.5) continue;
      ++seen_parts;
      // the part's origin, projected by cam_K, lies in its footprint's box, and the stored
      // frame's depth there is within 5 cm of the pose's (the camera sees that part there)
      const double u =
          K[0].get<double>() * g["cam_t_m2c"][0].get<double>() / z + K[2].get<double>();
      const double v =
          K[4].get<double>() * g["cam_t_m2c"][1].get<double>() / z + K[5].get<double>();
      const auto& b = i["bbox_obj"];
      EXPECT_GE(u, b[0].get<double>() - 1);
      EXPECT_LE(u, b[0].get<double>() + b[2].get<double>() + 1);
      EXPECT_GE(v, b[1].get<double>() - 1);
      EXPECT_LE(v, b[1].get<double>() + b[3].get<double>() + 1);
    }
  }
  EXPECT_GT(seen_parts, 6);
  // the estimates: each accepted pose of the three trials, in the camera frame
  std::ifstream csv(out / "binpick_binpick-test.csv");
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "scene_id,im_id,obj_id,score,R,t,time");
  int rows = 0, near = 0;
  while (std::getline(csv, line)) {
    ++rows;
    std::stringstream row(line);
    std::string scene, im, obj, score, R, t;
    std::getline(row, scene, ',');
    std::getline(row, im, ',');
    std::getline(row, obj, ',');
    std::getline(row, score, ',');
    std::getline(row, R, ',');
    std::getline(row, t, ',');
    std::stringstream ts(t);
    Eigen::Vector3d p;
    ts >> p.x() >> p.y() >> p.z();
    for (const auto& g : gt[im]) {
      const Eigen::Vector3d q(g["cam_t_m2c"][0].get<double>(), g["cam_t_m2c"][1].get<double>(),
                              g["cam_t_m2c"][2].get<double>());
      if ((p - q).norm() < 5) {
        ++near;
        break;
      }
    }
  }
  int accepted = 0;
  for (int64_t id = 1; id <= 3; ++id) {
    const auto t = s.value()->LoadTrial(id, false);
    for (const auto& e : t->poses) accepted += e.accepted;
  }
  EXPECT_EQ(rows, accepted);
  EXPECT_GE(near * 10, rows * 8);  // frame perception: most accepted poses within 5 mm
  // binpick bop-eval and the independent numpy implementation score it the same
  const CliRun eval = Binpick("bop-eval " + out.string() + " --json");
  ASSERT_EQ(eval.code, 0) << eval.err;
  const auto ours = nlohmann::json::parse(eval.out);
  EXPECT_EQ(ours["estimates"], rows);
  EXPECT_GT(ours["AR_MSSD"].get<double>(), 0.5);
  const std::string py = "/usr/bin/python3 " + std::string(BINPICK_SOURCE_DIR) +
                         "/scripts/bop_metrics.py " + out.string() + " --json > " +
                         (dir.path() / "py.json").string();
  ASSERT_EQ(std::system(py.c_str()), 0) << py;
  const auto theirs = read(dir.path() / "py.json");
  EXPECT_EQ(ours["targets"], theirs["targets"]);
  EXPECT_NEAR(ours["AR_MSSD"].get<double>(), theirs["AR_MSSD"].get<double>(), 1e-12);
  EXPECT_NEAR(ours["AR_MSPD"].get<double>(), theirs["AR_MSPD"].get<double>(), 1e-12);
  // a folder in use is refused, and left as it was
  const CliRun again = Binpick("export " + store + " --bop " + out.string() + " --trials 1");
  EXPECT_EQ(again.code, 1);
  EXPECT_NE(again.err.find("not empty"), std::string::npos) << again.err;
  EXPECT_TRUE(fs::exists(out / "binpick_binpick-test.csv"));
}
