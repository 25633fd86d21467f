#pragma once
/// @file
/// A replayed pick drawn frame by frame with no display: each frame the bin, the parts (the
/// target, the parts touched so far, the rest), the gripper, and a caption with the time, the
/// phase and the contacts begun so far. For `binpick replay --frames` and the report's strips.
#include <filesystem>
#include <vector>

#include "app/workflows/replay.h"
#include "render/headless_ui.h"
#include "render/image.h"
#include "render/pick_scene.h"

namespace binpick::app {

/// A replay with every frame the cell handed out (sim::SimulatedCell::SetFrameObserver).
struct RecordedReplay {
  ReplayComparison comparison;
  std::vector<sim::PickFrame> frames;
};
/// Replays the prepared pick and keeps a frame every `every_steps` steps.
/// @throws std::runtime_error when the cell fails.
RecordedReplay RecordReplay(ReplaySetup& setup, int every_steps);

/// Frame `index` of the replay as a scene's moment (the parts touched up to it marked) and its
/// caption (time, phase, contacts so far and those begun in it, the result at the end).
/// @throws std::invalid_argument for an index out of range.
std::pair<render::PickMoment, std::string> MomentAt(const ReplaySetup& setup,
                                                    const RecordedReplay& replay, size_t index);
/// The assets a pick moment is drawn with: the cell's part mesh, gripper and bin.
render::TrialAssets ReplayAssets(const ReplaySetup& setup);

/// Frame `index` of the replay drawn at width × height, with its caption.
render::Image DrawReplayFrame(render::HeadlessUi& ui, const ReplaySetup& setup,
                              const RecordedReplay& replay, size_t index, int width, int height);

/// The frames at the pick's moments a reviewer looks at first: the first touch of a neighbour
/// (if any), the end of the approach, of closing, of the lift, and the end; in time order,
/// without repeats.
std::vector<size_t> KeyFrames(const RecordedReplay& replay);

/// Images side by side, on a dark background, `gap` pixels apart. @throws std::invalid_argument
/// when empty.
render::Image SideBySide(const std::vector<render::Image>& images, int gap = 4);

/// Writes every frame as DIR/frame_NNN.png and DIR/strip.png (the key frames side by side);
/// returns the number of frames written. @throws std::runtime_error when DIR cannot be written.
int WriteReplayFrames(render::HeadlessUi& ui, const ReplaySetup& setup,
                      const RecordedReplay& replay, const std::filesystem::path& dir, int width,
                      int height);

}  // namespace binpick::app
