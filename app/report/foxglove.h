#pragma once
/// @file
/// Foxglove's well-known message schemas (foxglove.SceneUpdate, PointCloud, RawImage,
/// CameraCalibration, FrameTransforms), JSON-encoded, for MCAP channels that Foxglove shows
/// without configuration (message encoding "json", schema encoding "jsonschema"; bytes fields
/// base64, as the schemas say). Frames are binpick's: "world" (W), "camera" (C, z forward,
/// x right, y down: the optical convention Foxglove's camera calibration uses). Times are
/// nanoseconds since the Unix epoch.
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

#include "core/camera.h"
#include "core/geometry.h"
#include "render/scene.h"

namespace binpick::app::foxglove {

/// The JSON Schema of well-known schema `name` (one of the five above, e.g.
/// "foxglove.SceneUpdate"), as the MCAP schema record's data.
/// @throws std::invalid_argument for another name.
std::string JsonSchema(std::string_view name);

/// A point layer as a foxglove.PointCloud in `frame`: x, y, z (float32) and red, green, blue,
/// alpha (uint8) per point, 16 bytes a point.
std::string PointCloudJson(uint64_t t_ns, const std::string& frame,
                           const render::PointLayer& layer);

/// A depth image as a foxglove.RawImage ("16UC1", its depth counts) in `frame`.
std::string RawImageJson(uint64_t t_ns, const std::string& frame, const core::DepthImage& image);
/// The pinhole camera as a foxglove.CameraCalibration in `frame` (no distortion).
std::string CameraCalibrationJson(uint64_t t_ns, const std::string& frame,
                                  const core::PinholeCamera& camera);

/// One transform: the child frame's pose in the parent frame.
struct Transform {
  std::string parent, child;
  core::Pose X_PC = core::Pose::Identity();
};
/// Transforms as a foxglove.FrameTransforms.
std::string FrameTransformsJson(uint64_t t_ns, const std::vector<Transform>& transforms);

/// What an item of a scene is, for its topic: its name without a trailing number ("pose 3" →
/// "pose", "true pose 12" → "true pose", "bin" → "bin").
std::string Category(const std::string& item_name);

/// The scene's meshes (triangle lists), boxes (cubes with their edges as lines) and line
/// layers (line lists) in `frame`, one foxglove.SceneUpdate a category (Category of the item's
/// name), each of which first deletes every entity its topic showed before. Each entity's id
/// is its item's name ("part", "part #2", … where names repeat). `categories` lists categories to
/// send even when the scene has none of them, so that what an earlier scene showed of them is
/// deleted.
std::map<std::string, std::string> SceneUpdatesJson(uint64_t t_ns, const std::string& frame,
                                                    const render::Scene& scene,
                                                    const std::vector<std::string>& categories);

}  // namespace binpick::app::foxglove
