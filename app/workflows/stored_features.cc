#include "app/workflows/stored_features.h"

#include <stdexcept>
#include <string>

#include "app/workflows/assets.h"
#include "app/workflows/text.h"
#include "core/cloud_index.h"
#include "core/target_surface.h"
#include "storage/cloud_io.h"

namespace binpick::app {

struct StoredFeatures::Part {
  std::unique_ptr<core::TargetSurface> surface;
};

StoredFeatures::StoredFeatures(const storage::Store& store,
                               std::optional<core::ExtraFeatures> extra)
    : store_(store), extra_(extra) {
  if (extra_) core::AppendedFeaturesSize(*extra_);  // throws for a set a model cannot read
}

StoredFeatures::~StoredFeatures() = default;

const StoredFeatures::Part& StoredFeatures::PartOf(int64_t part_id) {
  auto it = parts_.find(part_id);
  if (it != parts_.end()) return *it->second;
  const auto stored = store_.PartMesh(part_id);
  if (!stored)
    throw std::runtime_error("part " + std::to_string(part_id) + " has no mesh in the store");
  auto mesh = storage::ParseMesh(stored->first, stored->second);
  if (!mesh) throw std::runtime_error("part " + std::to_string(part_id) + ": " + mesh.error());
  auto part = std::make_unique<Part>();
  part->surface = std::make_unique<core::TargetSurface>(mesh.value());
  return *parts_.emplace(part_id, std::move(part)).first->second;
}

const core::FeatureExtractor& StoredFeatures::ExtractorOf(std::optional<int64_t> gripper_id) {
  const int64_t key = gripper_id.value_or(-1);
  auto it = extractors_.find(key);
  if (it != extractors_.end()) return *it->second;
  std::optional<core::GripperModel> gripper;
  if (gripper_id) gripper = store_.LoadGripper(*gripper_id);
  if (!gripper) gripper = LoadGripper("");
  auto extractor = std::make_unique<core::FeatureExtractor>(*gripper, store_.layout().Config());
  return *extractors_.emplace(key, std::move(extractor)).first->second;
}

std::optional<core::SweptVolumeFeatures> StoredFeatures::Of(const storage::TrialRecord& t) {
  if (!t.features) return std::nullopt;
  if (!extra_) {
    core::SweptVolumeFeatures f = *t.features;
    if (t.chosen_candidate)
      f.grasp = t.candidates.at(static_cast<size_t>(*t.chosen_candidate)).grasp;
    return f;
  }
  if (!t.executed_grasp || !t.chosen_candidate) return std::nullopt;
  const auto& candidate = t.candidates.at(static_cast<size_t>(*t.chosen_candidate));
  const storage::PartPoseRecord& pose = t.poses.at(static_cast<size_t>(candidate.object));
  const std::optional<int64_t> part_id = pose.part_id ? pose.part_id : t.part_id;
  if (!part_id) return std::nullopt;
  auto cloud = store_.LoadCloud(t.id);
  if (!cloud) throw std::runtime_error(cloud.error());
  const core::CloudIndex index(cloud.value());
  const core::TargetInstance target{PartOf(*part_id).surface.get(), pose.X_WO};
  const core::FeatureExtractor& extractor = ExtractorOf(t.gripper_id);
  std::vector<core::ClassifiedPoint> points;
  extractor.Compute(index, *t.executed_grasp, &target, &points);
  core::SweptVolumeFeatures f = *t.features;
  f.grasp = candidate.grasp;
  f.extra = core::AppendedFeatures(*extra_, extractor, cloud.value(), index, *t.executed_grasp,
                                   &target, points);
  return f;
}

std::optional<core::SweptVolumeFeatures> StoredFeatures::Of(int64_t id) {
  const auto t = store_.LoadTrial(id, false);
  if (!t) throw std::invalid_argument("no trial " + std::to_string(id));
  return Of(*t);
}

}  // namespace binpick::app
