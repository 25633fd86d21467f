#include "core/sim/simulated_cell.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <numbers>
#include <optional>
#include <sstream>
#include <tuple>

#include "core/error.h"
#include "core/random.h"

namespace binpick::sim {
namespace {

using core::Pose;
using Eigen::Vector3d;

constexpr int kFingerColumns = 1;  // finger boxes across the finger (x)
constexpr int kFingerRows = 3;     // and along it (z)
// closing drives each finger's servo this far beyond fully closed [m]: far enough that the servo
// force kp × (q + overdrive) reaches the force limit at every opening q >= 0, with 5 mm to spare
double Overdrive(const PhysicsSettings& ph) { return ph.finger_force_limit / ph.finger_kp + 0.005; }

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// smooth start and stop: 3s² − 2s³
double Smooth(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * (3 - 2 * s);
}

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}
std::string Vec(const Vector3d& v) { return Num(v.x()) + " " + Num(v.y()) + " " + Num(v.z()); }
std::string Quat(const Eigen::Matrix3d& R) {
  const Eigen::Quaterniond q(R);
  return Num(q.w()) + " " + Num(q.x()) + " " + Num(q.y()) + " " + Num(q.z());
}

Pose ParkedGripperPose() {
  Pose X = Pose::Identity();
  X.translation() = Vector3d(0, 0, 1.5);
  return X;
}

Pose SetAsidePose(int i) {
  Pose X = Pose::Identity();
  X.translation() = Vector3d(2.0 + 0.15 * i, 0, 0.05);
  return X;
}

}  // namespace

// --------------------------------------------------------------------------------- CellConfig

Pose CellConfig::DefaultCameraPose() {
  Pose X = Pose::Identity();
  // camera z (optical axis) = −z_W, x = x_W, y = −y_W
  X.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  X.translation() = Vector3d(0, 0, 0.6);
  return X;
}

void CellConfig::Validate() const {
  gripper.Validate();
  part.Validate();
  BINPICK_THROW_UNLESS(!part.mesh.faces.empty(),
                       "cell part '" << part.name << "' has no mesh (the sensor needs one)");
  bin.Validate();
  sensor.Validate();
  BINPICK_THROW_UNLESS(num_parts >= 1 && num_parts <= 100,
                       "cell num_parts " << num_parts << " must be in [1, 100]");
  BINPICK_THROW_UNLESS(physics.timestep > 0 && physics.timestep <= 0.01,
                       "cell physics timestep " << physics.timestep << " must be in (0, 0.01] s");
  BINPICK_THROW_UNLESS(physics.impratio >= 1,
                       "cell impratio " << physics.impratio << " must be >= 1");
  BINPICK_THROW_UNLESS(physics.noslip_iterations >= 0,
                       "cell noslip_iterations " << physics.noslip_iterations << " must be >= 0");
  BINPICK_THROW_UNLESS(
      physics.finger_kp > 0 && physics.finger_force_limit > 0 && physics.weld_time_constant > 0,
      "cell finger gain, force limit and weld time constant must be > 0");
  BINPICK_THROW_UNLESS(std::isfinite(physics.finger_speed) && physics.finger_speed > 0,
                       "cell finger speed " << physics.finger_speed << " m/s must be > 0");
  BINPICK_THROW_UNLESS(
      std::isfinite(physics.arm_force_limit) && physics.arm_force_limit >= 0,
      "cell arm force limit " << physics.arm_force_limit << " N must be >= 0 (0: no limit)");
  BINPICK_THROW_UNLESS(
      std::isfinite(physics.stop_force) && physics.stop_force >= 0,
      "cell collision stop force " << physics.stop_force << " N must be >= 0 (0: no stop)");
  BINPICK_THROW_UNLESS(
      physics.stop_filter_time >= physics.timestep && physics.stop_filter_time <= 1,
      "cell collision stop filter time " << physics.stop_filter_time
                                         << " s must be in [timestep, 1]");
  BINPICK_THROW_UNLESS(motion.approach_speed > 0 && motion.close_time > 0 && motion.lift_time > 0 &&
                           motion.transfer_time > 0 && motion.hold_time >= 0 &&
                           motion.lift_height >= 0,
                       "cell pick motion speeds and durations must be > 0");
  BINPICK_THROW_UNLESS(settle_time_limit > 0 && settle_speed > 0 && settle_angular_speed > 0,
                       "cell settle limits must be > 0");
  BINPICK_THROW_UNLESS(X_WC.matrix().allFinite(), "cell camera pose is not finite");
}

// ---------------------------------------------------------------------------------------- MJCF

