#include "app/cell_rpc/cell_server.h"

#include <grpcpp/grpcpp.h>

#include <fstream>
#include <iostream>
#include <mutex>
#include <sstream>

#include "app/cell_rpc/binpick_cell.grpc.pb.h"
#include "app/cell_rpc/messages.h"

namespace binpick::cell_rpc {
namespace {

using grpc::ServerContext;
using grpc::Status;
using grpc::StatusCode;

std::string Host(std::string_view listen) {
  std::string_view host = listen.substr(0, listen.rfind(':'));
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  return std::string(host);
}

// constant-time comparison: a token's prefix cannot be found by timing
bool SameToken(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  unsigned diff = 0;
  for (size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned>(a[i] ^ b[i]);
  return diff == 0;
}

class CellService final : public pb::Cell::Service {
 public:
  CellService(core::RobotCell& cell, core::CellInfo info, const ServerOptions& options)
      : cell_(cell), info_(std::move(info)), options_(options) {}

  Status Describe(ServerContext* ctx, const pb::DescribeRequest* q, pb::DescribeReply* r) override {
    if (Status s = Admit(ctx, q->protocol()); !s.ok()) return s;
    *r = ToProto(info_);
    return Status::OK;
  }

  Status Capture(ServerContext* ctx, const pb::CaptureRequest* q, pb::CaptureReply* r) override {
    if (Status s = Admit(ctx, q->protocol()); !s.ok()) return s;
    std::lock_guard lock(mutex_);
    auto image = cell_.Capture();
    if (!image) return {StatusCode::ABORTED, "the cell could not capture: " + image.error()};
    *r = ToProto(cell_rpc::Capture{std::move(image).value(), cell_.LastCaptureTruth()},
                 options_.png_depth);
    return Status::OK;
  }

  Status NewPile(ServerContext* ctx, const pb::NewPileRequest* q, pb::PileReply* r) override {
    if (Status s = Admit(ctx, q->protocol()); !s.ok()) return s;
    std::lock_guard lock(mutex_);
    auto done = cell_.NewPile(q->seed());
    if (!done) {
      Log("new pile failed: " + done.error());
      return {StatusCode::ABORTED, "the cell could not make a new pile: " + done.error()};
    }
    *r->mutable_pile() = ToProto(cell_.KnownPartsInBin());
    Log("new pile, seed " + std::to_string(q->seed()));
    return Status::OK;
  }

  Status Reset(ServerContext* ctx, const pb::ResetRequest* q, pb::PileReply* r) override {
    if (Status s = Admit(ctx, q->protocol()); !s.ok()) return s;
    std::lock_guard lock(mutex_);
    *r->mutable_pile() = ToProto(cell_.KnownPartsInBin());
    return Status::OK;
  }

  Status Execute(ServerContext* ctx, const pb::ExecuteRequest* q,
                 grpc::ServerWriter<pb::ExecuteEvent>* writer) override {
    if (Status s = Admit(ctx, q->protocol()); !s.ok()) return s;
    auto request = FromProto(*q);
    if (!request) return {StatusCode::INVALID_ARGUMENT, request.error()};
    std::lock_guard lock(mutex_);
    cell_.SetPhaseObserver([&](core::PickPhase phase, double t) {
      pb::ExecuteEvent e;
      e.mutable_phase()->set_phase(
          static_cast<pb::Phase>(pb::PHASE_APPROACH + static_cast<int>(phase)));
      e.mutable_phase()->set_time(t);
      writer->Write(e);  // a client gone shows as a cancelled context below
    });
    core::Result<core::PickOutcome> outcome = core::Result<core::PickOutcome>::Error("");
    try {
      outcome = cell_.Execute(request.value());
    } catch (const std::invalid_argument& e) {
      cell_.SetPhaseObserver({});
      return {StatusCode::INVALID_ARGUMENT, e.what()};
    }
    cell_.SetPhaseObserver({});
    if (!outcome) {
      Log("pick failed to run: " + outcome.error());
      return {StatusCode::ABORTED, "the cell could not run the pick: " + outcome.error()};
    }
    if (ctx->IsCancelled()) {
      Log("pick cancelled by the client");
      return {StatusCode::CANCELLED, "the client cancelled the pick"};
    }
    {
      std::ostringstream line;
      line << "pick of part " << request.value().target << ": "
           << core::PickResultName(outcome.value().result) << ", " << outcome.value().duration
           << " s of cell time";
      Log(line.str());
    }
    pb::ExecuteEvent e;
    *e.mutable_outcome() = ToProto(outcome.value());
    *e.mutable_outcome()->mutable_pile() = ToProto(cell_.KnownPartsInBin());
    writer->Write(e);
    return Status::OK;
  }

  Status Health(ServerContext* ctx, const pb::HealthRequest*, pb::HealthReply* r) override {
    if (Status s = Admit(ctx, kProtocolVersion); !s.ok()) return s;
    r->set_protocol(kProtocolVersion);
    r->set_ready(true);
    r->set_status(info_.name + ", part " + info_.part);
    return Status::OK;
  }

 private:
  // the token first, then the version: a stranger learns nothing of the protocol
  Status Admit(ServerContext* ctx, uint32_t protocol) const {
    if (!options_.token.empty()) {
      const auto& md = ctx->client_metadata();
      const auto it = md.find("authorization");
      const std::string expected = "Bearer " + options_.token;
      if (it == md.end() ||
          !SameToken(std::string_view(it->second.data(), it->second.size()), expected)) {
        Log("refused a call from " + ctx->peer() + ": missing or wrong token");
        return {StatusCode::UNAUTHENTICATED, "missing or wrong token"};
      }
    }
    if (protocol != kProtocolVersion) {
      Log("refused a call of protocol version " + std::to_string(protocol) + " from " +
          ctx->peer());
      return {StatusCode::FAILED_PRECONDITION,
              "the client speaks protocol version " + std::to_string(protocol) +
                  ", this cell version " + std::to_string(kProtocolVersion)};
    }
    return Status::OK;
  }

  void Log(const std::string& line) const {
    if (!options_.log) return;
    std::lock_guard lock(log_mutex_);
    options_.log(line);
  }

  core::RobotCell& cell_;
  mutable std::mutex log_mutex_;
  const core::CellInfo info_;
  const ServerOptions options_;
  std::mutex mutex_;  // one call at the cell at a time
};

core::Result<std::string> ReadText(const std::string& path, const char* what) {
  std::ifstream in(path);
  if (!in) return core::Result<std::string>::Error(std::string("cannot read ") + what + " " + path);
  return core::Result<std::string>::Ok(std::string(std::istreambuf_iterator<char>(in), {}));
}

}  // namespace

bool IsLoopback(std::string_view listen) {
  const std::string host = Host(listen);
  return host == "localhost" || host == "::1" || host.starts_with("127.");
}

struct CellServer::Impl {
  std::unique_ptr<CellService> service;
  std::unique_ptr<grpc::Server> server;
  int port = 0;
  std::once_flag shut;
};

CellServer::CellServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

CellServer::~CellServer() { Shutdown(); }

core::Result<std::unique_ptr<CellServer>> CellServer::Start(core::RobotCell& cell,
                                                            core::CellInfo info,
                                                            const ServerOptions& options) {
  using R = core::Result<std::unique_ptr<CellServer>>;
  const std::string& at = options.listen;
  if (at.rfind(':') == std::string::npos || at.rfind(':') + 1 == at.size())
    return R::Error("--listen " + at + ": needs HOST:PORT, e.g. 127.0.0.1:50051");
  if (!IsLoopback(at) && options.token.empty()) {
    return R::Error("--listen " + at +
                    ": an address other than the loopback needs a token (--token-file, or "
                    "BINPICK_CELL_TOKEN), so that only clients that know it can move the arm");
  }
  if (options.tls_cert_file.empty() != options.tls_key_file.empty())
    return R::Error("TLS needs both --tls-cert and --tls-key");
  std::shared_ptr<grpc::ServerCredentials> credentials = grpc::InsecureServerCredentials();
  if (!options.tls_cert_file.empty()) {
    auto cert = ReadText(options.tls_cert_file, "--tls-cert");
    if (!cert) return R::Error(cert.error());
    auto key = ReadText(options.tls_key_file, "--tls-key");
    if (!key) return R::Error(key.error());
    grpc::SslServerCredentialsOptions ssl;
    ssl.pem_key_cert_pairs.push_back({key.value(), cert.value()});
    credentials = grpc::SslServerCredentials(ssl);
  }
  auto impl = std::make_unique<Impl>();
  impl->service = std::make_unique<CellService>(cell, std::move(info), options);
  grpc::ServerBuilder builder;
  builder.AddListeningPort(at, credentials, &impl->port);
  builder.RegisterService(impl->service.get());
  builder.SetMaxReceiveMessageSize(kMaxMessageBytes);
  builder.SetMaxSendMessageSize(kMaxMessageBytes);
  impl->server = builder.BuildAndStart();
  if (!impl->server || impl->port == 0)
    return R::Error("--listen " + at +
                    ": cannot listen there (a bad address, or the port is in use)");
  return R::Ok(std::unique_ptr<CellServer>(new CellServer(std::move(impl))));
}

int CellServer::port() const { return impl_->port; }

void CellServer::Wait() { impl_->server->Wait(); }

void CellServer::Shutdown() {
  std::call_once(impl_->shut, [this] {
    impl_->server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
  });
}

}  // namespace binpick::cell_rpc
