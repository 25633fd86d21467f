#include "core/camera.h"

#include <cmath>

#include "core/error.h"

namespace binpick::core {

void PinholeCamera::Validate() const {
  BINPICK_THROW_UNLESS(width > 0 && height > 0 && width <= 16384 && height <= 16384,
                       "camera size " << width << "x" << height << " is out of range");
  BINPICK_THROW_UNLESS(std::isfinite(fx) && fx > 0 && std::isfinite(fy) && fy > 0,
                       "camera focal lengths must be > 0, got fx=" << fx << " fy=" << fy);
  BINPICK_THROW_UNLESS(std::isfinite(cx) && std::isfinite(cy),
                       "camera principal point is not finite");
}

void DepthImage::Validate() const {
  camera.Validate();
  BINPICK_THROW_UNLESS(std::isfinite(depth_unit) && depth_unit > 0,
                       "depth unit must be > 0, got " << depth_unit);
  BINPICK_THROW_UNLESS(depth.size() == static_cast<std::size_t>(camera.width) * camera.height,
                       "depth image has " << depth.size() << " values; a " << camera.width << "x"
                                          << camera.height << " camera needs "
                                          << camera.width * camera.height);
}

bool SameCamera(const DepthImage& a, const DepthImage& b) {
  const PinholeCamera& c = a.camera;
  const PinholeCamera& d = b.camera;
  return c.width == d.width && c.height == d.height && c.fx == d.fx && c.fy == d.fy &&
         c.cx == d.cx && c.cy == d.cy && a.depth_unit == b.depth_unit &&
         a.X_WC.isApprox(b.X_WC, 1e-12);
}

std::vector<Eigen::Vector3f> DepthImageToCloud(const DepthImage& image) {
  image.Validate();
  std::vector<Eigen::Vector3f> out;
  out.reserve(image.depth.size());
  const PinholeCamera& k = image.camera;
  const Eigen::Matrix3d R = image.X_WC.linear();
  const Eigen::Vector3d t = image.X_WC.translation();
  for (int v = 0; v < k.height; ++v) {
    const double yn = (v - k.cy) / k.fy;
    for (int u = 0; u < k.width; ++u) {
      const uint16_t raw = image.depth[static_cast<std::size_t>(v) * k.width + u];
      if (raw == 0) continue;
      const double z = raw * image.depth_unit;
      const Eigen::Vector3d p_C((u - k.cx) / k.fx * z, yn * z, z);
      out.emplace_back((R * p_C + t).cast<float>());
    }
  }
  return out;
}

std::vector<int> CloudPixels(const DepthImage& image) {
  std::vector<int> out;
  for (size_t i = 0; i < image.depth.size(); ++i) {
    if (image.depth[i] > 0) out.push_back(static_cast<int>(i));
  }
  return out;
}

}  // namespace binpick::core
