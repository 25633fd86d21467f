#include "core/swept_volume.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace binpick::core {

SweptVolume::SweptVolume(const GripperModel& g, double preshape_opening, double grasp_opening) {
  BINPICK_THROW_UNLESS(std::isfinite(preshape_opening) && preshape_opening >= 0,
                       "preshape opening must be finite and >= 0, got " << preshape_opening);
  BINPICK_THROW_UNLESS(std::isfinite(grasp_opening) && grasp_opening >= 0,
                       "grasp opening must be finite and >= 0, got " << grasp_opening);
  BINPICK_THROW_UNLESS(grasp_opening <= preshape_opening + 1e-12,
                       "grasp opening " << grasp_opening << " m exceeds the preshape opening "
                                        << preshape_opening << " m");
  margin_ = g.margin;
  bottom_z_ = g.tip_z();
  const double hw = 0.5 * g.finger_width;
  const double inner_pre = 0.5 * preshape_opening;
  const double inner_grasp = 0.5 * grasp_opening;
  const double outer = inner_pre + g.finger_thickness;
  for (int k = 0; k < 2; ++k) {
    const double s = (k == 0) ? 1.0 : -1.0;
    // |y| intervals mapped to the finger's side of the y axis
    auto y_range = [s](double a, double b) { return s > 0 ? std::pair{a, b} : std::pair{-b, -a}; };
    const auto [ay0, ay1] = y_range(inner_pre, outer);
    approach_[k] = Box{{-hw, ay0, g.finger_base_z - g.approach_distance}, {hw, ay1, bottom_z_}};
    const auto [cy0, cy1] = y_range(inner_grasp, outer);
    closing_[k] = Box{{-hw, cy0, g.finger_base_z}, {hw, cy1, bottom_z_}};
    approach_inflated_[k] = approach_[k].Inflated(margin_);
    closing_inflated_[k] = closing_[k].Inflated(margin_);
  }
}

std::optional<VolumePoint> SweptVolume::ClassifyFinger(int k, const Eigen::Vector3d& p) const {
  const Box& a = approach_inflated_[k];
  const Box& c = closing_inflated_[k];
  const bool in_a = a.Contains(p);
  const bool in_c = c.Contains(p);
  if (!in_a && !in_c) return std::nullopt;
  // the y-line through p meets the finger volume in one interval: the union of the y ranges of
  // the boxes whose (x, z) extent contains p (both share the finger's outer face, so they overlap)
  auto covers_xz = [&p](const Box& b) {
    return p.x() >= b.lo.x() && p.x() <= b.hi.x() && p.z() >= b.lo.z() && p.z() <= b.hi.z();
  };
  double y_lo = INFINITY;
  double y_hi = -INFINITY;
  for (const Box* b : {&a, &c}) {
    if (covers_xz(*b)) {
      y_lo = std::min(y_lo, b->lo.y());
      y_hi = std::max(y_hi, b->hi.y());
    }
  }
  BINPICK_DEMAND(y_lo <= p.y() && p.y() <= y_hi);
  VolumePoint out;
  out.finger = k == 0 ? Finger::kPlusY : Finger::kMinusY;
  // the inflated interval less the margin is the nominal one
  out.d = std::max(0.0, std::min(p.y() - y_lo, y_hi - p.y()) - margin_);
  out.h = std::max(0.0, bottom_z_ - p.z());
  return out;
}

std::optional<VolumePoint> SweptVolume::Classify(const Eigen::Vector3d& p_G) const {
  const int preferred = p_G.y() >= 0 ? 0 : 1;
  if (auto v = ClassifyFinger(preferred, p_G)) return v;
  return ClassifyFinger(1 - preferred, p_G);
}

}  // namespace binpick::core
