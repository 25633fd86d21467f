#pragma once
/// @file
/// The features a model reads, for stored trials: the stored paper features and, for a model
/// on an extra feature set (core::Discriminator::extra_features), that set's counts recomputed
/// from the trial's cloud, executed grasp and target pose. The store keeps the paper's
/// features only; the extra counts are recomputed where a model needs them.
#include <map>
#include <memory>
#include <optional>

#include "core/features.h"
#include "storage/store.h"

namespace binpick::app {

class StoredFeatures {
 public:
  /// Features of `store`'s trials with `extra`'s counts (none: the stored features as they
  /// are). The store must outlive this. @throws std::invalid_argument for a set that replaces
  ///   the paper's histogram (core::AppendsToPaperHistogram).
  StoredFeatures(const storage::Store& store, std::optional<core::ExtraFeatures> extra);
  ~StoredFeatures();

  /// The trial's features; nullopt when it has none, or, with an extra set, when it has no
  /// executed grasp on an estimated pose to recompute them for.
  /// @throws std::runtime_error for a stored cloud or part mesh that cannot be read.
  std::optional<core::SweptVolumeFeatures> Of(const storage::TrialRecord& trial);
  /// Of(the trial `id`), loading it. @throws std::invalid_argument for an unknown id.
  std::optional<core::SweptVolumeFeatures> Of(int64_t id);

  std::optional<core::ExtraFeatures> extra() const { return extra_; }

 private:
  struct Part;
  const Part& PartOf(int64_t part_id);
  const core::FeatureExtractor& ExtractorOf(std::optional<int64_t> gripper_id);

  const storage::Store& store_;
  std::optional<core::ExtraFeatures> extra_;
  std::map<int64_t, std::unique_ptr<Part>> parts_;
  std::map<int64_t, std::unique_ptr<core::FeatureExtractor>> extractors_;  // -1: default gripper
};

}  // namespace binpick::app
