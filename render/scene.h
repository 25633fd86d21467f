#pragma once
/// @file
/// What the 3D view draws: a constant description of points, lines, shaded meshes and
/// translucent boxes in the world frame W. Built by BuildTrialScene (trial_scene.h) or by
/// hand; drawn by Renderer. No GL here.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/geometry.h"

namespace binpick::render {

/// A colour, each channel in [0, 1]; a < 1 is translucent.
struct Rgba {
  float r = 1, g = 1, b = 1, a = 1;
};

/// Points drawn as round dots `size_px` across.
struct PointLayer {
  std::string name;
  std::vector<Eigen::Vector3f> points;  ///< [m, W]
  std::vector<Rgba> colors;             ///< one per point, or one for all
  float size_px = 2;
};

/// Line segments `width_px` wide.
struct LineLayer {
  std::string name;
  std::vector<Eigen::Vector3f> ends;  ///< pairs: segment i runs from ends[2i] to ends[2i+1] [m, W]
  std::vector<Rgba> colors;           ///< one per segment, or one for all
  float width_px = 1;
};

/// A triangle mesh at a pose, flat shaded; translucent when color.a < 1.
struct MeshItem {
  std::string name;
  std::shared_ptr<const core::TriangleMesh> mesh;  ///< in its own frame M [m]
  core::Pose X_WM = core::Pose::Identity();
  Rgba color;
  bool edges = false;  ///< also draw the outline of every face (wireframe over the fill)
};

/// A box given in frame F at pose X_WF, drawn translucent with its twelve edges.
struct BoxItem {
  std::string name;
  core::Box box_F;
  core::Pose X_WF = core::Pose::Identity();
  Rgba fill{1, 1, 1, 0.25f};
  Rgba edge{1, 1, 1, 1};
};

/// Everything the renderer draws, with the background colour.
struct Scene {
  std::vector<PointLayer> points;
  std::vector<LineLayer> lines;
  std::vector<MeshItem> meshes;
  std::vector<BoxItem> boxes;
  Rgba background{0.11f, 0.12f, 0.14f, 1};
  /// Non-zero: the renderer may keep this scene's buffers (points, lines, meshes, boxes and
  /// their outlines) on the GPU between draws, as long as the revision is unchanged. Take a new
  /// one from NewSceneRevision() whenever anything in the scene changes; 0 (the default)
  /// uploads everything on every draw.
  uint64_t revision = 0;

  /// The axis-aligned bounds in W of every point, line end, mesh vertex and box corner.
  /// @throws std::invalid_argument if the scene is empty.
  core::Box Bounds() const;
};

/// A box's closed triangle mesh, in the box's own frame (for MeshItem::mesh).
std::shared_ptr<const core::TriangleMesh> BoxMesh(const core::Box& box);

/// A revision number no other scene of this process has.
uint64_t NewSceneRevision();

/// The three axes of frame X_WF as red (x), green (y) and blue (z) segments `length` long.
LineLayer AxesLayer(const std::string& name, const core::Pose& X_WF, double length,
                    float width_px = 2);

/// The twelve edges of box_F at X_WF (for outlines).
std::vector<Eigen::Vector3f> BoxEdges(const core::Box& box_F, const core::Pose& X_WF);

}  // namespace binpick::render
