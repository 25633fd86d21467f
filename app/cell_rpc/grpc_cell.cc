#include "app/cell_rpc/grpc_cell.h"

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <sstream>

#include "app/cell_rpc/binpick_cell.grpc.pb.h"
#include "app/cell_rpc/messages.h"
#include "core/numbers.h"

namespace binpick::cell_rpc {
namespace {

using core::Result;

std::string Seconds(double s) {
  std::ostringstream o;
  o << s << " s";
  return o.str();
}

// One line saying why a call failed, in the words of what the operator can do about it.
std::string Why(const grpc::Status& s, double deadline) {
  switch (s.error_code()) {
    case grpc::StatusCode::UNAVAILABLE:
      return "cannot reach the cell (not running, or the connection dropped): " + s.error_message();
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      return "no answer within its deadline of " + Seconds(deadline) +
             " (a stalled cell; add ?timeout=SECONDS to the URL to wait longer)";
    case grpc::StatusCode::UNAUTHENTICATED:
      return "the cell refused this client: " + s.error_message() +
             " (set BINPICK_CELL_TOKEN to the server's token)";
    case grpc::StatusCode::RESOURCE_EXHAUSTED:
      return "a message over the limit of " + std::to_string(kMaxMessageBytes >> 20) +
             " MiB: " + s.error_message();
    case grpc::StatusCode::CANCELLED:
      return "cancelled: " + s.error_message();
    case grpc::StatusCode::INVALID_ARGUMENT:
      return "the cell refused the request: " + s.error_message();
    case grpc::StatusCode::FAILED_PRECONDITION:
    case grpc::StatusCode::ABORTED:
      return s.error_message();
    case grpc::StatusCode::UNIMPLEMENTED:
      return "the server does not implement this call (not a binpick cell?): " + s.error_message();
    default:
      return "error " + std::to_string(static_cast<int>(s.error_code())) + ": " + s.error_message();
  }
}

}  // namespace

Result<Endpoint> ParseCellUrl(std::string_view url) {
  using R = Result<Endpoint>;
  Endpoint e;
  e.url = std::string(url);
  std::string_view rest;
  if (url.starts_with("grpc://")) {
    rest = url.substr(7);
  } else if (url.starts_with("grpcs://")) {
    rest = url.substr(8);
    e.tls = true;
  } else {
    return R::Error("cell " + std::string(url) + ": not grpc://HOST:PORT or grpcs://HOST:PORT");
  }
  std::string_view query;
  if (const size_t q = rest.find('?'); q != std::string_view::npos) {
    query = rest.substr(q + 1);
    rest = rest.substr(0, q);
  }
  const size_t colon = rest.rfind(':');
  if (colon == std::string_view::npos || colon == 0 || colon + 1 == rest.size()) {
    return R::Error("cell " + std::string(url) + ": needs HOST:PORT, e.g. grpc://127.0.0.1:50051");
  }
  const std::string port(rest.substr(colon + 1));
  const std::optional<int64_t> p = core::ParseWholeNumber(port);
  if (!p || *p < 1 || *p > 65535)
    return R::Error("cell " + std::string(url) + ": port " + port + " is not 1 to 65535");
  e.target = std::string(rest);
  while (!query.empty()) {
    const size_t amp = query.find('&');
    const std::string_view item = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view() : query.substr(amp + 1);
    if (item.starts_with("timeout=")) {
      const std::string v(item.substr(8));
      const std::optional<double> seconds = core::ParseNumber(v);
      const double s = seconds.value_or(0);
      if (!seconds || !(s > 0) || s > 86400) {
        return R::Error("cell " + std::string(url) + ": timeout=" + v +
                        " must be seconds in (0, 86400]");
      }
      e.deadlines = {s, s, s, s, s};
    } else {
      return R::Error("cell " + std::string(url) + ": unknown parameter '" + std::string(item) +
                      "' (known: timeout=SECONDS)");
    }
  }
  if (const char* t = std::getenv("BINPICK_CELL_TOKEN")) e.token = t;
  if (const char* ca = std::getenv("BINPICK_CELL_CA")) e.ca_file = ca;
  return R::Ok(std::move(e));
}

struct GrpcCell::Impl {
  Endpoint endpoint;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<pb::Cell::Stub> stub;
  core::CellInfo info;
  std::optional<std::vector<bool>> in_bin;
  std::optional<core::CaptureTruth> truth;
  std::function<void(core::PickPhase, double)> phase_observer;
  std::mutex running_mutex;  // guards `running`, which Cancel reaches from another thread
  grpc::ClientContext* running = nullptr;
  bool cancelled = false;

