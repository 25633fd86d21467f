#pragma once
/// @file
/// The compact form of a trial's candidates that never reached the discriminator (schema 13,
/// docs/storage.md#candidates). Internal to binpick_storage.
///
/// A trial of a 1,000-grasp part has about 7,000 candidates, and all but a few dozen end
/// unreachable, colliding with the box or in a later subset: nothing about them but their
/// indices, subset and fate is theirs alone. Their wrist pose is the part pose times the
/// grasp's X_OG and their stability the grasp's, both held by the store once (part_poses,
/// grasps); the pack keeps the rest.

#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "core/geometry.h"
#include "core/grasp_selection.h"
#include "core/result.h"

namespace binpick::storage::internal {

/// One candidate of a pack.
struct PackedCandidate {
  int index = 0;   ///< the candidate's index in its trial
  int object = 0;  ///< index into the trial's poses
  int grasp = 0;   ///< index into the part's grasp database
  int subset = 0;
  bool reachable = false;
  core::CandidateFate fate = core::CandidateFate::kLaterSubset;
};

/// A trial's packed candidates and what they share.
struct CandidatePack {
  /// X_WO of each of the trial's poses as its candidates were made from it, bit for bit (an
  /// estimated pose's rotation is orthonormal to about 1e-4 only; the trial's part_poses row
  /// keeps it as a unit quaternion, which would move a rebuilt wrist pose by up to 10 µm).
  std::vector<core::Pose> objects;
  double preshape_opening = 0;  ///< every packed candidate's [m]
  /// (grasp index, grasp opening [m]) of each grasp a packed candidate uses, increasing index.
  std::vector<std::pair<int, double>> openings;
  std::vector<PackedCandidate> candidates;  ///< increasing index
};

/// The pack as bytes: magic "BPK1", the payload's size, then zlib over the objects' poses (12
/// IEEE doubles each: rotation column by column, translation), the openings (LEB128 varints of
/// the grasps' differences, IEEE doubles), and per candidate LEB128 varints (index
/// differences, objects, zigzag grasp differences, subsets) and one byte of fate and
/// reachability.
/// @throws std::invalid_argument if indices are negative or not increasing, an opening's
///   grasps are not increasing, or a candidate's object has no pose or its grasp no opening.
std::vector<uint8_t> EncodeCandidatePack(const CandidatePack& pack);

/// Decodes EncodeCandidatePack's bytes; an error naming what is wrong for anything else.
core::Result<CandidatePack> DecodeCandidatePack(std::span<const uint8_t> bytes);

}  // namespace binpick::storage::internal
