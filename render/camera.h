#pragma once
/// @file
/// The orbit camera of the 3D view and of snapshots, and its mouse actions (pure math, no GL:
/// the GUI's camera handling is testable without pixels). World frame W is z up.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/geometry.h"

namespace binpick::render {

/// The standard views of a trial.
enum class ViewPreset {
  kTop,    ///< straight down along −z, image x along W's x (as the bin's camera sees it)
  kFront,  ///< from −y, 35° above the horizon
  kGrasp,  ///< close to the chosen grasp, across its closing plane (both fingers side by side)
};

/// A camera orbiting a target point: eye = target + distance · (direction given by yaw and
/// pitch). Angles in radians, lengths in metres, frame W.
struct OrbitCamera {
  Eigen::Vector3d target = Eigen::Vector3d::Zero();  ///< the point looked at [m, W]
  double distance = 0.5;                             ///< eye to target [m], > 0
  double yaw = 0;               ///< azimuth of the eye about W's z, from −y towards +x [rad]
  double pitch = 0.6;           ///< elevation of the eye above the target's horizontal plane [rad]
  double fov_y = 0.7;           ///< vertical field of view [rad]
  double near_fraction = 0.01;  ///< near plane = distance · near_fraction

  bool operator==(const OrbitCamera&) const = default;

  /// The eye position [m, W].
  Eigen::Vector3d Eye() const;
  /// The camera's unit right, up and forward (eye → target) axes in W.
  Eigen::Matrix3d Axes() const;
  /// The OpenGL view matrix (W → eye, eye looking along −z).
  Eigen::Matrix4f View() const;
  /// The OpenGL projection matrix for width / height `aspect`; far = near-to-far covering
  /// 100 · distance.
  Eigen::Matrix4f Projection(double aspect) const;

  /// Left-drag: turns the eye about the target by `dx`, `dy` pixels (0.01 rad a pixel); the
  /// pitch stays within ±89.5°.
  void Orbit(double dx_px, double dy_px);
  /// Middle-drag: moves target and eye so that the point under the cursor follows it, in a
  /// view `viewport_height_px` tall.
  void Pan(double dx_px, double dy_px, double viewport_height_px);
  /// Wheel: moves the eye towards (`steps` > 0) or away from the world point `toward`, by
  /// 15 % of the distance a step; the target moves with it so that the point under the
  /// cursor stays put.
  void Zoom(double steps, const Eigen::Vector3d& toward);
  /// The world ray through pixel (x, y) of a width × height view (0, 0 top left): origin
  /// at the eye, unit direction.
  std::pair<Eigen::Vector3d, Eigen::Vector3d> Ray(double x_px, double y_px, double width_px,
                                                  double height_px) const;

  /// A camera looking at `bounds` from the preset's direction, at a distance where the whole
  /// box fits a view of `aspect` (width / height).
  /// @throws std::invalid_argument if the box is empty or not finite.
  static OrbitCamera Fit(const core::Box& bounds, ViewPreset preset, double aspect);
};

}  // namespace binpick::render