std::string CellMjcf(const CellConfig& config, const std::vector<Pose>& X_WO,
                     const std::string& mesh_file) {
  const core::GripperModel& g = config.gripper;
  const PhysicsSettings& ph = config.physics;
  // MuJoCo's contact and constraint buffers: 300 contacts for up to 40 part pieces in a pile
  // (the built-in parts have 18), 300 more for each 40 more (a pile of nine rings of 24 boxes
  // overflows 300 and the cell refuses it)
  const int pile_pieces = config.num_parts * static_cast<int>(config.part.pieces.size());
  const int contacts = 300 * std::max(1, (pile_pieces + 39) / 40);
  std::ostringstream x;
  x << "<mujoco model=\"binpick-cell\">\n"
    << "  <!-- written by binpick; physics settings explained in docs/robot-cell.md -->\n"
    << "  <compiler angle=\"radian\" autolimits=\"true\"/>\n"
    << "  <option timestep=\"" << Num(ph.timestep) << "\" cone=\"elliptic\" impratio=\""
    << Num(ph.impratio) << "\" noslip_iterations=\"" << ph.noslip_iterations
    << "\" gravity=\"0 0 -9.81\"/>\n"
    << "  <size njmax=\"" << 4 * contacts << "\" nconmax=\"" << contacts << "\" nstack=\""
    << 800000 * (contacts / 300) << "\"/>\n"
    << "  <default>\n    <geom friction=\"" << Num(config.part.friction)
    << " 0.02 0.001\" condim=\"4\" solref=\"0.005 1\"/>\n  </default>\n";
  if (!mesh_file.empty()) {
    x << "  <asset>\n    <mesh name=\"" << config.part.name << "\" file=\"" << mesh_file
      << "\"/>\n  </asset>\n";
  }
  x << "  <worldbody>\n"
    << "    <light pos=\"0 0 1.5\" dir=\"0 0 -1\" directional=\"true\"/>\n"
    << "    <geom name=\"ground\" type=\"plane\" size=\"0 0 0.05\" pos=\"0 0 "
    << Num(-config.bin.floor_thickness) << "\" rgba=\".6 .6 .6 1\"/>\n";
  const char* bin_names[] = {"bin_floor", "bin_wall_mx", "bin_wall_px", "bin_wall_my",
                             "bin_wall_py"};
  const std::vector<core::Box> pieces = config.bin.Pieces();
  for (size_t i = 0; i < pieces.size(); ++i) {
    x << "    <geom name=\"" << bin_names[i] << "\" type=\"box\" size=\""
      << Vec(pieces[i].Size() / 2) << "\" pos=\"" << Vec((pieces[i].lo + pieces[i].hi) / 2)
      << "\" rgba=\".35 .45 .6 1\"/>\n";
  }
  for (size_t i = 0; i < X_WO.size(); ++i) {
    x << "    <body name=\"part" << i << "\" pos=\"" << Vec(X_WO[i].translation()) << "\" quat=\""
      << Quat(X_WO[i].linear()) << "\">\n      <freejoint name=\"part" << i << "\"/>\n";
    for (size_t k = 0; k < config.part.pieces.size(); ++k) {
      const core::PartPiece& p = config.part.pieces[k];
      const bool box = p.shape == core::PartPiece::Shape::kBox;
      x << "      <geom name=\"part" << i << "_piece" << k << "\" type=\""
        << (box ? "box" : "cylinder") << "\" size=\""
        << (box ? Vec(p.size / 2) : Num(p.size.x()) + " " + Num(p.size.z() / 2)) << "\" pos=\""
        << Vec(p.X_OP.translation()) << "\" quat=\"" << Quat(p.X_OP.linear()) << "\" density=\""
        << Num(config.part.density) << "\" rgba=\".8 .6 .3 1\"/>\n";
    }
    if (!mesh_file.empty()) {
      x << "      <geom type=\"mesh\" mesh=\"" << config.part.name
        << "\" contype=\"0\" conaffinity=\"0\" density=\"0\" group=\"1\" rgba=\".9 .7 .4 1\"/>\n";
    }
    x << "    </body>\n";
  }
  const Pose park = ParkedGripperPose();
  const double half_max = g.max_opening() / 2;
  const double t = g.finger_thickness;
  const double palm_y = g.preshape_opening / 2 + t;
  const double half_pre = g.preshape_opening / 2;
  x << "    <body name=\"gripper_target\" mocap=\"true\" pos=\"" << Vec(park.translation())
    << "\"/>\n"
    << "    <body name=\"palm\" pos=\"" << Vec(park.translation()) << "\">\n"
    << "      <freejoint name=\"palm\"/>\n"
    << "      <geom name=\"palm\" type=\"box\" size=\""
    << Vec(Vector3d(g.palm_width / 2, palm_y, g.palm_depth / 2)) << "\" pos=\"0 0 "
    << Num(g.finger_base_z - g.palm_depth / 2) << "\" mass=\"0.3\" rgba=\".3 .3 .3 1\"/>\n";
  for (int side : {+1, -1}) {
    const std::string n = side > 0 ? "finger_p" : "finger_m";
    x << "      <body name=\"" << n << "\">\n"
      << "        <joint name=\"" << n << "\" type=\"slide\" axis=\"0 " << side << " 0\" range=\"0 "
      << Num(half_max) << "\" damping=\"" << Num(ph.finger_force_limit / ph.finger_speed)
      << "\" ref=\"0\"/>\n";
    // the finger as a grid of boxes (kFingerColumns along x, kFingerRows along z): MuJoCo 2.2.2
    // gives one contact point per convex pair, and a line contact (a pad on a cylinder) or a
    // face contact needs several
    for (int k = 0; k < kFingerColumns * kFingerRows; ++k) {
      const double wx = g.finger_width / kFingerColumns, lz = g.finger_length / kFingerRows;
      const int col = k % kFingerColumns, row = k / kFingerColumns;
      x << "        <geom name=\"" << n << k << "\" type=\"box\" size=\""
        << Vec(Vector3d(wx / 2, t / 2, lz / 2)) << "\" pos=\""
        << Num(-g.finger_width / 2 + wx * (col + 0.5)) << " " << Num(side * t / 2) << " "
        << Num(g.finger_base_z + lz * (row + 0.5)) << "\" mass=\""
        << Num(0.03 / (kFingerColumns * kFingerRows)) << "\" rgba=\".2 .2 .2 1\"/>\n";
    }
    x << "      </body>\n";
  }
  x << "    </body>\n  </worldbody>\n"
    << "  <equality>\n    <weld body1=\"palm\" body2=\"gripper_target\" solref=\""
    << Num(ph.weld_time_constant)
    << " 1\"/>\n"
    // a parallel-jaw gripper: the fingers move symmetrically (q_m = q_p)
    << "    <joint joint1=\"finger_m\" joint2=\"finger_p\" polycoef=\"0 1 0 0 0\" solref=\"0.005 "
       "1\"/>\n"
    << "  </equality>\n"
    << "  <actuator>\n";
  for (const char* n : {"finger_p", "finger_m"}) {
    x << "    <position name=\"" << n << "\" joint=\"" << n << "\" kp=\"" << Num(ph.finger_kp)
      << "\" forcerange=\"" << Num(-ph.finger_force_limit) << " " << Num(ph.finger_force_limit)
      << "\" ctrlrange=\"" << Num(-Overdrive(ph)) << " " << Num(half_max) << "\"/>\n";
  }
  x << "  </actuator>\n"
    << "  <keyframe>\n    <key name=\"preshape\" qpos=\"";
  // qpos order: each part's free joint (7), the palm's (7), the two fingers
  for (const Pose& X : X_WO) x << Vec(X.translation()) << " " << Quat(X.linear()) << " ";
  x << Vec(park.translation()) << " 1 0 0 0 " << Num(half_pre) << " " << Num(half_pre)
    << "\" ctrl=\"" << Num(half_pre) << " " << Num(half_pre) << "\" mpos=\""
    << Vec(park.translation()) << "\"/>\n  </keyframe>\n"
    << "</mujoco>\n";
  return x.str();
}

