// The client and server over the loopback: an analytic fake cell behind the server, and a rogue
// server that sends what no binpick cell would. Every fault ends in one line naming the cell
// and the call, never a crash.
#include <unistd.h>

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <thread>

#include "app/cell_rpc/binpick_cell.grpc.pb.h"
#include "app/cell_rpc/cell_server.h"
#include "app/cell_rpc/grpc_cell.h"
#include "app/cell_rpc/messages.h"

namespace binpick::cell_rpc {
namespace {

using namespace std::chrono_literals;

// A cell of a flat 8 × 6 frame, two parts, and a scripted outcome: success when the target is
// part 1, missed otherwise. Capture can be made to stall.
class FakeCell final : public core::RobotCell {
 public:
  std::string name() const override { return "fake cell"; }
  const core::GripperModel& gripper() const override { return gripper_; }
  core::CellInfo Describe() const override {
    core::CellInfo info;
    info.name = name();
    info.simulated = true;
    info.part = "l_bracket";
    info.num_parts = 2;
    info.camera = {8, 6, 20, 20, 3.5, 2.5};
    info.digest = "fake";
    return info;
  }
  core::Result<core::DepthImage> Capture() override {
    std::this_thread::sleep_for(stall);
    core::DepthImage d;
    d.camera = Describe().camera;
    d.depth.assign(48, 600);
    d.depth[5] = 0;
    ++captures;
    return core::Result<core::DepthImage>::Ok(d);
  }
  std::optional<core::CaptureTruth> LastCaptureTruth() const override {
    return core::CaptureTruth{{core::Pose::Identity(), core::Pose::Identity()},
                              std::vector<int32_t>(48, 1)};
  }
  core::Result<core::Unit> NewPile(uint64_t seed) override {
    last_seed = seed;
    in_bin = {true, true};
    return core::Result<core::Unit>::Ok({});
  }
  std::optional<std::vector<bool>> KnownPartsInBin() const override { return in_bin; }
  core::Result<core::PickOutcome> Execute(const core::PickRequest& q) override {
    if (q.target > 1)
      throw std::invalid_argument("target " + std::to_string(q.target) + " out of range");
    for (auto p : {core::PickPhase::kApproach, core::PickPhase::kClosing, core::PickPhase::kLift})
      if (observer_) observer_(p, 0.1 * static_cast<int>(p));
    std::this_thread::sleep_for(pick_time);
    last_joints = q.joints;
    core::PickOutcome o;
    o.success = q.target == 1;
    o.result = o.success ? core::PickResult::kSuccess : core::PickResult::kMissed;
    o.final_opening = q.grasp.grasp_opening;
    if (o.success) in_bin[1] = false;
    return core::Result<core::PickOutcome>::Ok(o);
  }
  void SetPhaseObserver(std::function<void(core::PickPhase, double)> o) override {
    observer_ = std::move(o);
  }

  std::chrono::milliseconds stall{0}, pick_time{0};
  std::atomic<int> captures{0};
  uint64_t last_seed = 0;
  std::vector<double> last_joints;
  std::vector<bool> in_bin{true, true};

