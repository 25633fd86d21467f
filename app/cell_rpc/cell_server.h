#pragma once
/// @file
/// Serves a core::RobotCell over the binpick cell protocol (app/cell_rpc/binpick_cell.proto):
/// what `binpick cell serve` runs for the simulated cell. Nothing of gRPC appears here.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "core/result.h"
#include "core/robot_cell.h"

namespace binpick::cell_rpc {

/// How the server listens.
struct ServerOptions {
  /// HOST:PORT; port 0 picks a free one (CellServer::port). A host other than the loopback
  /// (127.0.0.0/8, ::1, localhost) needs a token.
  std::string listen = "127.0.0.1:50051";
  /// Every call must carry `authorization: Bearer TOKEN` when not empty.
  std::string token;
  /// PEM certificate chain and private key: TLS when both are given.
  std::string tls_cert_file, tls_key_file;
  /// Send depth as 16-bit PNG rather than raw samples (smaller on a slow link, slower to make).
  bool png_depth = false;
  /// Called with a line for the operator on each new pile, pick outcome and refused call (from
  /// the server's threads, one at a time); empty: silent.
  std::function<void(const std::string&)> log;
};

/// True when `listen`'s host is a loopback address or `localhost`.
bool IsLoopback(std::string_view listen);

/// Serves one cell; calls are taken one at a time (the cell is not thread-safe), each checked
/// for its protocol version and token before the cell sees it.
class CellServer {
 public:
  /// Starts serving `cell` (not owned; it must outlive the server) described by `info`.
  /// An error value, one line, for a bad address, one in use, a non-loopback address without a
  /// token, or unreadable TLS files.
  static core::Result<std::unique_ptr<CellServer>> Start(core::RobotCell& cell, core::CellInfo info,
                                                         const ServerOptions& options);
  ~CellServer();  ///< shuts down: calls in progress are cancelled
  CellServer(const CellServer&) = delete;
  CellServer& operator=(const CellServer&) = delete;

  int port() const;  ///< the port it listens on
  /// Blocks until Shutdown (from another thread or a signal handler's thread).
  void Wait();
  void Shutdown();

 private:
  struct Impl;
  explicit CellServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace binpick::cell_rpc