// ------------------------------------------------------------------------------ SimulatedCell

struct SimulatedCell::Impl {
  mjModel* m = nullptr;
  mjData* d = nullptr;
  mjData* pile = nullptr;  // the state right after NewPile / SetPile
  std::vector<int> part_body, part_qpos, part_dof;
  int palm_body = 0, palm_qpos = 0, palm_dof = 0, finger_qpos[2] = {0, 0}, finger_dof[2] = {0, 0};
  int mocap = 0, actuator[2] = {0, 0};
  std::vector<int> geom_part;    // part index of each geom, −1 if none
  std::vector<int> geom_finger;  // +1, −1, 0 (palm) or kNotGripper
  static constexpr int kNotGripper = 99;

  ~Impl() {
    if (pile != nullptr) mj_deleteData(pile);
    if (d != nullptr) mj_deleteData(d);
    if (m != nullptr) mj_deleteModel(m);
  }

  void SetFree(int qpos_adr, int dof_adr, const Pose& X) {
    const Eigen::Quaterniond q(X.linear());
    for (int k = 0; k < 3; ++k) d->qpos[qpos_adr + k] = X.translation()[k];
    d->qpos[qpos_adr + 3] = q.w(), d->qpos[qpos_adr + 4] = q.x();
    d->qpos[qpos_adr + 5] = q.y(), d->qpos[qpos_adr + 6] = q.z();
    for (int k = 0; k < 6; ++k) d->qvel[dof_adr + k] = 0;
  }
  Pose BodyPose(int body) const {
    Pose X = Pose::Identity();
    const mjtNum* p = d->xpos + 3 * static_cast<ptrdiff_t>(body);
    const mjtNum* q = d->xquat + 4 * static_cast<ptrdiff_t>(body);
    X.translation() = Vector3d(p[0], p[1], p[2]);
    X.linear() = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
    return X;
  }
  void SetMocap(const Pose& X) {
    const Eigen::Quaterniond q(X.linear());
    mjtNum* pos = d->mocap_pos + 3 * static_cast<ptrdiff_t>(mocap);
    mjtNum* quat = d->mocap_quat + 4 * static_cast<ptrdiff_t>(mocap);
    for (int k = 0; k < 3; ++k) pos[k] = X.translation()[k];
    quat[0] = q.w(), quat[1] = q.x(), quat[2] = q.y(), quat[3] = q.z();
  }
  void SetGripper(const Pose& X_WG, double opening) {
    SetFree(palm_qpos, palm_dof, X_WG);
    SetMocap(X_WG);
    for (int k = 0; k < 2; ++k) {
      d->qpos[finger_qpos[k]] = opening / 2;
      d->qvel[finger_dof[k]] = 0;
      d->ctrl[actuator[k]] = opening / 2;
    }
  }
  // true when both fingers touch `part`
  bool Held(int part) const {
    bool touch[2] = {false, false};
    for (int c = 0; c < d->ncon; ++c) {
      const mjContact& con = d->contact[c];
      for (auto [a, b] : {std::pair{con.geom1, con.geom2}, {con.geom2, con.geom1}}) {
        if (geom_part[b] != part) continue;
        if (geom_finger[a] == 1) touch[0] = true;
        if (geom_finger[a] == -1) touch[1] = true;
      }
    }
    return touch[0] && touch[1];
  }
  // what MuJoCo flagged since the last reset: overflowing buffers or numbers gone bad
  std::string Warnings() const {
    std::string out;
    const std::pair<int, const char*> kinds[] = {{mjWARN_CONTACTFULL, "contact buffer full"},
                                                 {mjWARN_CNSTRFULL, "constraint buffer full"},
                                                 {mjWARN_BADQPOS, "bad qpos"},
                                                 {mjWARN_BADQVEL, "bad qvel"},
                                                 {mjWARN_BADQACC, "bad qacc"}};
    for (const auto& [kind, what] : kinds) {
      if (d->warning[kind].number > 0) out += (out.empty() ? "" : ", ") + std::string(what);
    }
    return out;
  }
  void ClearWarnings() {
    for (mjWarningStat& w : d->warning) w = {};
  }
  double MaxPartSpeed(double* angular) const {
    double v = 0, w = 0;
    for (int dof : part_dof) {
      v = std::max(v, Vector3d(d->qvel[dof], d->qvel[dof + 1], d->qvel[dof + 2]).norm());
      w = std::max(w, Vector3d(d->qvel[dof + 3], d->qvel[dof + 4], d->qvel[dof + 5]).norm());
    }
    *angular = w;
    return v;
  }
};

SimulatedCell::SimulatedCell(const CellConfig& config)
    : config_(config), impl_(std::make_unique<Impl>()) {}

SimulatedCell::~SimulatedCell() = default;

