#pragma once
/// @file
/// A simulated structured-light depth sensor (Xtion PRO-like): per-pixel ray casts through
/// triangle meshes at the pixel centres, then the sensor's imperfections, all seeded: depth
/// noise with standard deviation k·z², 1 mm quantisation, missing returns at grazing angles and
/// outside the working range. Camera frame C as in camera.h (z forward, x right, y down).

#include <cstdint>
#include <span>
#include <vector>

#include "core/camera.h"
#include "core/geometry.h"
#include "core/random.h"

namespace binpick::core {

/// Constant description of the sensor. Defaults follow the Xtion PRO's data sheet where it has
/// one (640×480, 58°×45° field of view, up to 3.5 m; returns from 0.4 m, nearer than the data
/// sheet's 0.8 m, as such sensors give in practice) and published Kinect-class noise studies (σ
/// ≈ 1.43e-3·z² m, Khoshelham and Elberink 2012) where it has not; docs/robot-cell.md.
struct DepthSensorModel {
  PinholeCamera camera;                ///< intrinsics [px]
  double depth_unit = 0.001;           ///< quantisation step [m]
  double min_range = 0.4;              ///< nearest depth with a return [m] (data sheet: 0.8)
  double max_range = 3.5;              ///< farthest depth with a return [m]
  double noise_coefficient = 1.43e-3;  ///< k in σ(z) = k·z² [1/m]
  double grazing_start = 1.13;         ///< incidence angle where returns start to drop [rad] (65°)
  double grazing_limit = 1.40;  ///< incidence angle beyond which no return comes [rad] (80°)

  /// @throws std::invalid_argument naming the bad field.
  void Validate() const;
};

/// A mesh placed in the world for the sensor, with an id reported per pixel.
struct PlacedMesh {
  const TriangleMesh* mesh = nullptr;  ///< in its own frame M; not owned
  Pose X_WM = Pose::Identity();        ///< the mesh frame in the world
  int id = 0;                          ///< reported in DepthFrame::object where it is seen
};

/// One captured frame: the depth image and, per pixel, the id of the mesh whose return it is
/// (−1 where there is no return). The ids are ground truth only a simulation has.
struct DepthFrame {
  DepthImage image;
  std::vector<int32_t> object;  ///< width · height ids, row-major
};

/// Renders the meshes from a camera at X_WC. With `rng` null the depth is exact up to
/// quantisation and only the geometric gates apply (range, grazing limit); otherwise noise and
/// grazing dropout are drawn from `rng` pixel by pixel in row-major order. Triangles with a
/// vertex behind the camera (z <= 1 mm) are skipped: scenes must lie in front of it.
/// @throws std::invalid_argument for an invalid model or a null mesh.
DepthFrame RenderDepth(const DepthSensorModel& sensor, const Pose& X_WC,
                       std::span<const PlacedMesh> meshes, Rng* rng);

/// The depth [m] along the optical axis of the first hit of pixel (u, v)'s centre ray against
/// `mesh` (in C), or a negative value for no hit. Exposed for tests of the rasteriser.
double RayCastPixel(const PinholeCamera& camera, double u, double v, const TriangleMesh& mesh_C);

}  // namespace binpick::core
