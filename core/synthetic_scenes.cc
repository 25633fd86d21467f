#include "core/synthetic_scenes.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace binpick::core {

namespace {

// the entry distance of the downward ray from (x, y, z0) into `box`, or nullopt (slab test)
std::optional<double> RayHitTop(const SceneBox& box, double x, double y, double z0) {
  const Pose X_BW = box.X_WB.inverse();
  const Eigen::Vector3d o = X_BW * Eigen::Vector3d(x, y, z0);
  const Eigen::Vector3d dir = X_BW.linear() * Eigen::Vector3d(0, 0, -1);
  double t0 = -INFINITY;
  double t1 = INFINITY;
  for (int a = 0; a < 3; ++a) {
    const double half = 0.5 * box.size[a];
    if (std::abs(dir[a]) < 1e-12) {
      if (std::abs(o[a]) > half) return std::nullopt;
      continue;
    }
    double ta = (-half - o[a]) / dir[a];
    double tb = (half - o[a]) / dir[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (t0 > t1 || t1 < 0) return std::nullopt;
  return std::max(t0, 0.0);
}

Pose MakePose(const Eigen::Vector3d& p, double roll_x, double yaw_z) {
  Pose X = Pose::Identity();
  X.linear() = (Eigen::AngleAxisd(yaw_z, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(roll_x, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  X.translation() = p;
  return X;
}

}  // namespace

std::optional<double> TopSurfaceHeight(const std::vector<SceneBox>& boxes, double x, double y) {
  constexpr double kTop = 1.0;
  std::optional<double> best;
  for (const SceneBox& b : boxes) {
    if (auto t = RayHitTop(b, x, y, kTop)) {
      const double z = kTop - *t;
      if (z > 0 && (!best || z > *best)) best = z;
    }
  }
  return best;
}

SyntheticTrial MakeSyntheticTrial(const GripperModel& gripper, const SyntheticSceneConfig& config,
                                  Rng& rng) {
  BINPICK_THROW_UNLESS(config.pixel_pitch > 0.0002 && config.pixel_pitch < 0.05,
                       "pixel_pitch must be in (0.0002, 0.05) m, got " << config.pixel_pitch);
  BINPICK_THROW_UNLESS(config.label_noise >= 0 && config.label_noise <= 0.5,
                       "label_noise must be in [0, 0.5], got " << config.label_noise);
  SyntheticTrial trial;
  // the target: a box resting on the floor, grasped across its y extent from above
  const double width = UniformReal(rng, 0.45, 0.8) * gripper.preshape_opening;
  const double height = UniformReal(rng, 0.02, 0.04);
  trial.target.size = {UniformReal(rng, 0.03, 0.06), width, height};
  trial.target.X_WB = MakePose({0, 0, 0.5 * height}, 0, 0);

  // grasp frame: z_G = −z_W (approach down), y_G = y_W, x_G = y_G × z_G = −x_W;
  // finger tips end at mid-height of the target
  const double grip_z = 0.5 * height;
  trial.grasp.X_WG = Pose::Identity();
  trial.grasp.X_WG.linear() << -1, 0, 0, 0, 1, 0, 0, 0, -1;
  trial.grasp.X_WG.translation() = Eigen::Vector3d(0, 0, grip_z + gripper.tip_z());
  trial.grasp.preshape_opening = gripper.preshape_opening;
  trial.grasp.grasp_opening = width;

  // neighbours beside each finger, and the contact rule's verdict per finger
  bool fails = false;
  const double finger_inner = 0.5 * width;  // at the grasp
  const double finger_outer = 0.5 * gripper.preshape_opening + gripper.finger_thickness;
  for (const double side : {1.0, -1.0}) {
    if (UniformUnit(rng) >= config.neighbour_probability) continue;
    SceneBox n1;
    const double n1_width = UniformReal(rng, 0.02, 0.04);
    const double n1_height = UniformReal(rng, 0.012, 0.05);
    const double tilt = UniformReal(rng, -0.6, 0.6);  // roll about x [rad]
    // the neighbour's near face lands between the target's face and beyond the finger's path
    const double near_face = finger_inner + UniformReal(rng, 0.0, 0.036);
    n1.size = {UniformReal(rng, 0.03, 0.06), n1_width, n1_height};
    const double centre_y = side * (near_face + 0.5 * n1_width);
    const double lift = 0.5 * (std::abs(std::sin(tilt)) * n1_width + std::cos(tilt) * n1_height);
    n1.X_WB = MakePose({UniformReal(rng, -0.01, 0.01), centre_y, lift}, tilt, 0);
    trial.neighbours.push_back(n1);

    bool blocked = false;
    double blocker_gap = 0;
    if (UniformUnit(rng) < config.blocker_probability) {
      SceneBox n2;
      blocker_gap = UniformReal(rng, 0.0, 0.01);
      const double n2_width = UniformReal(rng, 0.02, 0.04);
      const double n2_height = UniformReal(rng, 0.015, 0.045);
      n2.size = {UniformReal(rng, 0.03, 0.06), n2_width, n2_height};
      const double n1_far = near_face + n1_width + 0.5 * std::abs(std::sin(tilt)) * n1_height;
      n2.X_WB = MakePose({UniformReal(rng, -0.01, 0.01),
                          side * (n1_far + blocker_gap + 0.5 * n2_width), 0.5 * n2_height},
                         0, 0);
      trial.neighbours.push_back(n2);
      blocked = true;
    }

    // contact rule (docs/learning.md): the finger's path is |y| in [finger_inner, finger_outer]
    // and it descends to grip_z; the neighbour intrudes by `intrusion` above the tip's depth
    const double intrusion = finger_outer - near_face;
    const double rise = 2.0 * lift - grip_z;  // the neighbour's top above the final tip height
    if (intrusion <= 0 || rise <= 0) continue;
    // the top face's outward slope: positive when it falls away from the target, so a
    // descending finger wedges the neighbour outward
    const double outward_slope = side * std::sin(tilt);
    const bool grazing = intrusion < 0.35 * gripper.finger_thickness;
    const bool wedges_out = outward_slope > std::sin(0.2);
    const double push_needed = intrusion;
    const bool can_move = !blocked || blocker_gap > push_needed;
    if (!(can_move && (grazing || wedges_out || rise < 0.004))) fails = true;
  }
  trial.rule_label = fails ? -1 : 1;
  trial.label = UniformUnit(rng) < config.label_noise ? -trial.rule_label : trial.rule_label;

  // the sensor: a top-down orthographic ray grid over the scene with depth noise
  std::vector<SceneBox> all = trial.neighbours;
  all.push_back(trial.target);
  const double half_x = 0.05;
  const double half_y = 0.09;
  for (double y = -half_y; y <= half_y + 1e-9; y += config.pixel_pitch) {
    for (double x = -half_x; x <= half_x + 1e-9; x += config.pixel_pitch) {
      const std::optional<double> z = TopSurfaceHeight(all, x, y);
      const double surface = z.value_or(0.0);  // the floor where no part is hit
      const double noisy = surface + config.depth_noise * StandardNormal(rng);
      trial.cloud_W.emplace_back(static_cast<float>(x), static_cast<float>(y),
                                 static_cast<float>(noisy));
    }
  }
  return trial;
}

}  // namespace binpick::core