core::Result<std::unique_ptr<SimulatedCell>> SimulatedCell::Create(const CellConfig& config) {
  config.Validate();
  std::unique_ptr<SimulatedCell> cell(new SimulatedCell(config));
  std::vector<Pose> poses;
  poses.reserve(config.num_parts);
  for (int i = 0; i < config.num_parts; ++i) poses.push_back(SetAsidePose(i));
  const std::string xml = CellMjcf(config, poses, "");
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  if (mj_makeEmptyFileVFS(vfs.get(), "cell.xml", static_cast<int>(xml.size())) != 0) {
    return core::Result<std::unique_ptr<SimulatedCell>>::Error("MuJoCo VFS refused the model");
  }
  const int f = mj_findFileVFS(vfs.get(), "cell.xml");
  std::memcpy(vfs->filedata[f], xml.data(), xml.size());
  char error[1024] = "";
  Impl& im = *cell->impl_;
  im.m = mj_loadXML("cell.xml", vfs.get(), error, sizeof error);
  mj_deleteVFS(vfs.get());
  if (im.m == nullptr) {
    return core::Result<std::unique_ptr<SimulatedCell>>::Error(
        std::string("MuJoCo refused the cell model: ") + error);
  }
  im.d = mj_makeData(im.m);
  im.pile = mj_makeData(im.m);
  const mjModel* m = im.m;
  for (int i = 0; i < config.num_parts; ++i) {
    const std::string name = "part" + std::to_string(i);
    const int body = mj_name2id(m, mjOBJ_BODY, name.c_str());
    BINPICK_DEMAND(body >= 0);
    im.part_body.push_back(body);
    im.part_qpos.push_back(m->jnt_qposadr[m->body_jntadr[body]]);
    im.part_dof.push_back(m->jnt_dofadr[m->body_jntadr[body]]);
  }
  const int palm = mj_name2id(m, mjOBJ_BODY, "palm");
  im.palm_body = palm;
  im.palm_qpos = m->jnt_qposadr[m->body_jntadr[palm]];
  im.palm_dof = m->jnt_dofadr[m->body_jntadr[palm]];
  const char* fingers[2] = {"finger_p", "finger_m"};
  for (int k = 0; k < 2; ++k) {
    const int j = mj_name2id(m, mjOBJ_JOINT, fingers[k]);
    im.finger_qpos[k] = m->jnt_qposadr[j];
    im.finger_dof[k] = m->jnt_dofadr[j];
    im.actuator[k] = mj_name2id(m, mjOBJ_ACTUATOR, fingers[k]);
  }
  im.mocap = m->body_mocapid[mj_name2id(m, mjOBJ_BODY, "gripper_target")];
  im.geom_part.assign(m->ngeom, -1);
  im.geom_finger.assign(m->ngeom, Impl::kNotGripper);
  for (int gid = 0; gid < m->ngeom; ++gid) {
    const int body = m->geom_bodyid[gid];
    const auto it = std::find(im.part_body.begin(), im.part_body.end(), body);
    if (it != im.part_body.end()) im.geom_part[gid] = static_cast<int>(it - im.part_body.begin());
  }
  for (int k = 0; k < kFingerColumns * kFingerRows; ++k) {
    im.geom_finger[mj_name2id(m, mjOBJ_GEOM, ("finger_p" + std::to_string(k)).c_str())] = 1;
    im.geom_finger[mj_name2id(m, mjOBJ_GEOM, ("finger_m" + std::to_string(k)).c_str())] = -1;
  }
  im.geom_finger[mj_name2id(m, mjOBJ_GEOM, "palm")] = 0;
  if (auto empty = cell->SetPile({}, 0, false); !empty) {
    return core::Result<std::unique_ptr<SimulatedCell>>::Error(empty.error());
  }
  return core::Result<std::unique_ptr<SimulatedCell>>::Ok(std::move(cell));
}

core::Result<core::Unit> SimulatedCell::NewPile(uint64_t seed) {
  core::Rng rng(seed);
  const BinModel& bin = config_.bin;
  double radius = 0;
  for (const Vector3d& v : config_.part.mesh.vertices) radius = std::max(radius, v.norm());
  std::vector<Pose> poses;
  for (int i = 0; i < config_.num_parts; ++i) {
    Pose X = Pose::Identity();
    // drop over the middle of the bin so that the parts pile up against each other
    const double span_x = config_.drop_spread * std::max(0.0, bin.inner_x / 2 - radius * 0.6);
    const double span_y = config_.drop_spread * std::max(0.0, bin.inner_y / 2 - radius * 0.6);
    const double x = core::UniformReal(rng, -span_x, span_x);
    const double y = core::UniformReal(rng, -span_y, span_y);
    // uniform random rotation (Shoemake)
    const double u1 = core::UniformUnit(rng), u2 = core::UniformUnit(rng),
                 u3 = core::UniformUnit(rng);
    const Eigen::Quaterniond q(std::sqrt(u1) * std::cos(2 * std::numbers::pi * u3),
                               std::sqrt(1 - u1) * std::sin(2 * std::numbers::pi * u2),
                               std::sqrt(1 - u1) * std::cos(2 * std::numbers::pi * u2),
                               std::sqrt(u1) * std::sin(2 * std::numbers::pi * u3));
    X.linear() = q.normalized().toRotationMatrix();
    // the lowest height at which the part's bounding sphere clears those already placed
    double z = radius + 0.002;
    for (const Pose& other : poses) {
      const double dxy = std::hypot(other.translation().x() - x, other.translation().y() - y);
      const double reach = 2 * radius + config_.drop_height;
      if (dxy < reach)
        z = std::max(z, other.translation().z() + std::sqrt(reach * reach - dxy * dxy));
    }
    X.translation() = Vector3d(x, y, z);
    poses.push_back(X);
  }
  return SetPile(poses, seed, true);
}