 private:
  core::GripperModel gripper_;
  std::function<void(core::PickPhase, double)> observer_;
};

Endpoint At(int port, const std::string& query = "") {
  auto e = ParseCellUrl("grpc://127.0.0.1:" + std::to_string(port) + query);
  EXPECT_TRUE(e) << e.error();
  return e.value();
}

struct Served {
  FakeCell cell;
  std::unique_ptr<CellServer> server;
  explicit Served(ServerOptions options = {}) {
    options.listen = options.listen == ServerOptions{}.listen ? "127.0.0.1:0" : options.listen;
    auto s = CellServer::Start(cell, cell.Describe(), options);
    EXPECT_TRUE(s) << s.error();
    server = std::move(s).value();
  }
};

TEST(CellUrl, ParsesAndRefusesByName) {
  auto e = ParseCellUrl("grpc://10.0.0.5:6000?timeout=2.5");
  ASSERT_TRUE(e) << e.error();
  EXPECT_EQ(e.value().target, "10.0.0.5:6000");
  EXPECT_FALSE(e.value().tls);
  EXPECT_EQ(e.value().deadlines.execute, 2.5);
  EXPECT_TRUE(ParseCellUrl("grpcs://cell.lab:443").value().tls);
  EXPECT_NE(ParseCellUrl("http://x:1").error().find("not grpc://HOST:PORT"), std::string::npos);
  EXPECT_NE(ParseCellUrl("grpc://x").error().find("needs HOST:PORT"), std::string::npos);
  EXPECT_NE(ParseCellUrl("grpc://x:70000").error().find("port 70000"), std::string::npos);
  EXPECT_NE(ParseCellUrl("grpc://x:1?timeout=-1").error().find("timeout=-1"), std::string::npos);
  EXPECT_NE(ParseCellUrl("grpc://x:1?speed=3").error().find("unknown parameter 'speed=3'"),
            std::string::npos);
  EXPECT_TRUE(IsLoopback("127.0.0.1:5"));
  EXPECT_TRUE(IsLoopback("[::1]:5"));
  EXPECT_TRUE(IsLoopback("localhost:5"));
  EXPECT_FALSE(IsLoopback("0.0.0.0:5"));
  EXPECT_FALSE(IsLoopback("192.168.1.2:5"));
}

TEST(GrpcCell, EveryCallReachesTheCellAndComesBackWhole) {
  Served s;
  auto c = GrpcCell::Connect(At(s.server->port()));
  ASSERT_TRUE(c) << c.error();
  GrpcCell& cell = *c.value();
  EXPECT_EQ(cell.name(), "fake cell");
  EXPECT_EQ(cell.Describe().digest, "fake");
  EXPECT_EQ(cell.Describe().num_parts, 2);
  EXPECT_EQ(cell.Health().value(), "ready: fake cell, part l_bracket");
  ASSERT_TRUE(cell.NewPile(77));
  EXPECT_EQ(s.cell.last_seed, 77u);
  EXPECT_EQ(cell.KnownPartsInBin(), (std::vector<bool>{true, true}));
  const auto frame = cell.Capture();
  ASSERT_TRUE(frame) << frame.error();
  EXPECT_EQ(frame.value().depth.size(), 48u);
  EXPECT_EQ(frame.value().depth[5], 0);
  EXPECT_EQ(frame.value().depth[6], 600);
  ASSERT_TRUE(cell.LastCaptureTruth());
  EXPECT_EQ(cell.LastCaptureTruth()->pixel_part, std::vector<int32_t>(48, 1));

  std::vector<core::PickPhase> phases;
  cell.SetPhaseObserver([&](core::PickPhase p, double) { phases.push_back(p); });
  core::PickRequest q{{core::Pose::Identity(), 0.06, 0.02}, 1, {0.5, 0.25}};
  const auto out = cell.Execute(q);
  ASSERT_TRUE(out) << out.error();
  EXPECT_TRUE(out.value().success);
  EXPECT_EQ(out.value().final_opening, 0.02);
  EXPECT_EQ(s.cell.last_joints, (std::vector<double>{0.5, 0.25}));
  EXPECT_EQ(phases,
            (std::vector<core::PickPhase>{core::PickPhase::kApproach, core::PickPhase::kClosing,
                                          core::PickPhase::kLift}));
  EXPECT_EQ(cell.KnownPartsInBin(), (std::vector<bool>{true, false}));
  ASSERT_TRUE(cell.Reset());
}

TEST(GrpcCell, ARequestTheCellRefusesIsOneLine) {
  Served s;
  auto cell = GrpcCell::Connect(At(s.server->port())).value();
  const auto out = cell->Execute({{core::Pose::Identity(), 0.06, 0.02}, 5, {}});
  ASSERT_FALSE(out);
  EXPECT_EQ(out.error(), "cell grpc://127.0.0.1:" + std::to_string(s.server->port()) +
                             ": Execute: the cell refused the request: target 5 out of range");
  const auto bad = cell->Execute({{core::Pose::Identity(), 0.02, 0.06}, 1, {}});
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().find("0 <= grasp <= preshape"), std::string::npos) << bad.error();
}

TEST(GrpcCell, NoServerIsAClearErrorWithinTheDeadline) {
  int port = 0;
  {
    Served s;  // a port that was free a moment ago and is closed now
    port = s.server->port();
  }
  const auto start = std::chrono::steady_clock::now();
  const auto c = GrpcCell::Connect(At(port, "?timeout=1"));
  ASSERT_FALSE(c);
  EXPECT_LT(std::chrono::steady_clock::now() - start, 5s);
  EXPECT_NE(c.error().find(": connect: no connection within 1 s"), std::string::npos) << c.error();
}

TEST(GrpcCell, AStalledCallEndsAtItsDeadline) {
  Served s;
  auto cell = GrpcCell::Connect(At(s.server->port(), "?timeout=0.3")).value();
  s.cell.stall = 1500ms;
  const auto frame = cell->Capture();
  ASSERT_FALSE(frame);
  EXPECT_NE(frame.error().find("Capture: no answer within its deadline of 0.3 s"),
            std::string::npos)
      << frame.error();
}

TEST(GrpcCell, ADroppedConnectionMidPickIsAnErrorNotAnOutcome) {
  auto s = std::make_unique<Served>();
  auto cell = GrpcCell::Connect(At(s->server->port(), "?timeout=5")).value();
  s->cell.pick_time = 3000ms;  // beyond the server's 2 s grace at shutdown
  std::thread stop([&] {
    std::this_thread::sleep_for(200ms);
    s->server->Shutdown();  // cancels the call in progress once its grace is over
  });
  const auto out = cell->Execute({{core::Pose::Identity(), 0.06, 0.02}, 1, {}});
  stop.join();
  ASSERT_FALSE(out);
  EXPECT_NE(out.error().find("Execute: "), std::string::npos) << out.error();
  const auto after = cell->Capture();
  ASSERT_FALSE(after);
  EXPECT_NE(after.error().find("Capture: cannot reach the cell"), std::string::npos)
      << after.error();
}

TEST(GrpcCell, CancelStopsThePickInProgress) {
  Served s;
  auto cell = GrpcCell::Connect(At(s.server->port())).value();
  s.cell.pick_time = 1500ms;
  std::thread stop([&] {
    std::this_thread::sleep_for(200ms);
    cell->Cancel();
  });
  const auto start = std::chrono::steady_clock::now();
  const auto out = cell->Execute({{core::Pose::Identity(), 0.06, 0.02}, 1, {}});
  stop.join();
  ASSERT_FALSE(out);
  EXPECT_LT(std::chrono::steady_clock::now() - start, 1200ms);
  EXPECT_NE(out.error().find("Execute: cancelled"), std::string::npos) << out.error();
  EXPECT_FALSE(cell->Execute({{core::Pose::Identity(), 0.06, 0.02}, 1, {}}));
}

TEST(GrpcCell, ATokenIsRequiredOffTheLoopbackAndChecked) {
  ServerOptions open;
  open.listen = "0.0.0.0:0";
  FakeCell fake;
  const auto refused = CellServer::Start(fake, fake.Describe(), open);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().find("needs a token"), std::string::npos);

