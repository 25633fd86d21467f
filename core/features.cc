#include "core/features.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "core/error.h"
#include "core/grasp_planner.h"

namespace binpick::core {

int FeatureConfig::HistogramIndex(double d, double h) const {
  BINPICK_DEMAND(d >= 0 && h >= 0);
  // d, h >= 0, so truncation is the floor; the min also bounds values past INT_MAX
  const int jy = static_cast<int>(std::min(d / bin_width_y, static_cast<double>(bins_y - 1)));
  const int jz = static_cast<int>(std::min(h / bin_width_z, static_cast<double>(bins_z - 1)));
  return jz * bins_y + jy;
}

void FeatureConfig::Validate() const {
  BINPICK_THROW_UNLESS(bins_y >= 1 && bins_y <= 1000,
                       "bins_y must be in [1, 1000], got " << bins_y);
  BINPICK_THROW_UNLESS(bins_z >= 1 && bins_z <= 1000,
                       "bins_z must be in [1, 1000], got " << bins_z);
  BINPICK_THROW_UNLESS(std::isfinite(bin_width_y) && bin_width_y > 0,
                       "bin_width_y must be > 0, got " << bin_width_y);
  BINPICK_THROW_UNLESS(std::isfinite(bin_width_z) && bin_width_z > 0,
                       "bin_width_z must be > 0, got " << bin_width_z);
  BINPICK_THROW_UNLESS(std::isfinite(target_distance) && target_distance >= 0,
                       "target_distance must be >= 0, got " << target_distance);
}

SweptVolumeFeatures FeaturesFromPoints(std::span<const ClassifiedPoint> points,
                                       const FeatureConfig& config) {
  SweptVolumeFeatures f;
  f.histogram.assign(static_cast<std::size_t>(config.histogram_size()), 0);
  for (const ClassifiedPoint& p : points) {
    if (p.is_target) {
      ++f.removed_as_target;
      continue;
    }
    ++f.n;
    f.sum_h += p.volume.h;
    f.sum_d += p.volume.d;
    ++f.histogram[static_cast<std::size_t>(config.HistogramIndex(p.volume.d, p.volume.h))];
  }
  return f;
}

FeatureExtractor::FeatureExtractor(GripperModel gripper, FeatureConfig config)
    : gripper_(std::move(gripper)), config_(config) {
  gripper_.Validate();
  config_.Validate();
}

SweptVolumeFeatures FeatureExtractor::Compute(const CloudIndex& cloud, const Grasp& grasp,
                                              const TargetInstance* target,
                                              std::vector<ClassifiedPoint>* points) const {
  BINPICK_THROW_UNLESS(target == nullptr || target->surface != nullptr,
                       "target instance has no surface");
  const SweptVolume volume(gripper_, grasp.preshape_opening, grasp.grasp_opening);
  const Pose X_GW = grasp.X_WG.inverse();
  const Eigen::Matrix3d R_GW = X_GW.linear();
  const Eigen::Vector3d p_GW = X_GW.translation();
  Pose X_OW = Pose::Identity();
  if (target != nullptr) X_OW = target->X_WO.inverse();
  const double target_distance = config_.target_distance;

  SweptVolumeFeatures f;
  f.histogram.assign(static_cast<std::size_t>(config_.histogram_size()), 0);
  auto accumulate = [&](uint32_t index, const Eigen::Vector3f& p_W, const Eigen::Vector3d& p_G,
                        Finger finger) {
    const std::optional<VolumePoint> v = volume.Classify(p_G);
    // a point in both fingers' volumes is counted once, by the finger Classify picked
    if (!v || v->finger != finger) return;
    const bool is_target =
        target != nullptr && target->surface->IsWithin(X_OW * p_W.cast<double>(), target_distance);
    if (points != nullptr) points->push_back({index, *v, is_target});
    if (is_target) {
      ++f.removed_as_target;
      return;
    }
    ++f.n;
    f.sum_h += v->h;
    f.sum_d += v->d;
    ++f.histogram[static_cast<std::size_t>(config_.HistogramIndex(v->d, v->h))];
  };
  // a float pre-test rejects most visited points cheaply; it is looser than the exact double
  // test by 1 µm, far above float rounding at bin scale, so it never rejects a point inside
  const Eigen::Matrix3f R_GW_f = R_GW.cast<float>();
  const Eigen::Vector3f p_GW_f = p_GW.cast<float>();
  auto loose = [](const Box& b) {
    constexpr float kSlack = 1e-6f;
    return std::pair<Eigen::Array3f, Eigen::Array3f>{b.lo.cast<float>().array() - kSlack,
                                                     b.hi.cast<float>().array() + kSlack};
  };
  // one pass per sweep box over the cells near it; a point in both boxes of a finger is taken
  // by the approach pass only
  for (const Finger finger : {Finger::kPlusY, Finger::kMinusY}) {
    const Box& approach = volume.inflated_approach_box(finger);
    const Box& closing = volume.inflated_closing_box(finger);
    for (const Box* box : {&approach, &closing}) {
      // named pairs, not a structured binding: clang 14 cannot capture those in a lambda
      const std::pair<Eigen::Array3f, Eigen::Array3f> bounds = loose(*box);
      const Eigen::Array3f lo = bounds.first;
      const Eigen::Array3f hi = bounds.second;
      const bool is_closing = box == &closing;
      cloud.ForEachNearOrientedBox(
          grasp.X_WG, *box, [&](uint32_t index, const Eigen::Vector3f& p_W) {
            const Eigen::Array3f q = (R_GW_f * p_W + p_GW_f).array();
            if ((q < lo).any() || (q > hi).any()) return;
            const Eigen::Vector3d p_G = R_GW * p_W.cast<double>() + p_GW;
            if (!box->Contains(p_G) || (is_closing && approach.Contains(p_G))) return;
            accumulate(index, p_W, p_G, finger);
          });
    }
  }
  return f;
}

std::string_view ExtraFeaturesName(ExtraFeatures f) {
  switch (f) {
    case ExtraFeatures::kFittedBins:
      return "fitted-bins";
    case ExtraFeatures::kPerFinger:
      return "per-finger";
    case ExtraFeatures::kAlongWidth:
      return "along-width";
    case ExtraFeatures::kBelowTips:
      return "below-tips";
    case ExtraFeatures::kPalm:
      return "palm";
  }
  BINPICK_DEMAND(false);
  return {};
}

std::vector<ExtraFeatures> AllExtraFeatures() {
  return {ExtraFeatures::kFittedBins, ExtraFeatures::kPerFinger, ExtraFeatures::kAlongWidth,
          ExtraFeatures::kBelowTips, ExtraFeatures::kPalm};
}

namespace {
constexpr int kWidthBins = 5;
constexpr double kBeyondTip = 0.010;  // [m]

// The cloud's points inside `box_G` (in the grasp frame of `grasp`), but for the target's.
int CountInBox(const CloudIndex& cloud, const Grasp& grasp, const Box& box_G,
               const TargetInstance* target, double target_distance) {
  const Pose X_GW = grasp.X_WG.inverse();
  Pose X_OW = Pose::Identity();
  if (target != nullptr) X_OW = target->X_WO.inverse();
  int count = 0;
  cloud.ForEachNearOrientedBox(grasp.X_WG, box_G, [&](uint32_t, const Eigen::Vector3f& p_W) {
    const Eigen::Vector3d p = p_W.cast<double>();
    if (!box_G.Contains(X_GW * p)) return;
    if (target != nullptr && target->surface->IsWithin(X_OW * p, target_distance)) return;
    ++count;
  });
  return count;
}
}  // namespace

int ExtraFeaturesSize(ExtraFeatures set, const FeatureConfig& config) {
  const int hist = config.histogram_size();
  switch (set) {
    case ExtraFeatures::kFittedBins:
      return hist;
    case ExtraFeatures::kPerFinger:
      return 2 * hist;
    case ExtraFeatures::kAlongWidth:
      return hist + kWidthBins;
    case ExtraFeatures::kBelowTips:
      return hist + 2;
    case ExtraFeatures::kPalm:
      return hist + 1;
  }
  BINPICK_DEMAND(false);
  return 0;
}

std::vector<int> ComputeExtraFeatures(ExtraFeatures set, const FeatureExtractor& paper,
                                      std::span<const Eigen::Vector3f> points_W,
                                      const CloudIndex& cloud, const Grasp& grasp,
                                      const TargetInstance* target) {
  const GripperModel& g = paper.gripper();
  const FeatureConfig& config = paper.config();
  std::vector<ClassifiedPoint> points;
  const SweptVolumeFeatures f = paper.Compute(cloud, grasp, target, &points);
  switch (set) {
    case ExtraFeatures::kFittedBins: {
      FeatureConfig fitted = config;
      fitted.bin_width_y = (0.5 * grasp.preshape_opening + g.finger_thickness) / 2 / config.bins_y;
      fitted.bin_width_z = (g.finger_length + g.approach_distance) / config.bins_z;
      return FeaturesFromPoints(points, fitted).histogram;
    }
    case ExtraFeatures::kPerFinger: {
      std::vector<int> out;
      for (const Finger finger : {Finger::kPlusY, Finger::kMinusY}) {
        std::vector<ClassifiedPoint> mine;
        for (const ClassifiedPoint& p : points) {
          if (p.volume.finger == finger) mine.push_back(p);
        }
        const std::vector<int> h = FeaturesFromPoints(mine, config).histogram;
        out.insert(out.end(), h.begin(), h.end());
      }
      return out;
    }
    case ExtraFeatures::kAlongWidth:
    case ExtraFeatures::kBelowTips:
    case ExtraFeatures::kPalm: {
      std::vector<int> out = f.histogram;
      const std::vector<int> tail =
          AppendedFeatures(set, paper, points_W, cloud, grasp, target, points);
      out.insert(out.end(), tail.begin(), tail.end());
      return out;
    }
  }
  BINPICK_DEMAND(false);
  return {};
}

bool AppendsToPaperHistogram(ExtraFeatures set) {
  return set == ExtraFeatures::kAlongWidth || set == ExtraFeatures::kBelowTips ||
         set == ExtraFeatures::kPalm;
}

int AppendedFeaturesSize(ExtraFeatures set) {
  switch (set) {
    case ExtraFeatures::kAlongWidth:
      return kWidthBins;
    case ExtraFeatures::kBelowTips:
      return 2;
    case ExtraFeatures::kPalm:
      return 1;
    case ExtraFeatures::kFittedBins:
    case ExtraFeatures::kPerFinger:
      break;
  }
  throw std::invalid_argument("feature set '" + std::string(ExtraFeaturesName(set)) +
                              "' replaces the paper's histogram instead of adding to it");
}

std::vector<int> AppendedFeatures(ExtraFeatures set, const FeatureExtractor& paper,
                                  std::span<const Eigen::Vector3f> points_W,
                                  const CloudIndex& cloud, const Grasp& grasp,
                                  const TargetInstance* target,
                                  std::span<const ClassifiedPoint> points) {
  const GripperModel& g = paper.gripper();
  const FeatureConfig& config = paper.config();
  std::vector<int> out;
  switch (set) {
    case ExtraFeatures::kAlongWidth: {
      out.assign(kWidthBins, 0);
      const Pose X_GW = grasp.X_WG.inverse();
      const double half = 0.5 * g.finger_width + g.margin;
      for (const ClassifiedPoint& p : points) {
        if (p.is_target) continue;
        BINPICK_THROW_UNLESS(p.index < points_W.size(),
                             "classified point " << p.index << " is outside the cloud of "
                                                 << points_W.size() << " points");
        const double x = (X_GW * points_W[p.index].cast<double>()).x();
        const int bin = std::clamp(
            static_cast<int>(std::floor((x + half) / (2 * half) * kWidthBins)), 0, kWidthBins - 1);
        ++out[static_cast<size_t>(bin)];
      }
      return out;
    }
    case ExtraFeatures::kBelowTips: {
      const SweptVolume volume(g, grasp.preshape_opening, grasp.grasp_opening);
      for (const Finger finger : {Finger::kPlusY, Finger::kMinusY}) {
        Box beyond = volume.closing_box(finger);
        beyond.lo.z() = volume.bottom_z();
        beyond.hi.z() = volume.bottom_z() + kBeyondTip;
        out.push_back(CountInBox(cloud, grasp, beyond, target, config.target_distance));
      }
      return out;
    }
    case ExtraFeatures::kPalm: {
      // the palm at the preshape opening, swept from the approach pose (approach_distance
      // back along z_G) to the grasp, inflated by the margin
      Box sweep = GripperBoxes(g, grasp.preshape_opening)[2];
      sweep.lo.z() -= g.approach_distance;
      sweep.lo -= Eigen::Vector3d::Constant(g.margin);
      sweep.hi += Eigen::Vector3d::Constant(g.margin);
      out.push_back(CountInBox(cloud, grasp, sweep, target, config.target_distance));
      return out;
    }
    case ExtraFeatures::kFittedBins:
    case ExtraFeatures::kPerFinger:
      break;
  }
  AppendedFeaturesSize(set);  // throws naming the set
  return out;
}

std::optional<ExtraFeatures> ParseExtraFeatures(std::string_view name) {
  for (const ExtraFeatures set : AllExtraFeatures()) {
    if (name == ExtraFeaturesName(set)) return set;
  }
  return std::nullopt;
}

}  // namespace binpick::core