core::Result<core::Unit> SimulatedCell::SetPile(const std::vector<Pose>& X_WO, uint64_t seed,
                                                bool settle) {
  BINPICK_THROW_UNLESS(
      static_cast<int>(X_WO.size()) <= config_.num_parts,
      "SetPile: " << X_WO.size() << " poses for a cell of " << config_.num_parts << " parts");
  const auto start = std::chrono::steady_clock::now();
  Impl& im = *impl_;
  mj_resetData(im.m, im.d);
  for (int i = 0; i < config_.num_parts; ++i) {
    const Pose X = i < static_cast<int>(X_WO.size()) ? X_WO[i] : SetAsidePose(i);
    BINPICK_THROW_UNLESS(X.matrix().allFinite(), "SetPile: pose " << i << " is not finite");
    im.SetFree(im.part_qpos[i], im.part_dof[i], X);
  }
  im.SetGripper(ParkedGripperPose(), config_.gripper.preshape_opening);
  mj_forward(im.m, im.d);
  int steps = 0;
  if (settle) {
    const int max_steps = static_cast<int>(config_.settle_time_limit / config_.physics.timestep);
    int calm = 0;
    while (steps < max_steps && calm < 50) {
      mj_step(im.m, im.d);
      ++steps;
      double w = 0;
      const double v = im.MaxPartSpeed(&w);
      calm = (v < config_.settle_speed && w < config_.settle_angular_speed && steps > 100)
                 ? calm + 1
                 : 0;
    }
  }
  mj_copyData(im.pile, im.m, im.d);
  pile_seed_ = seed;
  captures_ = 0;
  last_frame_ = {};
  timings_.settle = Seconds(start);
  timings_.settle_steps = steps;
  RecordPeaks();
  const std::string warnings = im.Warnings();
  if (!warnings.empty()) {
    return core::Result<core::Unit>::Error("MuJoCo flagged the pile's simulation: " + warnings);
  }
  return core::Result<core::Unit>::Ok({});
}

void SimulatedCell::RestorePile() {
  mj_copyData(impl_->d, impl_->m, impl_->pile);
  captures_ = 0;
}

std::vector<Pose> SimulatedCell::PartPoses() const {
  std::vector<Pose> out;
  for (int body : impl_->part_body) out.push_back(impl_->BodyPose(body));
  return out;
}

std::vector<bool> SimulatedCell::PartsInBin() const {
  std::vector<bool> out;
  for (int body : impl_->part_body) {
    const mjtNum* c = impl_->d->xipos + 3 * static_cast<ptrdiff_t>(body);
    out.push_back(config_.bin.Inside(Vector3d(c[0], c[1], c[2])));
  }
  return out;
}

core::CellInfo SimulatedCell::Describe() const {
  core::CellInfo info;
  info.name = name();
  info.simulated = true;
  info.part = config_.part.name;
  info.num_parts = config_.num_parts;
  info.bin = config_.bin;
  info.gripper = config_.gripper;
  info.camera = config_.sensor.camera;
  info.X_WC = config_.X_WC;
  return info;
}

std::optional<core::CaptureTruth> SimulatedCell::LastCaptureTruth() const {
  return core::CaptureTruth{PartPoses(), last_frame_.object};
}

core::Result<core::DepthImage> SimulatedCell::Capture() {
  const auto start = std::chrono::steady_clock::now();
  const core::TriangleMesh ground = core::MakeBoxMesh(Vector3d(3, 3, 0.1));
  const core::TriangleMesh bin = config_.bin.Mesh();
  std::vector<core::PlacedMesh> meshes = {
      {&ground, Pose(Eigen::Translation3d(0, 0, -config_.bin.floor_thickness - 0.05)), -3},
      {&bin, Pose::Identity(), -2}};
  const std::vector<Pose> poses = PartPoses();
  const std::vector<bool> in_bin = PartsInBin();
  for (size_t i = 0; i < poses.size(); ++i) {
    if (in_bin[i]) meshes.push_back({&config_.part.mesh, poses[i], static_cast<int>(i)});
  }
  core::Rng rng(core::SplitMix64(pile_seed_ ^ core::SplitMix64(0xC0FFEEull + captures_)));
  ++captures_;
  last_frame_ = core::RenderDepth(config_.sensor, config_.X_WC, meshes, &rng);
  timings_.capture = Seconds(start);
  return core::Result<core::DepthImage>::Ok(last_frame_.image);
}

std::vector<double> SimulatedCell::VisibleFractions() const {
  if (last_frame_.object.empty()) return {};
  const std::vector<Pose> poses = PartPoses();
  const std::vector<bool> in_bin = PartsInBin();
  std::vector<int> seen(poses.size(), 0);
  for (int32_t id : last_frame_.object) {
    if (id >= 0) ++seen[id];
  }
  std::vector<double> out(poses.size(), 0.0);
  for (size_t i = 0; i < poses.size(); ++i) {
    if (!in_bin[i]) continue;
    // the part alone, noiseless, through the same camera: its full footprint
    const core::PlacedMesh alone{&config_.part.mesh, poses[i], 0};
    const core::DepthFrame f =
        core::RenderDepth(config_.sensor, config_.X_WC, {&alone, 1}, nullptr);
    const auto footprint = std::count(f.object.begin(), f.object.end(), 0);
    if (footprint > 0) out[i] = std::min(1.0, static_cast<double>(seen[i]) / footprint);
  }
  return out;
}

// One pick's simulation: the motion's phases stepped through MuJoCo with the contacts on
// other parts, the force on the hand (the arm's torque limit and collision stop) and the
// target's hold tracked as it goes, then the result it comes to.
class SimulatedCell::PickRun {
 public:
  PickRun(SimulatedCell& cell, const core::PickRequest& request)
      : cell_(cell),
        im_(*cell.impl_),
        g_(cell.config_.gripper),
        mo_(cell.config_.motion),
        ph_(cell.config_.physics),
        dt_(ph_.timestep),
        X_WG_(request.grasp.X_WG),
        target_(request.target),
        window_(std::max(1, static_cast<int>(std::lround(ph_.stop_filter_time / dt_)))),
        recent_(static_cast<size_t>(window_), Vector3d::Zero()) {}

