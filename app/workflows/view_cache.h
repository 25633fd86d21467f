#pragma once
/// @file
/// The pose estimator's view database kept on disk between processes: every command that picks
/// (collect, pick, experiment, demo, the GUI's Run panel) would otherwise render and describe the
/// part's 162 views again, about 1.5 s of CPU before its first trial.

#include <filesystem>
#include <memory>
#include <optional>

#include "core/geometry.h"
#include "core/perception/pose_estimation.h"

namespace binpick::app {

/// The folder view databases are kept in: $BINPICK_CACHE_DIR when set (set and empty: none is
/// kept), else $XDG_CACHE_HOME/binpick, else $HOME/.cache/binpick; nullopt when none.
std::optional<std::filesystem::path> ViewCacheFolder();

/// The pose estimator of `mesh` with `config`. Its view database and model are read from the
/// cache folder when a file written by this same executable (its size and modification time)
/// for this mesh and these database settings is there and reads back whole; otherwise they are
/// built and written there (atomically) for the next process, and the folder keeps the 8 files
/// written last. Nothing is kept when /proc/self/exe cannot be read. The cache only saves time: a
/// file that is unreadable, corrupt or for other settings is built again, and a folder that cannot
/// be written is left alone; the estimator is the same either way (PoseEstimator(mesh, config,
/// saved)).
/// @throws std::invalid_argument as PoseEstimator(mesh, config) does.
std::shared_ptr<const core::PoseEstimator> CachedPoseEstimator(
    const core::TriangleMesh& mesh, const core::PoseEstimationConfig& config);

}  // namespace binpick::app