  void Prepare(grpc::ClientContext& ctx, double deadline) const {
    ctx.set_deadline(std::chrono::system_clock::now() +
                     std::chrono::microseconds(static_cast<int64_t>(deadline * 1e6)));
    if (!endpoint.token.empty()) ctx.AddMetadata("authorization", "Bearer " + endpoint.token);
  }
  std::string Fail(const char* call, const std::string& why) const {
    return "cell " + endpoint.url + ": " + call + ": " + why;
  }
  // One unary call of `method` with its deadline and token: the reply, or the line saying why
  // there is none.
  template <typename Request, typename Reply>
  Result<Reply> Call(const char* name, double deadline,
                     grpc::Status (pb::Cell::Stub::*method)(grpc::ClientContext*, const Request&,
                                                            Reply*),
                     const Request& request) const {
    grpc::ClientContext ctx;
    Prepare(ctx, deadline);
    Reply reply;
    const grpc::Status s = (stub.get()->*method)(&ctx, request, &reply);
    if (!s.ok()) return Result<Reply>::Error(Fail(name, Why(s, deadline)));
    return Result<Reply>::Ok(std::move(reply));
  }
  // Marks `ctx` as the call Cancel reaches; returns false when Cancel came first.
  bool Run(grpc::ClientContext* ctx) {
    std::lock_guard lock(running_mutex);
    running = ctx;
    return !cancelled;
  }
  void Done() {
    std::lock_guard lock(running_mutex);
    running = nullptr;
  }
};

GrpcCell::GrpcCell(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
GrpcCell::~GrpcCell() = default;

Result<std::unique_ptr<GrpcCell>> GrpcCell::Connect(const Endpoint& endpoint) {
  using R = Result<std::unique_ptr<GrpcCell>>;
  auto impl = std::make_unique<Impl>();
  impl->endpoint = endpoint;
  std::shared_ptr<grpc::ChannelCredentials> credentials;
  if (endpoint.tls) {
    grpc::SslCredentialsOptions ssl;
    if (!endpoint.ca_file.empty()) {
      std::ifstream in(endpoint.ca_file);
      if (!in)
        return R::Error(impl->Fail("connect", "cannot read BINPICK_CELL_CA " + endpoint.ca_file));
      ssl.pem_root_certs.assign(std::istreambuf_iterator<char>(in), {});
    }
    credentials = grpc::SslCredentials(ssl);
  } else {
    credentials = grpc::InsecureChannelCredentials();
  }
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(kMaxMessageBytes);
  args.SetMaxSendMessageSize(kMaxMessageBytes);
  impl->channel = grpc::CreateCustomChannel(endpoint.target, credentials, args);
  impl->stub = pb::Cell::NewStub(impl->channel);
  const auto by =
      std::chrono::system_clock::now() +
      std::chrono::microseconds(static_cast<int64_t>(endpoint.deadlines.describe * 1e6));
  if (!impl->channel->WaitForConnected(by)) {
    return R::Error(impl->Fail("connect", "no connection within " +
                                              Seconds(endpoint.deadlines.describe) +
                                              " (is the cell running and listening there?)"));
  }
  pb::DescribeRequest request;
  request.set_protocol(kProtocolVersion);
  auto reply =
      impl->Call("Describe", endpoint.deadlines.describe, &pb::Cell::Stub::Describe, request);
  if (!reply) return R::Error(reply.error());
  auto info = FromProto(reply.value());
  if (!info) return R::Error(impl->Fail("Describe", info.error()));
  impl->info = std::move(info).value();
  return R::Ok(std::unique_ptr<GrpcCell>(new GrpcCell(std::move(impl))));
}

std::string GrpcCell::name() const { return impl_->info.name; }
const core::GripperModel& GrpcCell::gripper() const { return impl_->info.gripper; }
core::CellInfo GrpcCell::Describe() const { return impl_->info; }
std::optional<std::vector<bool>> GrpcCell::KnownPartsInBin() const { return impl_->in_bin; }
std::optional<core::CaptureTruth> GrpcCell::LastCaptureTruth() const { return impl_->truth; }
void GrpcCell::SetPhaseObserver(std::function<void(core::PickPhase, double)> observer) {
  impl_->phase_observer = std::move(observer);
}

void GrpcCell::Cancel() {
  std::lock_guard lock(impl_->running_mutex);
  impl_->cancelled = true;
  if (impl_->running != nullptr) impl_->running->TryCancel();
}

Result<core::DepthImage> GrpcCell::Capture() {
  using R = Result<core::DepthImage>;
  pb::CaptureRequest request;
  request.set_protocol(kProtocolVersion);
  impl_->truth.reset();
  auto reply =
      impl_->Call("Capture", impl_->endpoint.deadlines.capture, &pb::Cell::Stub::Capture, request);
  if (!reply) return R::Error(reply.error());
  auto c = FromProto(reply.value());
  if (!c) return R::Error(impl_->Fail("Capture", c.error()));
  cell_rpc::Capture capture = std::move(c).value();
  impl_->truth = std::move(capture.truth);
  return R::Ok(std::move(capture.image));
}

Result<core::Unit> GrpcCell::NewPile(uint64_t seed) {
  pb::NewPileRequest request;
  request.set_protocol(kProtocolVersion);
  request.set_seed(seed);
  impl_->truth.reset();
  auto reply =
      impl_->Call("NewPile", impl_->endpoint.deadlines.new_pile, &pb::Cell::Stub::NewPile, request);
  if (!reply) return Result<core::Unit>::Error(reply.error());
  impl_->in_bin = FromProto(reply.value().pile());
  return Result<core::Unit>::Ok({});
}

Result<core::Unit> GrpcCell::Reset() {
  pb::ResetRequest request;
  request.set_protocol(kProtocolVersion);
  auto reply =
      impl_->Call("Reset", impl_->endpoint.deadlines.reset, &pb::Cell::Stub::Reset, request);
  if (!reply) return Result<core::Unit>::Error(reply.error());
  impl_->in_bin = FromProto(reply.value().pile());
  return Result<core::Unit>::Ok({});
}

Result<std::string> GrpcCell::Health() {
  using R = Result<std::string>;
  auto reply = impl_->Call("Health", impl_->endpoint.deadlines.describe, &pb::Cell::Stub::Health,
                           pb::HealthRequest());
  if (!reply) return R::Error(reply.error());
  if (!reply.value().ready())
    return R::Error(impl_->Fail("Health", "not ready: " + reply.value().status()));
  return R::Ok("ready: " + reply.value().status());
}

Result<core::PickOutcome> GrpcCell::Execute(const core::PickRequest& request) {
  using R = Result<core::PickOutcome>;
  const double deadline = impl_->endpoint.deadlines.execute;
  grpc::ClientContext ctx;
  impl_->Prepare(ctx, deadline);
  if (!impl_->Run(&ctx)) {
    impl_->Done();
    return R::Error(impl_->Fail("Execute", "cancelled before it started"));
  }
  const pb::ExecuteRequest message = ToProto(request, impl_->info.gripper.approach_distance);
  std::unique_ptr<grpc::ClientReader<pb::ExecuteEvent>> reader =
      impl_->stub->Execute(&ctx, message);
  pb::ExecuteEvent event;
  std::optional<pb::Outcome> outcome;
  std::string bad;
  while (reader->Read(&event)) {
    if (event.has_phase()) {
      if (outcome) bad = "a phase after the outcome";
      const int phase = event.phase().phase();
      if (phase < pb::PHASE_APPROACH || phase > pb::PHASE_TRANSFER) {
        bad = "an unknown phase " + std::to_string(phase);
      } else if (impl_->phase_observer) {
        impl_->phase_observer(static_cast<core::PickPhase>(phase - pb::PHASE_APPROACH),
                              event.phase().time());
      }
    } else if (event.has_outcome()) {
      if (outcome) bad = "two outcomes";
      outcome = event.outcome();
    }
  }
  const grpc::Status s = reader->Finish();
  impl_->Done();
  if (!s.ok()) return R::Error(impl_->Fail("Execute", Why(s, deadline)));
  if (!bad.empty()) return R::Error(impl_->Fail("Execute", "the cell sent " + bad));
  if (!outcome)
    return R::Error(impl_->Fail("Execute", "the cell ended the pick without an outcome"));
  auto o = FromProto(*outcome);
  if (!o) return R::Error(impl_->Fail("Execute", o.error()));
  impl_->in_bin = FromProto(outcome->pile());
  return o;
}

}  // namespace binpick::cell_rpc