  /// Approach, close, lift, carry out of the bin and hold; false when the collision stop ended
  /// it. Fills the outcome's contacts, approach shortfall, target push and losses.
  bool Motion();
  /// Sets the outcome's result, slip and final opening from the state Motion left.
  void Classify(bool completed);
  /// The frame observer's last frame, at the end of the motion.
  void ObserveEnd() {
    if (cell_.observer_) Observe(core::PickPhase::kTransfer);
  }

  core::PickOutcome out;
  double t = 0;   ///< simulated time so far, s
  int steps = 0;  ///< physics steps so far

 private:
  Vector3d Centre(int part) const {
    const mjtNum* c = im_.d->xipos + 3 * static_cast<ptrdiff_t>(im_.part_body[part]);
    return Vector3d(c[0], c[1], c[2]);
  }
  void Observe(core::PickPhase phase);
  void Step(core::PickPhase phase);
  // at a phase's end: how far each part touched in it moved since its first touch
  void EndPhase(core::PickPhase phase) {
    for (size_t k = 0; k < out.contacts.size(); ++k) {
      if (out.contacts[k].phase != phase) continue;
      out.contacts[k].part_moved = (Centre(out.contacts[k].part) - touched_at_[k]).norm();
    }
  }
  // one phase of the motion; false when the collision stop tripped in it: the arm then halts
  // where the palm is and stays there for 0.1 s while the pile comes to rest against it
  template <typename SetTargets>
  bool Run(core::PickPhase phase, double duration, SetTargets&& set_targets) {
    const int n = std::max(1, static_cast<int>(std::lround(duration / dt_)));
    if (cell_.phase_observer_ && phase != reported_phase_) cell_.phase_observer_(phase, t);
    reported_phase_ = phase;
    for (int k = 1; k <= n && !stopped_; ++k) {
      set_targets(Smooth(static_cast<double>(k) / n));
      Step(phase);
    }
    if (stopped_) {
      im_.SetMocap(im_.BodyPose(im_.palm_body));
      for (int k = 0; k < static_cast<int>(0.1 / dt_); ++k) Step(phase);
    }
    EndPhase(phase);
    return !stopped_;
  }
  void CheckHold(core::PickPhase phase);
  bool Approach(Pose* X_W_reached);

  SimulatedCell& cell_;
  std::optional<core::PickPhase> reported_phase_;  // the last phase told to the phase observer
  Impl& im_;
  const core::GripperModel& g_;
  const PickMotion& mo_;
  const PhysicsSettings& ph_;
  const double dt_;
  const Pose X_WG_;
  const int target_;
  // (finger, part, phase) -> index into out.contacts; the touched part's centre at first touch
  std::map<std::tuple<int, int, int>, size_t> seen_;
  std::vector<Vector3d> touched_at_;
  size_t observed_contacts_ = 0;
  // the arm's collision stop: the external force on the hand (every contact force on the palm
  // and the fingers, summed as vectors in W), averaged over the last `window_` steps
  const int window_;
  std::vector<Vector3d> recent_;
  Vector3d recent_sum_ = Vector3d::Zero();
  double peak_hand_force_ = 0;
  double hand_force_now_ = 0;
  std::optional<core::PickPhase> stopped_;
  bool held_after_close_ = false;
  Pose X_PT_closed_ = Pose::Identity();
  // while the target is held: its slip so far
  std::optional<double> slip_while_held_;
};

void SimulatedCell::PickRun::Observe(core::PickPhase phase) {
  PickFrame f;
  f.time = t;
  f.phase = phase;
  f.X_WP = im_.BodyPose(im_.palm_body);
  f.opening = im_.d->qpos[im_.finger_qpos[0]] + im_.d->qpos[im_.finger_qpos[1]];
  f.X_WO = cell_.PartPoses();
  f.new_contacts.assign(out.contacts.begin() + static_cast<ptrdiff_t>(observed_contacts_),
                        out.contacts.end());
  observed_contacts_ = out.contacts.size();
  cell_.observer_(f);
}

void SimulatedCell::PickRun::Step(core::PickPhase phase) {
  mj_step(im_.m, im_.d);
  Vector3d hand_W = Vector3d::Zero();
  for (int c = 0; c < im_.d->ncon; ++c) {
    const mjContact& con = im_.d->contact[c];
    const bool on1 = im_.geom_finger[con.geom1] != Impl::kNotGripper;
    const bool on2 = im_.geom_finger[con.geom2] != Impl::kNotGripper;
    if (on1 == on2) continue;  // neither geom is the hand's, or both are (internal)
    mjtNum f[6];
    mj_contactForce(im_.m, im_.d, c, f);  // in the contact frame: normal, then two tangents
    const Vector3d f_W = f[0] * Vector3d(con.frame[0], con.frame[1], con.frame[2]) +
                         f[1] * Vector3d(con.frame[3], con.frame[4], con.frame[5]) +
                         f[2] * Vector3d(con.frame[6], con.frame[7], con.frame[8]);
    hand_W += on2 ? f_W : Vector3d(-f_W);  // along the frame on geom2, against it on geom1
    const int finger = im_.geom_finger[on1 ? con.geom1 : con.geom2];
    const int part = im_.geom_part[on1 ? con.geom2 : con.geom1];
    if (part < 0 || part == target_) continue;
    const auto [it, fresh] =
        seen_.emplace(std::tuple{finger, part, static_cast<int>(phase)}, out.contacts.size());
    if (fresh) {
      out.contacts.push_back({finger, part, phase, t + dt_, 0.0, 0.0});
      touched_at_.push_back(Centre(part));
    }
    double& peak = *out.contacts[it->second].peak_force;
    peak = std::max(peak, std::abs(f[0]));
  }
  const size_t slot = static_cast<size_t>(steps % window_);
  recent_sum_ += hand_W - recent_[slot];
  recent_[slot] = hand_W;
  const double hand_force = recent_sum_.norm() / window_;
  peak_hand_force_ = std::max(peak_hand_force_, hand_force);
  hand_force_now_ = hand_force;
  if (ph_.stop_force > 0 && hand_force > ph_.stop_force && !stopped_) stopped_ = phase;
  ++steps;
  t += dt_;
  if (cell_.observer_ && steps % cell_.observe_every_ == 0) Observe(phase);
}

