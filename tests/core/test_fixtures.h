#pragma once
// Analytic fixtures shared by the core tests.

#include <cstdint>
#include <cstring>
#include <vector>

#include <zlib.h>

#include "core/gripper_model.h"

namespace binpick::core::testing {

// A gripper with round numbers, so that the swept volume's boxes are known by heart (grasp
// frame G, metres): +y finger approach box x [-0.01, 0.01], y [0.03, 0.04], z [0.05, 0.14];
// closing box y [0.015, 0.04], z [0.10, 0.14] for a grasp opening of 0.03; bottom z = 0.14.
inline GripperModel RoundGripper() {
  GripperModel g;
  g.name = "round";
  g.finger_width = 0.02;
  g.finger_thickness = 0.01;
  g.finger_length = 0.04;
  g.finger_base_z = 0.10;
  g.preshape_opening = 0.06;
  g.approach_distance = 0.05;
  g.margin = 0.002;
  g.closed_half_opening = 0.0;
  g.link_length = 0.04;
  g.min_joint_angle = 0.0;
  g.max_joint_angle = 1.2;
  return g;
}

inline constexpr double kGraspOpening = 0.03;

// Rewrites the CRC-32 that ends a model's bytes (core::Discriminator::Serialize) after a test
// changed a field, so that reading reaches the field's own check.
inline void ResealModel(std::vector<uint8_t>& bytes) {
  const uint32_t crc = static_cast<uint32_t>(
      crc32(crc32(0L, Z_NULL, 0), bytes.data(), static_cast<uInt>(bytes.size() - 4)));
  std::memcpy(bytes.data() + bytes.size() - 4, &crc, 4);
}

}  // namespace binpick::core::testing