  ServerOptions locked;
  locked.token = "0123456789abcdef-secret";
  Served s(locked);
  ::unsetenv("BINPICK_CELL_TOKEN");
  const auto anonymous = GrpcCell::Connect(At(s.server->port()));
  ASSERT_FALSE(anonymous);
  EXPECT_NE(anonymous.error().find("the cell refused this client: missing or wrong token"),
            std::string::npos)
      << anonymous.error();
  ::setenv("BINPICK_CELL_TOKEN", "0123456789abcdef-wrong!", 1);
  EXPECT_FALSE(GrpcCell::Connect(At(s.server->port())));
  ::setenv("BINPICK_CELL_TOKEN", "0123456789abcdef-secret", 1);
  const auto known = GrpcCell::Connect(At(s.server->port()));
  ::unsetenv("BINPICK_CELL_TOKEN");
  ASSERT_TRUE(known) << known.error();
  EXPECT_TRUE(known.value()->Capture());
}

TEST(GrpcCell, TlsWithTheServersCertificateAuthority) {
  // a self-signed certificate for the loopback, made for this test
  const std::string dir = ::testing::TempDir() + "binpick_tls_" + std::to_string(::getpid());
  ASSERT_EQ(std::system(("mkdir -p " + dir +
                         " && openssl req -x509 -newkey rsa:2048 -nodes "
                         "-keyout " +
                         dir + "/key.pem -out " + dir +
                         "/cert.pem -days 1 "
                         "-subj /CN=localhost -addext subjectAltName=IP:127.0.0.1 2>/dev/null")
                            .c_str()),
            0);
  ServerOptions tls;
  tls.tls_cert_file = dir + "/cert.pem";
  tls.tls_key_file = dir + "/key.pem";
  Served s(tls);
  const std::string url = "grpcs://127.0.0.1:" + std::to_string(s.server->port());
  ::setenv("BINPICK_CELL_CA", (dir + "/cert.pem").c_str(), 1);
  auto e = ParseCellUrl(url + "?timeout=3");
  ::unsetenv("BINPICK_CELL_CA");
  ASSERT_TRUE(e) << e.error();
  auto cell = GrpcCell::Connect(e.value());
  ASSERT_TRUE(cell) << cell.error();
  EXPECT_TRUE(cell.value()->Capture());
  // plaintext to a TLS server, and TLS without the authority, do not connect
  EXPECT_FALSE(GrpcCell::Connect(At(s.server->port(), "?timeout=1")));
  EXPECT_FALSE(GrpcCell::Connect(ParseCellUrl(url + "?timeout=1").value()));
  ServerOptions half;
  half.tls_cert_file = dir + "/cert.pem";
  FakeCell fake;
  const auto refused = CellServer::Start(fake, fake.Describe(), half);
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error(), "TLS needs both --tls-cert and --tls-key");
  std::system(("rm -rf " + dir).c_str());
}