void SimulatedCell::PickRun::CheckHold(core::PickPhase phase) {
  if (!held_after_close_ || out.lost_phase) return;
  if (im_.Held(target_)) {
    const Pose X_PT = im_.BodyPose(im_.palm_body).inverse() * im_.BodyPose(im_.part_body[target_]);
    slip_while_held_ = (X_PT.translation() - X_PT_closed_.translation()).norm();
  } else {
    out.lost_phase = phase;  // the first phase end that finds it lost
    out.lost_slip = slip_while_held_;
  }
}

// approach: from the approach pose to the grasp pose along the approach direction. The arm's
// joint-torque limit: the path advances only while the hand meets less force than the arm can
// push with; where it cannot, the hand stalls and the approach ends short.
bool SimulatedCell::PickRun::Approach(Pose* X_W_reached) {
  const Vector3d target_start = target_ >= 0 ? Centre(target_) : Vector3d::Zero();
  double progress = 0, last_s = 0;
  const bool approached =
      Run(core::PickPhase::kApproach, g_.approach_distance / mo_.approach_speed, [&](double s) {
        if (ph_.arm_force_limit == 0 || hand_force_now_ < ph_.arm_force_limit) {
          progress = std::min(1.0, progress + (s - last_s));
        }
        last_s = s;
        im_.SetMocap(X_WG_ * Eigen::Translation3d(0, 0, -g_.approach_distance * (1 - progress)));
      });
  out.approach_shortfall = g_.approach_distance * (1 - progress);
  // where the arm's path ended: the grasp, or short of it where the hand stalled
  *X_W_reached = X_WG_ * Eigen::Translation3d(0, 0, -*out.approach_shortfall);
  if (target_ >= 0) out.target_push = (Centre(target_) - target_start).norm();
  return approached;
}

bool SimulatedCell::PickRun::Motion() {
  const bool completed = [&] {
    Pose X_W_reached;
    if (!Approach(&X_W_reached)) return false;
    // closing: drive past closed so that each finger presses with its force limit
    for (int k = 0; k < 2; ++k) im_.d->ctrl[im_.actuator[k]] = -Overdrive(ph_);
    if (!Run(core::PickPhase::kClosing, mo_.close_time, [](double) {})) return false;
    held_after_close_ = target_ >= 0 && im_.Held(target_);
    if (held_after_close_) {
      X_PT_closed_ = im_.BodyPose(im_.palm_body).inverse() * im_.BodyPose(im_.part_body[target_]);
      slip_while_held_ = 0.0;
    }
    // lift straight up, then carry along +x out of the bin
    Pose X_W_lift = X_W_reached;
    if (!Run(core::PickPhase::kLift, mo_.lift_time, [&](double s) {
          X_W_lift = X_W_reached;
          X_W_lift.translation().z() += mo_.lift_height * s;
          im_.SetMocap(X_W_lift);
        })) {
      return false;
    }
    CheckHold(core::PickPhase::kLift);
    out.readings.opening_after_lift =
        im_.d->qpos[im_.finger_qpos[0]] + im_.d->qpos[im_.finger_qpos[1]];
    if (!Run(core::PickPhase::kTransfer, mo_.transfer_time, [&](double s) {
          Pose X = X_W_lift;
          X.translation().x() += mo_.transfer_distance * s;
          im_.SetMocap(X);
        })) {
      return false;
    }
    CheckHold(core::PickPhase::kTransfer);
    if (!Run(core::PickPhase::kTransfer, mo_.hold_time, [](double) {})) return false;
    CheckHold(core::PickPhase::kTransfer);
    return true;
  }();
  out.peak_hand_force = peak_hand_force_;
  return completed;
}

void SimulatedCell::PickRun::Classify(bool completed) {
  const bool held = target_ >= 0 && im_.Held(target_);
  bool other_held = false;
  int parts_held = 0;
  for (int i = 0; i < cell_.config_.num_parts; ++i) {
    if (im_.Held(i)) ++parts_held;
    if (i != target_ && im_.Held(i)) {
      if (!other_held) out.held_part = i;
      other_held = true;
    }
  }
  bool outside = false;
  if (target_ >= 0) {
    const mjtNum* c = im_.d->xipos + 3 * static_cast<ptrdiff_t>(im_.part_body[target_]);
    const Eigen::Vector2d half = cell_.config_.bin.OuterHalfSize();
    outside = (std::abs(c[0]) > half.x() || std::abs(c[1]) > half.y()) && c[2] > 0;
  }
  if (!completed) {
    out.result = core::PickResult::kBlocked;
    out.stop_phase = stopped_;
  } else if (held && outside) {
    out.result = core::PickResult::kSuccess;
  } else if (held) {
    out.result = core::PickResult::kStillInBox;
  } else if (other_held) {
    out.result = core::PickResult::kWrongPart;
  } else if (held_after_close_) {
    out.result = core::PickResult::kDropped;
  } else {
    out.result = core::PickResult::kMissed;
  }
  out.success = out.result == core::PickResult::kSuccess;
  if (out.result != core::PickResult::kDropped) {
    out.lost_phase.reset();  // lost for a moment at a phase end, held again at the end
    out.lost_slip.reset();
  }
  if (completed && held_after_close_ && held) {
    const Pose X_PT = im_.BodyPose(im_.palm_body).inverse() * im_.BodyPose(im_.part_body[target_]);
    out.slip_G = X_PT.translation() - X_PT_closed_.translation();
    out.slip = out.slip_G->norm();
    out.slip_angle = Eigen::AngleAxisd(X_PT_closed_.linear().transpose() * X_PT.linear()).angle();
  }
  out.final_opening = im_.d->qpos[im_.finger_qpos[0]] + im_.d->qpos[im_.finger_qpos[1]];
  // what a weight reading at the end of the transfer would see: every part in the hand
  if (completed) out.readings.held_mass = parts_held * cell_.config_.part.Mass();
  out.duration = t;
  // the path a real arm would take, for the pick's cycle time (core::PickCycleTime)
  core::PickPath path;
  path.approach_W = (X_WG_ * Eigen::Translation3d(0, 0, -g_.approach_distance)).translation();
  path.lifted_W = X_WG_.translation() + Vector3d(0, 0, mo_.lift_height);
  path.carried_W = path.lifted_W + Vector3d(mo_.transfer_distance, 0, 0);
  path.approach = g_.approach_distance / mo_.approach_speed;
  path.close = mo_.close_time;
  path.lift = mo_.lift_time;
  path.carry = mo_.transfer_time + mo_.hold_time;
  if (!completed) {  // stopped: the time until the stop, approach and closing alike
    path.stopped = true;
    path.approach = std::min(t, path.approach + path.close);
  }
  out.path = path;
}

