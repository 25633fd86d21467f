#include "core/arm_kinematics.h"

#include <cmath>
#include <numbers>

#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_lma.hpp>

#include "core/error.h"

namespace binpick::core {
namespace {

KDL::Vector ToKdl(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

KDL::Frame ToKdl(const Pose& X) {
  const Eigen::Matrix3d& R = X.linear();
  return KDL::Frame(KDL::Rotation(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0),
                                  R(2, 1), R(2, 2)),
                    ToKdl(X.translation()));
}

Pose FromKdl(const KDL::Frame& f) {
  Pose X = Pose::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) X.linear()(r, c) = f.M(r, c);
    X.translation()[r] = f.p(r);
  }
  return X;
}

// the angle in [lower, upper] equal to q modulo 2π, if any
std::optional<double> IntoRange(double q, double lower, double upper) {
  const double two_pi = 2 * std::numbers::pi;
  double v = std::fmod(q - lower, two_pi);
  if (v < 0) v += two_pi;
  v += lower;
  if (v <= upper + 1e-9) return std::min(v, upper);
  return std::nullopt;
}

}  // namespace

struct ArmKinematics::Impl {
  KDL::Chain chain;
};

ArmModel ArmModel::HiroNxLeftArm() {
  ArmModel m;
  m.name = "hironx-left-arm-equivalent";
  // the chest (arm base) 0.42 m behind the bin centre and 0.25 m above its floor, facing +x
  m.X_WB = Pose(Eigen::Translation3d(-0.42, 0.0, 0.25));
  const double deg = std::numbers::pi / 180;
  m.joints = {
      {"LARM_JOINT0", {0.04, 0.135, 0.1015}, Eigen::Vector3d::UnitZ(), -88 * deg, 88 * deg},
      {"LARM_JOINT1", {0, 0, 0.066}, Eigen::Vector3d::UnitY(), -140 * deg, 60 * deg},
      {"LARM_JOINT2", {0, 0.095, -0.25}, Eigen::Vector3d::UnitY(), -158 * deg, 0 * deg},
      {"LARM_JOINT3", {0.1805, 0, -0.03}, Eigen::Vector3d::UnitX(), -165 * deg, 165 * deg},
      {"LARM_JOINT4", {0.1495, 0, 0}, Eigen::Vector3d::UnitY(), -100 * deg, 100 * deg},
      {"LARM_JOINT5", {0, 0, -0.1335}, Eigen::Vector3d::UnitZ(), -163 * deg, 163 * deg},
  };
  // G: approach (z_G) along the last link's −z, the fingers closing along its y
  m.X_LG = Pose::Identity();
  m.X_LG.linear() = Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()).matrix();
  m.rest = {0, -45 * deg, -90 * deg, 0, 45 * deg, 0};
  return m;
}

void ArmModel::Validate() const {
  BINPICK_THROW_UNLESS(!joints.empty(), "arm '" << name << "' has no joints");
  BINPICK_THROW_UNLESS(rest.size() == joints.size(), "arm '" << name << "' rest has " << rest.size()
                                                             << " angles for " << joints.size()
                                                             << " joints");
  for (size_t i = 0; i < joints.size(); ++i) {
    const ArmJoint& j = joints[i];
    BINPICK_THROW_UNLESS(j.offset.allFinite() && std::abs(j.axis.norm() - 1) < 1e-9,
                         "arm joint " << j.name << ": offset must be finite and axis unit");
    BINPICK_THROW_UNLESS(j.lower < j.upper, "arm joint " << j.name << ": limits [" << j.lower
                                                         << ", " << j.upper << "] are empty");
    BINPICK_THROW_UNLESS(
        rest[i] >= j.lower && rest[i] <= j.upper,
        "arm joint " << j.name << ": rest angle " << rest[i] << " is outside its limits");
  }
  BINPICK_THROW_UNLESS(X_WB.matrix().allFinite() && X_LG.matrix().allFinite(),
                       "arm '" << name << "' base or tool pose is not finite");
}

