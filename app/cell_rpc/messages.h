#pragma once
/// @file
/// The protocol's messages as core types and back, with every check a message from the other
/// end must pass. Internal to binpick_cell_rpc (and its fuzzers): the generated protobuf types
/// appear here only.

#include <cstddef>
#include <optional>
#include <utility>
#include <vector>

#include "app/cell_rpc/binpick_cell.pb.h"
#include "core/result.h"
#include "core/robot_cell.h"

namespace binpick::cell_rpc {

namespace pb = ::binpick::cell::v1;

/// The version of app/cell_rpc/binpick_cell.proto (PROTOCOL_VERSION_CURRENT).
inline constexpr uint32_t kProtocolVersion = pb::PROTOCOL_VERSION_CURRENT;
/// The largest message either end takes [bytes]: four 1920 × 1080 frames of 16-bit depth and
/// colour, far above what a pick needs, far below what exhausts memory.
inline constexpr int kMaxMessageBytes = 64 << 20;

void ToProto(const core::Pose& X, pb::Pose* out);
/// @returns an error naming `what` for a non-finite pose or a quaternion whose norm is not
///   within 1e-4 of 1 (it is normalised otherwise); a rotation matrix, when given, must be
///   orthonormal within 1e-4 and is kept exactly.
core::Result<core::Pose> FromProto(const pb::Pose& p, const char* what);

pb::DescribeReply ToProto(const core::CellInfo& info);
/// @returns an error for another protocol version, a bad bin, gripper, camera or pose.
core::Result<core::CellInfo> FromProto(const pb::DescribeReply& reply);

/// A depth frame and what the cell knew of it.
struct Capture {
  core::DepthImage image;
  std::optional<core::CaptureTruth> truth;
};
/// With `png`, the depth travels as a 16-bit PNG; else as raw little-endian samples.
pb::CaptureReply ToProto(const Capture& capture, bool png = false);
/// @returns an error for a frame whose size does not match its intrinsics, a bad unit, an
///   undecodable PNG, truth of another size than the frame.
core::Result<Capture> FromProto(const pb::CaptureReply& reply);

pb::PileState ToProto(const std::optional<std::vector<bool>>& in_bin);
std::optional<std::vector<bool>> FromProto(const pb::PileState& pile);

pb::ExecuteRequest ToProto(const core::PickRequest& request, double approach_distance);
/// @returns an error for a non-finite or negative opening, a grasp opening above the preshape
///   one, a bad pose or non-finite joints.
core::Result<core::PickRequest> FromProto(const pb::ExecuteRequest& request);

pb::Outcome ToProto(const core::PickOutcome& outcome);
/// @returns an error for an unknown result or phase, a finger other than −1, 0, +1, a
///   non-finite figure, a blocked result without its stop phase.
core::Result<core::PickOutcome> FromProto(const pb::Outcome& outcome);

}  // namespace binpick::cell_rpc