core::Result<core::PickOutcome> SimulatedCell::Execute(const core::PickRequest& request) {
  using R = core::Result<core::PickOutcome>;
  const core::GripperModel& g = config_.gripper;
  const core::Grasp& grasp = request.grasp;
  BINPICK_THROW_UNLESS(grasp.X_WG.matrix().allFinite(), "Execute: grasp pose is not finite");
  BINPICK_THROW_UNLESS(
      grasp.preshape_opening > 0 && grasp.preshape_opening <= g.max_opening() + 1e-9,
      "Execute: preshape opening " << grasp.preshape_opening << " m is outside (0, "
                                   << g.max_opening() << "]");
  BINPICK_THROW_UNLESS(request.target >= -1 && request.target < config_.num_parts,
                       "Execute: target " << request.target << " is not a part of this cell (0.."
                                          << config_.num_parts - 1 << " or -1)");
  if (request.target >= 0 && !PartsInBin()[request.target]) {
    return R::Error("part " + std::to_string(request.target) + " is not in the bin");
  }
  const auto start = std::chrono::steady_clock::now();
  Impl& im = *impl_;
  const double dt = config_.physics.timestep;
  const Pose X_WA = grasp.X_WG * Eigen::Translation3d(0, 0, -g.approach_distance);
  im.SetGripper(X_WA, grasp.preshape_opening);
  im.ClearWarnings();
  mj_forward(im.m, im.d);

  PickRun run(*this, request);
  const bool completed = run.Motion();
  run.ObserveEnd();
  run.Classify(completed);
  const std::string warnings = im.Warnings();

  // tidy the cell: parts outside the bin are set aside, the gripper parked, the pile settles
  const std::vector<bool> in_bin = PartsInBin();
  for (int i = 0; i < config_.num_parts; ++i) {
    if (!in_bin[i]) im.SetFree(im.part_qpos[i], im.part_dof[i], SetAsidePose(i));
  }
  im.SetGripper(ParkedGripperPose(), g.preshape_opening);
  mj_forward(im.m, im.d);
  int steps = run.steps;
  int calm = 0;
  for (int k = 0; k < static_cast<int>(0.5 / dt) && calm < 50; ++k) {
    mj_step(im.m, im.d);
    ++steps;
    double w = 0;
    const double v = im.MaxPartSpeed(&w);
    calm = (v < config_.settle_speed && w < config_.settle_angular_speed) ? calm + 1 : 0;
  }
  timings_.execute = Seconds(start);
  timings_.execute_steps = steps;
  RecordPeaks();
  if (!warnings.empty()) return R::Error("MuJoCo flagged the pick's simulation: " + warnings);
  return R::Ok(std::move(run.out));
}

void SimulatedCell::SetFrameObserver(std::function<void(const PickFrame&)> observer,
                                     int every_steps) {
  BINPICK_THROW_UNLESS(every_steps >= 1,
                       "SetFrameObserver: every_steps " << every_steps << " must be >= 1");
  observer_ = std::move(observer);
  observe_every_ = every_steps;
}

void SimulatedCell::RecordPeaks() {
  const mjData* d = impl_->d;
  timings_.peak_contacts = std::max(timings_.peak_contacts, d->maxuse_con);
  timings_.peak_constraints = std::max(timings_.peak_constraints, d->maxuse_efc);
  timings_.peak_stack_bytes =
      std::max(timings_.peak_stack_bytes, static_cast<double>(d->maxuse_stack) * sizeof(mjtNum));
}

std::string CellDescription(const CellConfig& config) {
  std::vector<Pose> aside;
  for (int i = 0; i < config.num_parts; ++i) aside.push_back(SetAsidePose(i));
  std::string text = CellMjcf(config, aside, "");
  const PickMotion& m = config.motion;
  text += "\n<!-- motion " + Num(m.approach_speed) + " " + Num(m.close_time) + " " +
          Num(m.lift_height) + " " + Num(m.lift_time) + " " + Num(m.transfer_distance) + " " +
          Num(m.transfer_time) + " " + Num(m.hold_time) + "; approach " +
          Num(config.gripper.approach_distance) + "; settle " + Num(config.settle_time_limit) +
          " " + Num(config.settle_speed) + " " + Num(config.settle_angular_speed) +
          "; arm force limit " + Num(config.physics.arm_force_limit) + "; collision stop " +
          Num(config.physics.stop_force) + " " + Num(config.physics.stop_filter_time) + " -->\n";
  return text;
}

std::string SimulatedCell::SceneMjcf(const std::string& mesh_file) const {
  return CellMjcf(config_, PartPoses(), mesh_file);
}

}  // namespace binpick::sim
