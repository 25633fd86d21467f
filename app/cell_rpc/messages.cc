#include "app/cell_rpc/messages.h"

#include <cmath>
#include <cstring>
#include <exception>
#include <string>

#include <Eigen/Geometry>

#include "core/png.h"

namespace binpick::cell_rpc {
namespace {

using core::Result;

template <typename T>
Result<T> Bad(const std::string& what) {
  return Result<T>::Error(what);
}

bool Finite(std::initializer_list<double> v) {
  for (double x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

constexpr std::pair<core::PickPhase, pb::Phase> kPhases[] = {
    {core::PickPhase::kApproach, pb::PHASE_APPROACH},
    {core::PickPhase::kClosing, pb::PHASE_CLOSING},
    {core::PickPhase::kLift, pb::PHASE_LIFT},
    {core::PickPhase::kTransfer, pb::PHASE_TRANSFER}};

constexpr std::pair<core::PickResult, pb::Result> kResults[] = {
    {core::PickResult::kSuccess, pb::RESULT_SUCCESS},
    {core::PickResult::kMissed, pb::RESULT_MISSED},
    {core::PickResult::kDropped, pb::RESULT_DROPPED},
    {core::PickResult::kStillInBox, pb::RESULT_STILL_IN_BOX},
    {core::PickResult::kWrongPart, pb::RESULT_WRONG_PART},
    {core::PickResult::kBlocked, pb::RESULT_BLOCKED}};

pb::Phase PhaseToProto(core::PickPhase p) {
  for (auto [c, q] : kPhases)
    if (c == p) return q;
  return pb::PHASE_UNSPECIFIED;
}
std::optional<core::PickPhase> PhaseFromProto(int p) {
  for (auto [c, q] : kPhases)
    if (q == p) return c;
  return std::nullopt;
}

void ToProto(const core::PinholeCamera& c, pb::Intrinsics* out) {
  out->set_width(c.width);
  out->set_height(c.height);
  out->set_fx(c.fx);
  out->set_fy(c.fy);
  out->set_cx(c.cx);
  out->set_cy(c.cy);
}

Result<core::PinholeCamera> FromProto(const pb::Intrinsics& i) {
  core::PinholeCamera c;
  c.width = i.width();
  c.height = i.height();
  c.fx = i.fx();
  c.fy = i.fy();
  c.cx = i.cx();
  c.cy = i.cy();
  // at most 8192 × 8192: a frame of that size is already beyond the message limit
  if (c.width < 1 || c.height < 1 || c.width > 8192 || c.height > 8192) {
    return Bad<core::PinholeCamera>("intrinsics " + std::to_string(c.width) + " x " +
                                    std::to_string(c.height) + " px: must be 1 to 8192 each");
  }
  try {
    c.Validate();
  } catch (const std::exception& e) {
    return Bad<core::PinholeCamera>(std::string("intrinsics: ") + e.what());
  }
  return Result<core::PinholeCamera>::Ok(c);
}

}  // namespace

void ToProto(const core::Pose& X, pb::Pose* out) {
  const Eigen::Quaterniond q(X.linear());
  out->set_x(X.translation().x());
  out->set_y(X.translation().y());
  out->set_z(X.translation().z());
  out->set_qw(q.w());
  out->set_qx(q.x());
  out->set_qy(q.y());
  out->set_qz(q.z());
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out->add_rotation(X.linear()(r, c));
}

Result<core::Pose> FromProto(const pb::Pose& p, const char* what) {
  if (!Finite({p.x(), p.y(), p.z(), p.qw(), p.qx(), p.qy(), p.qz()}))
    return Bad<core::Pose>(std::string(what) + ": a pose with a non-finite number");
  core::Pose X = core::Pose::Identity();
  X.translation() = Eigen::Vector3d(p.x(), p.y(), p.z());
  if (p.rotation_size() == 9) {
    Eigen::Matrix3d R;
    for (int k = 0; k < 9; ++k) {
      if (!std::isfinite(p.rotation(k)))
        return Bad<core::Pose>(std::string(what) + ": a rotation with a non-finite number");
      R(k / 3, k % 3) = p.rotation(k);
    }
    const double off = (R * R.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (off > 1e-4 || R.determinant() < 0) {
      return Bad<core::Pose>(std::string(what) +
                             ": the rotation matrix is not a rotation (R Rᵀ off " +
                             "the identity by " + Num(off) + ", det " + Num(R.determinant()) + ")");
    }
    X.linear() = R;
    return Result<core::Pose>::Ok(X);
  }
  if (p.rotation_size() != 0) {
    return Bad<core::Pose>(std::string(what) + ": rotation holds " +
                           std::to_string(p.rotation_size()) + " values, not 9");
  }
  Eigen::Quaterniond q(p.qw(), p.qx(), p.qy(), p.qz());
  if (std::abs(q.norm() - 1) > 1e-4) {
    return Bad<core::Pose>(std::string(what) + ": quaternion of norm " + Num(q.norm()) +
                           ", not a rotation (|q| must be 1 within 1e-4)");
  }
  q.normalize();
  X.linear() = q.toRotationMatrix();
  return Result<core::Pose>::Ok(X);
}

pb::DescribeReply ToProto(const core::CellInfo& info) {
  pb::DescribeReply r;
  r.set_protocol(kProtocolVersion);
  r.set_name(info.name);
  r.set_simulated(info.simulated);
  r.set_part(info.part);
  r.set_part_mesh_sha256(info.part_mesh_sha256);
  r.set_num_parts(info.num_parts);
  pb::Bin* b = r.mutable_bin();
  b->set_inner_x(info.bin.inner_x);
  b->set_inner_y(info.bin.inner_y);
  b->set_wall_height(info.bin.wall_height);
  b->set_wall_thickness(info.bin.wall_thickness);
  b->set_floor_thickness(info.bin.floor_thickness);
  r.set_gripper_json(core::GripperModelToJson(info.gripper));
  ToProto(info.camera, r.mutable_intrinsics());
  ToProto(info.X_WC, r.mutable_camera_pose());
  r.set_digest(info.digest);
  r.set_settings_json(info.settings_json);
  return r;
}

Result<core::CellInfo> FromProto(const pb::DescribeReply& r) {
  using R = Result<core::CellInfo>;
  if (r.protocol() != kProtocolVersion) {
    return R::Error("the cell speaks protocol version " + std::to_string(r.protocol()) +
                    ", this binpick version " + std::to_string(kProtocolVersion));
  }
  core::CellInfo info;
  info.name = r.name();
  info.simulated = r.simulated();
  info.part = r.part();
  if (info.part.empty()) return R::Error("the cell names no part type");
  info.part_mesh_sha256 = r.part_mesh_sha256();
  if (r.num_parts() < 0 || r.num_parts() > 1000)
    return R::Error("num_parts " + std::to_string(r.num_parts()) + ": must be 0 to 1000");
  info.num_parts = r.num_parts();
  info.bin.inner_x = r.bin().inner_x();
  info.bin.inner_y = r.bin().inner_y();
  info.bin.wall_height = r.bin().wall_height();
  info.bin.wall_thickness = r.bin().wall_thickness();
  info.bin.floor_thickness = r.bin().floor_thickness();
  try {
    info.bin.Validate();
    info.gripper = core::ParseGripperModelJson(r.gripper_json());
  } catch (const std::exception& e) {
    return R::Error(e.what());
  }
  auto camera = FromProto(r.intrinsics());
  if (!camera) return R::Error(camera.error());
  info.camera = camera.value();
  auto X_WC = FromProto(r.camera_pose(), "camera_pose");
  if (!X_WC) return R::Error(X_WC.error());
  info.X_WC = X_WC.value();
  info.digest = r.digest();
  info.settings_json = r.settings_json();
  return R::Ok(std::move(info));
}

pb::CaptureReply ToProto(const Capture& c, bool png) {
  pb::CaptureReply r;
  ToProto(c.image.camera, r.mutable_intrinsics());
  ToProto(c.image.X_WC, r.mutable_camera_pose());
  r.set_depth_unit(c.image.depth_unit);
  if (png) {
    const std::vector<uint8_t> bytes =
        core::EncodeGray16Png(c.image.camera.width, c.image.camera.height, c.image.depth);
    r.set_depth_png(bytes.data(), bytes.size());
  } else {
    std::string raw(c.image.depth.size() * 2, '\0');
    for (size_t i = 0; i < c.image.depth.size(); ++i) {
      raw[2 * i] = static_cast<char>(c.image.depth[i] & 0xff);
      raw[2 * i + 1] = static_cast<char>(c.image.depth[i] >> 8);
    }
    r.set_depth_u16(std::move(raw));
  }
  if (c.truth) {
    pb::Truth* t = r.mutable_truth();
    for (const core::Pose& X : c.truth->X_WO) ToProto(X, t->add_part_poses());
    std::string ids(c.truth->pixel_part.size() * 4, '\0');
    for (size_t i = 0; i < c.truth->pixel_part.size(); ++i) {
      const auto v = static_cast<uint32_t>(c.truth->pixel_part[i]);
      for (int b = 0; b < 4; ++b)
        ids[4 * i + static_cast<size_t>(b)] = static_cast<char>((v >> (8 * b)) & 0xff);
    }
    t->set_pixel_part(std::move(ids));
  }
  return r;
}

Result<Capture> FromProto(const pb::CaptureReply& r) {
  using R = Result<Capture>;
  Capture c;
  auto camera = FromProto(r.intrinsics());
  if (!camera) return R::Error(camera.error());
  c.image.camera = camera.value();
  auto X_WC = FromProto(r.camera_pose(), "camera_pose");
  if (!X_WC) return R::Error(X_WC.error());
  c.image.X_WC = X_WC.value();
  c.image.depth_unit = r.depth_unit();
  if (!(c.image.depth_unit > 0 && c.image.depth_unit <= 1)) {
    return R::Error("depth_unit " + Num(c.image.depth_unit) +
                    ": must be metres per count in (0, 1] (0.001 for millimetres)");
  }
  const size_t pixels =
      static_cast<size_t>(c.image.camera.width) * static_cast<size_t>(c.image.camera.height);
  if (r.has_depth_png()) {
    const std::string& png = r.depth_png();
    auto decoded =
        core::DecodeGray16Png(std::span(reinterpret_cast<const uint8_t*>(png.data()), png.size()));
    if (!decoded) return R::Error("depth_png: " + decoded.error());
    if (decoded.value().width != c.image.camera.width ||
        decoded.value().height != c.image.camera.height) {
      return R::Error("depth_png is " + std::to_string(decoded.value().width) + " x " +
                      std::to_string(decoded.value().height) + " px, the intrinsics say " +
                      std::to_string(c.image.camera.width) + " x " +
                      std::to_string(c.image.camera.height));
    }
    c.image.depth = std::move(decoded).value().samples;
  } else if (r.has_depth_u16()) {
    const std::string& raw = r.depth_u16();
    if (raw.size() != 2 * pixels) {
      return R::Error("depth_u16 holds " + std::to_string(raw.size()) + " bytes, " +
                      std::to_string(c.image.camera.width) + " x " +
                      std::to_string(c.image.camera.height) + " px need " +
                      std::to_string(2 * pixels));
    }
    c.image.depth.resize(pixels);
    for (size_t i = 0; i < pixels; ++i) {
      c.image.depth[i] = static_cast<uint16_t>(static_cast<uint8_t>(raw[2 * i]) |
                                               static_cast<uint8_t>(raw[2 * i + 1]) << 8);
    }
  } else {
    return R::Error("the capture holds no depth (neither depth_u16 nor depth_png)");
  }
  if (!r.color_rgb().empty() && r.color_rgb().size() != 3 * pixels) {
    return R::Error("color_rgb holds " + std::to_string(r.color_rgb().size()) +
                    " bytes, the frame needs " + std::to_string(3 * pixels));
  }
  if (r.has_truth()) {
    core::CaptureTruth t;
    for (int k = 0; k < r.truth().part_poses_size(); ++k) {
      auto X = FromProto(r.truth().part_poses(k), "truth.part_poses");
      if (!X) return R::Error(X.error());
      t.X_WO.push_back(X.value());
    }
    const std::string& ids = r.truth().pixel_part();
    if (ids.size() != 4 * pixels) {
      return R::Error("truth.pixel_part holds " + std::to_string(ids.size()) +
                      " bytes, the frame needs " + std::to_string(4 * pixels));
    }
    t.pixel_part.resize(pixels);
    const int parts = static_cast<int>(t.X_WO.size());
    for (size_t i = 0; i < pixels; ++i) {
      uint32_t v = 0;
      for (int b = 0; b < 4; ++b)
        v |= static_cast<uint32_t>(static_cast<uint8_t>(ids[4 * i + static_cast<size_t>(b)]))
             << (8 * b);
      const auto id = static_cast<int32_t>(v);
      if (id >= parts) {
        return R::Error("truth.pixel_part names part " + std::to_string(id) + " of " +
                        std::to_string(parts));
      }
      t.pixel_part[i] = id;
    }
    c.truth = std::move(t);
  }
  return R::Ok(std::move(c));
}

pb::PileState ToProto(const std::optional<std::vector<bool>>& in_bin) {
  pb::PileState s;
  s.set_known(in_bin.has_value());
  if (in_bin)
    for (bool b : *in_bin) s.add_in_bin(b);
  return s;
}

std::optional<std::vector<bool>> FromProto(const pb::PileState& s) {
  if (!s.known()) return std::nullopt;
  return std::vector<bool>(s.in_bin().begin(), s.in_bin().end());
}

pb::ExecuteRequest ToProto(const core::PickRequest& q, double approach_distance) {
  pb::ExecuteRequest r;
  r.set_protocol(kProtocolVersion);
  ToProto(q.grasp.X_WG, r.mutable_grasp_pose());
  r.set_preshape_opening(q.grasp.preshape_opening);
  r.set_grasp_opening(q.grasp.grasp_opening);
  r.set_approach_distance(approach_distance);
  for (double j : q.joints) r.add_joints(j);
  r.set_target(q.target);
  return r;
}

Result<core::PickRequest> FromProto(const pb::ExecuteRequest& r) {
  using R = Result<core::PickRequest>;
  core::PickRequest q;
  auto X = FromProto(r.grasp_pose(), "grasp_pose");
  if (!X) return R::Error(X.error());
  q.grasp.X_WG = X.value();
  q.grasp.preshape_opening = r.preshape_opening();
  q.grasp.grasp_opening = r.grasp_opening();
  if (!Finite({q.grasp.preshape_opening, q.grasp.grasp_opening}) || q.grasp.grasp_opening < 0 ||
      q.grasp.grasp_opening > q.grasp.preshape_opening) {
    return R::Error("openings " + Num(q.grasp.preshape_opening) + " m (preshape), " +
                    Num(q.grasp.grasp_opening) +
                    " m (grasp): must be finite with 0 <= grasp <= preshape");
  }
  if (!Finite({r.approach_distance()}) || r.approach_distance() < 0)
    return R::Error("approach_distance " + Num(r.approach_distance()) + " m: must be >= 0");
  if (r.joints_size() > 64)
    return R::Error(std::to_string(r.joints_size()) + " joints: at most 64");
  for (double j : r.joints()) {
    if (!std::isfinite(j)) return R::Error("joints: a non-finite angle");
    q.joints.push_back(j);
  }
  if (r.target() < -1) return R::Error("target " + std::to_string(r.target()) + ": must be >= -1");
  q.target = r.target();
  return R::Ok(std::move(q));
}

pb::Outcome ToProto(const core::PickOutcome& o) {
  pb::Outcome r;
  r.set_success(o.success);
  for (auto [c, q] : kResults)
    if (c == o.result) r.set_result(q);
  for (const core::FingerContact& c : o.contacts) {
    pb::Contact* p = r.add_contacts();
    p->set_finger(c.finger);
    p->set_part(c.part);
    p->set_phase(PhaseToProto(c.phase));
    p->set_time(c.time);
    if (c.peak_force) p->set_peak_force(*c.peak_force);
    if (c.part_moved) p->set_part_moved(*c.part_moved);
  }
  r.set_final_opening(o.final_opening);
  r.set_duration(o.duration);
  if (o.slip) r.set_slip(*o.slip);
  if (o.slip_G) {
    r.mutable_slip_g()->set_x(o.slip_G->x());
    r.mutable_slip_g()->set_y(o.slip_G->y());
    r.mutable_slip_g()->set_z(o.slip_G->z());
  }
  if (o.slip_angle) r.set_slip_angle(*o.slip_angle);
  if (o.target_push) r.set_target_push(*o.target_push);
  if (o.lost_phase) r.set_lost_phase(PhaseToProto(*o.lost_phase));
  if (o.lost_slip) r.set_lost_slip(*o.lost_slip);
  r.set_held_part(o.held_part);
  if (o.peak_hand_force) r.set_peak_hand_force(*o.peak_hand_force);
  if (o.approach_shortfall) r.set_approach_shortfall(*o.approach_shortfall);
  if (o.stop_phase) r.set_stop_phase(PhaseToProto(*o.stop_phase));
  if (o.readings.opening_after_lift) r.set_opening_after_lift(*o.readings.opening_after_lift);
  if (o.readings.held_mass) r.set_held_mass(*o.readings.held_mass);
  return r;
}

Result<core::PickOutcome> FromProto(const pb::Outcome& r) {
  using R = Result<core::PickOutcome>;
  core::PickOutcome o;
  bool known = false;
  for (auto [c, q] : kResults) {
    if (q == r.result()) {
      o.result = c;
      known = true;
    }
  }
  if (!known)
    return R::Error("outcome: result " + std::to_string(r.result()) +
                    " is not one of the protocol's");
  o.success = r.success();
  if (o.success != (o.result == core::PickResult::kSuccess)) {
    return R::Error(std::string("outcome: success ") + (o.success ? "true" : "false") +
                    " contradicts result " + std::string(core::PickResultName(o.result)));
  }
  if (r.contacts_size() > 10000) return R::Error("outcome: more than 10000 contacts");
  for (const pb::Contact& p : r.contacts()) {
    core::FingerContact c;
    if (p.finger() < -1 || p.finger() > 1)
      return R::Error("contact: finger " + std::to_string(p.finger()) + ", must be -1, 0 or +1");
    c.finger = p.finger();
    if (p.part() < -1)
      return R::Error("contact: part " + std::to_string(p.part()) + ", must be >= -1");
    c.part = p.part();
    const auto phase = PhaseFromProto(p.phase());
    if (!phase)
      return R::Error("contact: phase " + std::to_string(p.phase()) +
                      " is not one of the protocol's");
    c.phase = *phase;
    c.time = p.time();
    if (p.has_peak_force()) c.peak_force = p.peak_force();
    if (p.has_part_moved()) c.part_moved = p.part_moved();
    if (!Finite({c.time, c.peak_force.value_or(0), c.part_moved.value_or(0)}))
      return R::Error("contact: a non-finite number");
    o.contacts.push_back(c);
  }
  o.final_opening = r.final_opening();
  o.duration = r.duration();
  if (r.has_slip()) o.slip = r.slip();
  if (r.has_slip_g()) o.slip_G = Eigen::Vector3d(r.slip_g().x(), r.slip_g().y(), r.slip_g().z());
  if (r.has_slip_angle()) o.slip_angle = r.slip_angle();
  if (r.has_target_push()) o.target_push = r.target_push();
  if (r.lost_phase() != pb::PHASE_UNSPECIFIED) {
    o.lost_phase = PhaseFromProto(r.lost_phase());
    if (!o.lost_phase)
      return R::Error("outcome: lost_phase " + std::to_string(r.lost_phase()) +
                      " is not one of the protocol's");
  }
  if (r.has_lost_slip()) o.lost_slip = r.lost_slip();
  if (r.held_part() < -1)
    return R::Error("outcome: held_part " + std::to_string(r.held_part()) + ", must be >= -1");
  o.held_part = r.held_part();
  if (r.has_peak_hand_force()) o.peak_hand_force = r.peak_hand_force();
  if (r.has_approach_shortfall()) o.approach_shortfall = r.approach_shortfall();
  if (r.stop_phase() != pb::PHASE_UNSPECIFIED) {
    o.stop_phase = PhaseFromProto(r.stop_phase());
    if (!o.stop_phase)
      return R::Error("outcome: stop_phase " + std::to_string(r.stop_phase()) +
                      " is not one of the protocol's");
  }
  if (o.stop_phase.has_value() != (o.result == core::PickResult::kBlocked))
    return R::Error("outcome: a stop_phase is given exactly when the result is blocked");
  if (r.has_opening_after_lift()) o.readings.opening_after_lift = r.opening_after_lift();
  if (r.has_held_mass()) o.readings.held_mass = r.held_mass();
  if (!Finite({o.readings.opening_after_lift.value_or(0), o.readings.held_mass.value_or(0)}))
    return R::Error("outcome: a non-finite sensor reading");
  const Eigen::Vector3d slip_G = o.slip_G.value_or(Eigen::Vector3d::Zero());
  if (!Finite({o.final_opening, o.duration, o.slip.value_or(0), o.slip_angle.value_or(0),
               o.target_push.value_or(0), o.lost_slip.value_or(0), o.peak_hand_force.value_or(0),
               o.approach_shortfall.value_or(0), slip_G.x(), slip_G.y(), slip_G.z()}))
    return R::Error("outcome: a non-finite number");
  return R::Ok(std::move(o));
}

}  // namespace binpick::cell_rpc
