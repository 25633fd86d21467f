#pragma once
/// @file
/// Depth frames out of an MCAP file, for `binpick import --mcap`: a ROS 2 bag in MCAP storage
/// (CDR-encoded sensor_msgs/msg/Image, 16UC1 [mm] or 32FC1 [m], with its
/// sensor_msgs/msg/CameraInfo, and the camera's pose from tf2_msgs/msg/TFMessage on /tf or
/// /tf_static), or binpick's own export (foxglove.RawImage with foxglove.CameraCalibration and
/// foxglove.FrameTransforms, JSON). The camera frame is the optical one (z forward, x right,
/// y down), as ROS's camera frames and binpick's C are.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/result.h"
#include "storage/mcap.h"

namespace binpick::storage {

/// Which messages make the frames.
struct McapFrameOptions {
  std::string depth_topic;  ///< empty: the one image topic of the file (an error if several)
  std::string info_topic;   ///< empty: the one camera-info topic (an error if several)
  /// The frame the camera's pose is taken in (the world W); empty: the root of the transform
  /// tree the camera's frame hangs from.
  std::string world_frame;
  /// The camera's pose in the world, when the file has no transform of the camera's frame.
  std::optional<core::Pose> X_WC;
  double depth_unit = 0.001;  ///< metres a count of the frames made (32FC1 is quantised to it)
};

/// One depth frame with where it came from.
struct McapDepthFrame {
  uint64_t log_time = 0;     ///< [ns since the epoch]
  std::string topic;         ///< of the image
  std::string camera_frame;  ///< the image's frame id
  std::string world_frame;   ///< the frame X_WC is in
  core::DepthImage image;    ///< depth counts of depth_unit, the camera, X_WC
};

/// Every depth image of `file` on the chosen topic, in file order, each with the camera info
/// published last before it (or the first one when none was before) and its pose by the
/// transforms published before it (or, when they give none, by all of the file's). Errors (as
/// values, one line): no image topic or several (naming them), an unknown topic, an encoding
/// other than 16UC1, mono16 or 32FC1, a malformed message (naming its topic and index), an
/// image of another size than its camera info, no camera info, no transform of the camera's
/// frame and no X_WC given.
core::Result<std::vector<McapDepthFrame>> DepthFramesOf(const McapFile& file,
                                                        const McapFrameOptions& options);

}  // namespace binpick::storage
