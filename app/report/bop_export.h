#pragma once
/// @file
/// A store's simulated frames as a BOP dataset (the layout of the BOP toolkit,
/// https://bop.felk.cvut.cz: scenes of depth images with their cameras and ground-truth poses),
/// and binpick's pose estimates of them as a BOP results CSV, so that the BOP toolkit's metrics
/// (VSD, MSSD, MSPD) score binpick's perception (docs/interop.md#bop). Each trial's pile is
/// rebuilt in the simulator to its capture (checked pixel for pixel against the stored frame):
/// every part's true pose and how much of it the camera sees come from there. Lengths in the
/// files are millimetres, as BOP's are.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "app/workflows/progress.h"
#include "storage/store.h"

namespace binpick::app {

/// What a BOP export wrote.
struct BopExportReport {
  int images = 0;                    ///< frames written (one a trial)
  int objects = 0;                   ///< ground-truth poses written
  int estimates = 0;                 ///< estimated poses in the results CSV
  std::vector<int64_t> parts;        ///< the store's part ids written as models (obj_id)
  std::vector<std::string> skipped;  ///< trials that were not, one line each with why
};

/// Writes DIR/models/ (obj_NNNNNN.ply in mm and models_info.json with diameters, extents and
/// symmetries), DIR/camera.json, DIR/test/000000/ (depth/NNNNNN.png, scene_camera.json,
/// scene_gt.json, scene_gt_info.json; im_id = trial id) and DIR/binpick_binpick-test.csv (the
/// accepted estimates). Trials that are not simulated, have no depth frame or whose pile does
/// not rebuild to the stored frame are skipped and named. `workers` rebuild piles at once.
/// @throws std::invalid_argument for an unknown trial id, an empty list or an existing
///   non-empty DIR; std::runtime_error when a file cannot be written, nothing could be exported
///   or the run was cancelled (then DIR is removed).
BopExportReport ExportBop(const storage::Store& store, const std::vector<int64_t>& trial_ids,
                          const std::filesystem::path& dir, int workers,
                          const RunControl& control = {});

}  // namespace binpick::app