TEST(CellServer, RequestsOfAnotherProtocolVersionAreRefused) {
  Served s;
  auto channel = grpc::CreateChannel("127.0.0.1:" + std::to_string(s.server->port()),
                                     grpc::InsecureChannelCredentials());
  auto stub = pb::Cell::NewStub(channel);
  grpc::ClientContext ctx;
  pb::CaptureRequest q;
  q.set_protocol(kProtocolVersion + 1);
  pb::CaptureReply r;
  const grpc::Status st = stub->Capture(&ctx, q, &r);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_EQ(st.error_message(), "the client speaks protocol version 2, this cell version 1");
  EXPECT_EQ(s.cell.captures, 0);
}

// A server that answers as no binpick cell would.
class RogueService final : public pb::Cell::Service {
 public:
  enum class Kind { kOtherVersion, kShortFrame, kOversized, kNoOutcome, kTwoOutcomes };
  explicit RogueService(Kind k) : kind_(k) {}
  grpc::Status Describe(grpc::ServerContext*, const pb::DescribeRequest*,
                        pb::DescribeReply* r) override {
    FakeCell fake;
    *r = ToProto(fake.Describe());
    if (kind_ == Kind::kOtherVersion) r->set_protocol(7);
    return grpc::Status::OK;
  }
  grpc::Status Capture(grpc::ServerContext*, const pb::CaptureRequest*,
                       pb::CaptureReply* r) override {
    FakeCell fake;
    cell_rpc::Capture c{fake.Capture().value(), std::nullopt};
    *r = ToProto(c);
    if (kind_ == Kind::kShortFrame) r->set_depth_u16(std::string(95, '\1'));
    if (kind_ == Kind::kOversized) r->set_depth_u16(std::string(kMaxMessageBytes + 1024, '\1'));
    return grpc::Status::OK;
  }
  grpc::Status Execute(grpc::ServerContext*, const pb::ExecuteRequest*,
                       grpc::ServerWriter<pb::ExecuteEvent>* w) override {
    pb::ExecuteEvent e;
    e.mutable_phase()->set_phase(pb::PHASE_APPROACH);
    w->Write(e);
    if (kind_ == Kind::kTwoOutcomes) {
      core::PickOutcome o;
      e.Clear();
      *e.mutable_outcome() = ToProto(o);
      w->Write(e);
      w->Write(e);
    }
    return grpc::Status::OK;
  }

 private:
  Kind kind_;
};

struct Rogue {
  RogueService service;
  std::unique_ptr<grpc::Server> server;
  int port = 0;
  explicit Rogue(RogueService::Kind k) : service(k) {
    grpc::ServerBuilder b;
    b.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    b.RegisterService(&service);
    b.SetMaxSendMessageSize(2 * kMaxMessageBytes);
    server = b.BuildAndStart();
  }
};

TEST(GrpcCell, AServerOfAnotherVersionIsRefusedAtConnect) {
  Rogue r(RogueService::Kind::kOtherVersion);
  const auto c = GrpcCell::Connect(At(r.port));
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().find("Describe: the cell speaks protocol version 7, this binpick version 1"),
            std::string::npos)
      << c.error();
}

TEST(GrpcCell, MalformedAndOversizedMessagesAreRefused) {
  {
    Rogue r(RogueService::Kind::kShortFrame);
    auto cell = GrpcCell::Connect(At(r.port)).value();
    const auto f = cell->Capture();
    ASSERT_FALSE(f);
    EXPECT_NE(f.error().find("Capture: depth_u16 holds 95 bytes, 8 x 6 px need 96"),
              std::string::npos)
        << f.error();
  }
  {
    Rogue r(RogueService::Kind::kOversized);
    auto cell = GrpcCell::Connect(At(r.port)).value();
    const auto f = cell->Capture();
    ASSERT_FALSE(f);
    EXPECT_NE(f.error().find("Capture: a message over the limit of 64 MiB"), std::string::npos)
        << f.error();
  }
  {
    Rogue r(RogueService::Kind::kNoOutcome);
    auto cell = GrpcCell::Connect(At(r.port)).value();
    const auto o = cell->Execute({{core::Pose::Identity(), 0.06, 0.02}, 1, {}});
    ASSERT_FALSE(o);
    EXPECT_NE(o.error().find("ended the pick without an outcome"), std::string::npos) << o.error();
  }
  {
    Rogue r(RogueService::Kind::kTwoOutcomes);
    auto cell = GrpcCell::Connect(At(r.port)).value();
    const auto o = cell->Execute({{core::Pose::Identity(), 0.06, 0.02}, 1, {}});
    ASSERT_FALSE(o);
    EXPECT_NE(o.error().find("the cell sent two outcomes"), std::string::npos) << o.error();
  }
}

}  // namespace
}  // namespace binpick::cell_rpc
