#include "render/camera.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "core/error.h"

namespace binpick::render {
namespace {
constexpr double kMaxPitch = 89.5 * std::numbers::pi / 180;
}  // namespace

Eigen::Vector3d OrbitCamera::Eye() const {
  const Eigen::Vector3d dir(std::cos(pitch) * std::sin(yaw), -std::cos(pitch) * std::cos(yaw),
                            std::sin(pitch));
  return target + distance * dir;
}

Eigen::Matrix3d OrbitCamera::Axes() const {
  const Eigen::Vector3d forward = (target - Eye()).normalized();
  // right is horizontal (yaw only), so the view never rolls, even looking straight down
  const Eigen::Vector3d right(std::cos(yaw), std::sin(yaw), 0);
  const Eigen::Vector3d up = right.cross(forward).normalized();
  Eigen::Matrix3d m;
  m.col(0) = right;
  m.col(1) = up;
  m.col(2) = forward;
  return m;
}

Eigen::Matrix4f OrbitCamera::View() const {
  const Eigen::Matrix3d a = Axes();
  const Eigen::Vector3d eye = Eye();
  Eigen::Matrix4d v = Eigen::Matrix4d::Identity();
  v.block<1, 3>(0, 0) = a.col(0).transpose();
  v.block<1, 3>(1, 0) = a.col(1).transpose();
  v.block<1, 3>(2, 0) = -a.col(2).transpose();
  v(0, 3) = -a.col(0).dot(eye);
  v(1, 3) = -a.col(1).dot(eye);
  v(2, 3) = a.col(2).dot(eye);
  return v.cast<float>();
}

Eigen::Matrix4f OrbitCamera::Projection(double aspect) const {
  const double n = distance * near_fraction;
  const double f = distance * 100;
  const double t = 1.0 / std::tan(fov_y / 2);
  Eigen::Matrix4d p = Eigen::Matrix4d::Zero();
  p(0, 0) = t / aspect;
  p(1, 1) = t;
  p(2, 2) = (f + n) / (n - f);
  p(2, 3) = 2 * f * n / (n - f);
  p(3, 2) = -1;
  return p.cast<float>();
}

void OrbitCamera::Orbit(double dx_px, double dy_px) {
  yaw -= 0.01 * dx_px;
  pitch = std::clamp(pitch + 0.01 * dy_px, -kMaxPitch, kMaxPitch);
}

void OrbitCamera::Pan(double dx_px, double dy_px, double viewport_height_px) {
  BINPICK_THROW_UNLESS(viewport_height_px > 0,
                       "viewport height must be > 0, got " << viewport_height_px);
  const double metres_per_px = 2 * distance * std::tan(fov_y / 2) / viewport_height_px;
  const Eigen::Matrix3d a = Axes();
  target += metres_per_px * (-dx_px * a.col(0) + dy_px * a.col(1));
}

void OrbitCamera::Zoom(double steps, const Eigen::Vector3d& toward) {
  const double factor = std::pow(0.85, steps);
  const Eigen::Vector3d eye = Eye();
  const Eigen::Vector3d forward = (target - eye).normalized();
  const Eigen::Vector3d new_eye = toward + (eye - toward) * factor;
  distance = std::max(distance * factor, 1e-4);
  target = new_eye + distance * forward;  // same direction: the view only scales about `toward`
}

std::pair<Eigen::Vector3d, Eigen::Vector3d> OrbitCamera::Ray(double x_px, double y_px,
                                                             double width_px,
                                                             double height_px) const {
  BINPICK_THROW_UNLESS(width_px > 0 && height_px > 0,
                       "view size must be > 0, got " << width_px << "x" << height_px);
  const double t = std::tan(fov_y / 2);
  const double ndc_x = 2 * (x_px + 0.5) / width_px - 1;
  const double ndc_y = 1 - 2 * (y_px + 0.5) / height_px;
  const Eigen::Matrix3d a = Axes();
  const Eigen::Vector3d dir =
      (a.col(2) + ndc_x * t * (width_px / height_px) * a.col(0) + ndc_y * t * a.col(1))
          .normalized();
  return {Eye(), dir};
}

OrbitCamera OrbitCamera::Fit(const core::Box& bounds, ViewPreset preset, double aspect) {
  BINPICK_THROW_UNLESS(bounds.lo.allFinite() && bounds.hi.allFinite() &&
                           (bounds.hi.array() >= bounds.lo.array()).all(),
                       "cannot fit a camera to an empty or non-finite box");
  BINPICK_THROW_UNLESS(aspect > 0 && std::isfinite(aspect), "aspect must be > 0, got " << aspect);
  OrbitCamera c;
  c.target = (bounds.lo + bounds.hi) / 2;
  switch (preset) {
    case ViewPreset::kTop:
      c.yaw = 0;
      c.pitch = kMaxPitch;
      break;
    case ViewPreset::kFront:
      c.yaw = 0;
      c.pitch = 35 * std::numbers::pi / 180;
      break;
    case ViewPreset::kGrasp:
      c.yaw = 0.5;
      c.pitch = 25 * std::numbers::pi / 180;
      break;
  }
  // the nearest distance at which every corner of the box is inside the view, plus 4 %
  const Eigen::Matrix3d axes = c.Axes();
  const double ty = std::tan(c.fov_y / 2), tx = ty * aspect;
  double d = 1e-3;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d corner(i & 1 ? bounds.hi.x() : bounds.lo.x(),
                                 i & 2 ? bounds.hi.y() : bounds.lo.y(),
                                 i & 4 ? bounds.hi.z() : bounds.lo.z());
    const Eigen::Vector3d q = axes.transpose() * (corner - c.target);
    d = std::max({d, std::abs(q.x()) / tx - q.z(), std::abs(q.y()) / ty - q.z()});
  }
  c.distance = 1.04 * d;
  return c;
}

}  // namespace binpick::render