ArmKinematics::ArmKinematics(ArmModel model) : model_(std::move(model)), impl_(new Impl) {
  model_.Validate();
  for (const ArmJoint& j : model_.joints) {
    // KDL segment: joint at the segment's start, then the tip frame; we put the translation
    // into a fixed segment before each joint
    impl_->chain.addSegment(
        KDL::Segment(KDL::Joint(KDL::Joint::Fixed), KDL::Frame(ToKdl(j.offset))));
    impl_->chain.addSegment(
        KDL::Segment(KDL::Joint(KDL::Vector::Zero(), ToKdl(j.axis), KDL::Joint::RotAxis)));
  }
  impl_->chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::Fixed), ToKdl(model_.X_LG)));
}

ArmKinematics::~ArmKinematics() { delete impl_; }

Pose ArmKinematics::Forward(std::span<const double> q) const {
  BINPICK_THROW_UNLESS(q.size() == model_.joints.size(), "Forward: " << q.size() << " angles for "
                                                                     << model_.joints.size()
                                                                     << " joints");
  KDL::JntArray a(static_cast<unsigned>(q.size()));
  for (size_t i = 0; i < q.size(); ++i) a(static_cast<unsigned>(i)) = q[i];
  // a copy per call: KDL's joints cache their last pose in mutable members, so solvers sharing
  // one chain across threads race (and make IK's answers depend on the threads' timing)
  const KDL::Chain chain = impl_->chain;
  KDL::ChainFkSolverPos_recursive fk(chain);
  KDL::Frame f;
  fk.JntToCart(a, f);
  return model_.X_WB * FromKdl(f);
}

std::optional<std::vector<double>> ArmKinematics::Solve(const Pose& X_WG,
                                                        std::span<const double> seed) const {
  BINPICK_THROW_UNLESS(X_WG.matrix().allFinite(), "Solve: the target pose is not finite");
  const size_t n = model_.joints.size();
  BINPICK_THROW_UNLESS(seed.empty() || seed.size() == n,
                       "Solve: seed has " << seed.size() << " angles for " << n << " joints");
  // the target's rotation made orthonormal: a pose estimated in floats is off by ~1e-5, and
  // the solver, asked to match it to 1e-10, would never converge on a rotation no arm reaches
  Pose X_WG_target = X_WG;
  X_WG_target.linear() = Eigen::Quaterniond(X_WG.linear()).normalized().toRotationMatrix();
  const KDL::Frame target = ToKdl(model_.X_WB.inverse() * X_WG_target);
  // weights: metres and radians alike (0.1 rad ~ 10 cm would favour position)
  Eigen::Matrix<double, 6, 1> weights;
  weights << 1, 1, 1, 0.1, 0.1, 0.1;
  const KDL::Chain chain = impl_->chain;  // per call, as in Forward
  KDL::ChainIkSolverPos_LMA ik(chain, weights, 1e-10, 300);
  std::vector<std::vector<double>> seeds;
  if (!seed.empty()) seeds.emplace_back(seed.begin(), seed.end());
  seeds.push_back(model_.rest);
  // variants: the first (yaw) joint towards the target, and the wrist turned both ways
  const Eigen::Vector3d p_B = model_.X_WB.inverse() * X_WG.translation();
  for (double wrist : {0.0, 1.5, -1.5}) {
    std::vector<double> s = model_.rest;
    s[0] = std::clamp(std::atan2(p_B.y(), p_B.x()), model_.joints[0].lower, model_.joints[0].upper);
    s[n - 1] = std::clamp(wrist, model_.joints[n - 1].lower, model_.joints[n - 1].upper);
    seeds.push_back(s);
  }
  KDL::JntArray in(static_cast<unsigned>(n)), out(static_cast<unsigned>(n));
  for (const std::vector<double>& s : seeds) {
    for (size_t i = 0; i < n; ++i) in(static_cast<unsigned>(i)) = s[i];
    if (ik.CartToJnt(in, target, out) < 0) continue;
    std::vector<double> q(n);
    bool within = true;
    for (size_t i = 0; i < n && within; ++i) {
      const auto v =
          IntoRange(out(static_cast<unsigned>(i)), model_.joints[i].lower, model_.joints[i].upper);
      within = v.has_value();
      if (v) q[i] = *v;
    }
    if (!within) continue;
    const Pose reached = Forward(q);
    const double dp = (reached.translation() - X_WG_target.translation()).norm();
    const double dr =
        Eigen::AngleAxisd(reached.linear().transpose() * X_WG_target.linear()).angle();
    if (dp < 5e-4 && dr < 5e-4) return q;
  }
  return std::nullopt;
}

}  // namespace binpick::core
