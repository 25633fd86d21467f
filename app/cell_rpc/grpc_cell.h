#pragma once
/// @file
/// A picking cell on the other end of the binpick cell protocol (app/cell_rpc/binpick_cell.proto,
/// docs/robot-cell.md): a real cell's driver, or `binpick cell serve`. Nothing of gRPC appears
/// here.

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/result.h"
#include "core/robot_cell.h"

namespace binpick::cell_rpc {

/// How long each call may take before the client gives up on it [s].
struct Deadlines {
  double describe = 10;  ///< Describe and Health; also how long Connect waits for the channel
  double capture = 30;
  double new_pile = 120;  ///< a real cell's refill may take an operator's minute
  double reset = 60;
  double execute = 120;  ///< the whole pick, approach to outcome
};

/// Where a cell is: `grpc://HOST:PORT` (plaintext) or `grpcs://HOST:PORT` (TLS), with an
/// optional `?timeout=SECONDS` that sets every deadline to that.
struct Endpoint {
  std::string url;     ///< as given
  std::string target;  ///< HOST:PORT
  bool tls = false;
  Deadlines deadlines;
  /// Sent as `authorization: Bearer TOKEN` on every call; from BINPICK_CELL_TOKEN.
  std::string token;
  /// PEM file of the certificate authority that signed the server's certificate (grpcs; from
  /// BINPICK_CELL_CA); empty: the system's roots.
  std::string ca_file;
};

/// Parses the URL and reads BINPICK_CELL_TOKEN and BINPICK_CELL_CA from the environment.
/// @returns an error naming the URL when it is not of the form above.
core::Result<Endpoint> ParseCellUrl(std::string_view url);

/// The client. Not thread-safe except Cancel: one caller at a time, as for every RobotCell.
class GrpcCell final : public core::RobotCell {
 public:
  /// Connects (waiting up to deadlines.describe for the channel), asks Describe and checks the
  /// protocol version. An error value, one line naming the URL, when the cell cannot be
  /// reached, refuses the token, or speaks another version.
  static core::Result<std::unique_ptr<GrpcCell>> Connect(const Endpoint& endpoint);
  ~GrpcCell() override;
  GrpcCell(const GrpcCell&) = delete;
  GrpcCell& operator=(const GrpcCell&) = delete;

  std::string name() const override;
  const core::GripperModel& gripper() const override;
  core::CellInfo Describe() const override;  ///< as Connect read it
  core::Result<core::DepthImage> Capture() override;
  core::Result<core::PickOutcome> Execute(const core::PickRequest& request) override;
  core::Result<core::Unit> NewPile(uint64_t seed) override;
  std::optional<std::vector<bool>> KnownPartsInBin() const override;
  std::optional<core::CaptureTruth> LastCaptureTruth() const override;
  void Cancel() override;
  void SetPhaseObserver(std::function<void(core::PickPhase, double)> observer) override;

  /// Reset: the cell abandons what it does and keeps its pile as it last was.
  core::Result<core::Unit> Reset();
  /// Health: "ready: …" or an error value (not ready, unreachable).
  core::Result<std::string> Health();

 private:
  struct Impl;
  explicit GrpcCell(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace binpick::cell_rpc
