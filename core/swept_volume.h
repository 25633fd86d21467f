#pragma once
/// @file
/// The swept volume of finger motion (paper IV-A), defined exactly in docs/swept-volume.md.
/// Everything here is in the grasp frame G (z approach, y closing, x = y × z) in metres.

#include <array>
#include <optional>

#include "core/geometry.h"
#include "core/gripper_model.h"

namespace binpick::core {

/// Which finger: +1 is the finger on the +y side, −1 the one on the −y side.
enum class Finger : int { kPlusY = 1, kMinusY = -1 };

/// A point of the cloud found inside a finger's swept volume, with its paper coordinates.
struct VolumePoint {
  Finger finger = Finger::kPlusY;
  double d = 0;  ///< distance to the nearer y-boundary of the (nominal) finger volume [m], >= 0
  double h = 0;  ///< distance to the bottom (finger-tip face) of the finger volume [m], >= 0
};

/// The swept volume of both fingers for one grasp, as axis-aligned boxes in G.
///
/// Finger s (s = ±1) sweeps
/// - during approach: |y| in [o_p/2, o_p/2 + t], z in [z_b − a, z_t];
/// - during closing:  |y| in [o_g/2, o_p/2 + t], z in [z_b, z_t];
/// with x in [−w/2, w/2], o_p / o_g the preshape / grasp openings, t the finger thickness,
/// z_b the finger root, z_t = z_b + length the tip, a the approach distance. Membership uses
/// these boxes inflated by the margin m on every side; d and h are measured to the nominal
/// (un-inflated) boundary and clamped at 0, so points in the margin band have d = 0 or h = 0.
class SweptVolume {
 public:
  /// @throws std::invalid_argument if an opening is negative or not finite, or the grasp
  ///   opening exceeds the preshape opening.
  SweptVolume(const GripperModel& gripper, double preshape_opening, double grasp_opening);

  /// Nominal approach-sweep box of finger `f` in G.
  const Box& approach_box(Finger f) const { return approach_[Index(f)]; }
  /// Nominal closing-sweep box of finger `f` in G.
  const Box& closing_box(Finger f) const { return closing_[Index(f)]; }
  /// The approach-sweep box of finger `f` inflated by the margin.
  const Box& inflated_approach_box(Finger f) const { return approach_inflated_[Index(f)]; }
  /// The closing-sweep box of finger `f` inflated by the margin.
  const Box& inflated_closing_box(Finger f) const { return closing_inflated_[Index(f)]; }
  /// The margin m [m].
  double margin() const { return margin_; }
  /// z of the volume's bottom face (the finger tips at the grasp) [m].
  double bottom_z() const { return bottom_z_; }

  /// Classifies a point given in G: nullopt when it is in neither finger's inflated volume.
  /// A point in both (possible only when the grasp opening is below 2 m) goes to the finger
  /// on its side of y = 0.
  std::optional<VolumePoint> Classify(const Eigen::Vector3d& p_G) const;

 private:
  static int Index(Finger f) { return f == Finger::kPlusY ? 0 : 1; }
  // d and h of p_G with respect to finger index k, or nullopt when outside its inflated volume
  std::optional<VolumePoint> ClassifyFinger(int k, const Eigen::Vector3d& p_G) const;

  std::array<Box, 2> approach_;
  std::array<Box, 2> closing_;
  std::array<Box, 2> approach_inflated_;
  std::array<Box, 2> closing_inflated_;
  double margin_ = 0;
  double bottom_z_ = 0;
};

}  // namespace binpick::core
