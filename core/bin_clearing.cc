#include "core/bin_clearing.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "core/error.h"

namespace binpick::core {

bool NearGrasp(const Grasp& a, const Grasp& b, const GraspNeighbourhood& near) {
  BINPICK_THROW_UNLESS(std::isfinite(near.position) && near.position >= 0,
                       "grasp neighbourhood position must be >= 0 m, got " << near.position);
  BINPICK_THROW_UNLESS(std::isfinite(near.angle) && near.angle >= 0,
                       "grasp neighbourhood angle must be >= 0 rad, got " << near.angle);
  if ((a.X_WG.translation() - b.X_WG.translation()).norm() > near.position) return false;
  const Eigen::Matrix3d R_ab = a.X_WG.linear().transpose() * b.X_WG.linear();
  const double angle = Eigen::AngleAxisd(R_ab).angle();
  // the same grasp with the fingers swapped: turned by π about the approach axis z
  const Eigen::Matrix3d flip =
      Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitZ()).matrix();
  const double flipped = Eigen::AngleAxisd(R_ab * flip).angle();
  return std::min(angle, flipped) <= near.angle;
}

bool NearAnyGrasp(const Grasp& g, std::span<const Grasp> failed, const GraspNeighbourhood& near) {
  return std::any_of(failed.begin(), failed.end(),
                     [&](const Grasp& f) { return NearGrasp(g, f, near); });
}

DepthChange RegionChange(const DepthImage& before, const DepthImage& after,
                         const Eigen::Vector3d& centre_W, const PileChangeThresholds& t) {
  before.Validate();
  after.Validate();
  BINPICK_THROW_UNLESS(SameCamera(before, after),
                       "RegionChange: the two frames are not of the same camera");
  BINPICK_THROW_UNLESS(std::isfinite(t.radius) && t.radius >= 0,
                       "region radius must be >= 0 m, got " << t.radius);
  BINPICK_THROW_UNLESS(std::isfinite(t.depth_tolerance) && t.depth_tolerance >= 0,
                       "depth tolerance must be >= 0 m, got " << t.depth_tolerance);
  DepthChange out;
  const std::vector<Eigen::Vector3f> cloud = DepthImageToCloud(before);
  const std::vector<int> pixel = CloudPixels(before);
  const double r2 = t.radius * t.radius;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector2d dxy = cloud[i].cast<double>().head<2>() - centre_W.head<2>();
    if (dxy.squaredNorm() > r2) continue;
    ++out.pixels;
    const size_t p = static_cast<size_t>(pixel[i]);
    const uint16_t now = after.depth[p];
    const double moved = std::abs(static_cast<double>(now) - before.depth[p]) * before.depth_unit;
    if (now == 0 || moved > t.depth_tolerance) ++out.changed;
  }
  return out;
}

double FreeMoveSeconds(const ArmClass& arm, double distance) {
  BINPICK_THROW_UNLESS(arm.tool_speed > 0 && arm.tool_accel > 0,
                       "arm speed and acceleration must be > 0, got " << arm.tool_speed << " m/s, "
                                                                      << arm.tool_accel << " m/s²");
  if (!(distance > 0)) return 0;
  const double v = arm.tool_speed, a = arm.tool_accel;
  const double ramp = v * v / a;  // the distance of accelerating to v and back to rest
  const double moving = distance >= ramp ? distance / v + v / a : 2 * std::sqrt(distance / a);
  return moving + arm.settle;
}

CycleTime PickCycleTime(const ArmClass& arm, const PickPath& path) {
  CycleTime t;
  // from the place station, where the previous pick ended, to the approach pose, then guarded
  t.approach = FreeMoveSeconds(arm, (path.approach_W - arm.place_W).norm()) + path.approach;
  double last_leg = 0;  // out of the camera's view: the capture runs meanwhile
  if (path.stopped) {   // backed out along the approach at its speed, then to the station
    last_leg = FreeMoveSeconds(arm, (arm.place_W - path.approach_W).norm());
    t.back = path.approach + last_leg;
  } else {
    t.close = path.close;
    t.lift = path.lift;
    if (path.empty_after_lift) {  // nothing in the hand: straight back, clear of the camera
      last_leg = t.back = FreeMoveSeconds(arm, (arm.place_W - path.lifted_W).norm());
    } else {
      last_leg = FreeMoveSeconds(arm, (arm.place_W - path.carried_W).norm()) + arm.release;
      t.transfer = path.carry + last_leg;
    }
  }
  t.capture = std::max(0.0, arm.capture - last_leg);
  return t;
}

}  // namespace binpick::core
