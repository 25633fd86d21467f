#include "render/trial_scene.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

#include "core/cloud_index.h"
#include "core/error.h"
#include "core/grasp_planner.h"
#include "core/swept_volume.h"
#include "core/target_surface.h"

namespace binpick::render {
namespace {

const Rgba kInside{1.00f, 0.55f, 0.10f, 1};
const Rgba kTarget{0.35f, 0.85f, 0.45f, 1};
const Rgba kOther{0.62f, 0.64f, 0.68f, 1};
const Rgba kUnsegmented{0.35f, 0.36f, 0.38f, 1};
const Rgba kBin{0.42f, 0.40f, 0.38f, 0.14f};
const Rgba kEstimated{0.40f, 0.60f, 0.95f, 0.40f};
const Rgba kRejected{0.80f, 0.40f, 0.80f, 0.18f};
const Rgba kChosenPart{0.98f, 0.85f, 0.30f, 0.45f};
const Rgba kTruth{0.95f, 0.95f, 0.95f, 0};
const Rgba kGripper{0.55f, 0.58f, 0.66f, 0.70f};
const Rgba kGhost{0.55f, 0.58f, 0.66f, 0.16f};
const Rgba kApproachSweep{0.25f, 0.75f, 0.95f, 0.16f};
const Rgba kClosingSweep{1.00f, 0.50f, 0.15f, 0.24f};

Rgba Shade(const Rgba& c, float k) { return {c.r * k, c.g * k, c.b * k, c.a}; }

void Grow(std::optional<core::Box>& b, const core::Box& box_F, const core::Pose& X_WF) {
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d c(i & 1 ? box_F.hi.x() : box_F.lo.x(),
                            i & 2 ? box_F.hi.y() : box_F.lo.y(),
                            i & 4 ? box_F.hi.z() : box_F.lo.z());
    const Eigen::Vector3d p = X_WF * c;
    if (!b) b = core::Box{p, p};
    b->lo = b->lo.cwiseMin(p);
    b->hi = b->hi.cwiseMax(p);
  }
}

}  // namespace

Rgba FateColor(core::CandidateFate fate) {
  switch (fate) {
    case core::CandidateFate::kChosen:
      return {1, 1, 1, 1};
    case core::CandidateFate::kUnreachable:
      return {0.75f, 0.45f, 0.15f, 1};
    case core::CandidateFate::kCollidesWithBox:
      return {0.80f, 0.35f, 0.85f, 1};
    case core::CandidateFate::kExcluded:
      return {0.90f, 0.80f, 0.20f, 1};
    case core::CandidateFate::kPredictedFailure:
      return {0.95f, 0.25f, 0.25f, 1};
    case core::CandidateFate::kLowerIndex:
      return {0.40f, 0.75f, 1.00f, 1};
    case core::CandidateFate::kLaterSubset:
      return {0.45f, 0.47f, 0.50f, 1};
  }
  return {};
}

Rgba SegmentColor(int i) {
  static constexpr std::array<Rgba, 10> kPalette = {{{0.12f, 0.47f, 0.71f, 1},
                                                     {1.00f, 0.50f, 0.05f, 1},
                                                     {0.17f, 0.63f, 0.17f, 1},
                                                     {0.84f, 0.15f, 0.16f, 1},
                                                     {0.58f, 0.40f, 0.74f, 1},
                                                     {0.55f, 0.34f, 0.29f, 1},
                                                     {0.89f, 0.47f, 0.76f, 1},
                                                     {0.74f, 0.74f, 0.13f, 1},
                                                     {0.09f, 0.75f, 0.81f, 1},
                                                     {0.95f, 0.95f, 0.95f, 1}}};
  return kPalette[static_cast<size_t>(std::abs(i)) % kPalette.size()];
}

std::string_view ViewPresetName(ViewPreset v) {
  switch (v) {
    case ViewPreset::kTop:
      return "top";
    case ViewPreset::kFront:
      return "front";
    case ViewPreset::kGrasp:
      return "grasp";
  }
  return "?";
}

std::optional<ViewPreset> ParseViewPreset(std::string_view s) {
  for (const ViewPreset v : {ViewPreset::kTop, ViewPreset::kFront, ViewPreset::kGrasp})
    if (s == ViewPresetName(v)) return v;
  return std::nullopt;
}

std::vector<LegendEntry> TrialLegend(const TrialSceneOptions& o) {
  std::vector<LegendEntry> l;
  if (o.coloring == CloudColoring::kClass) {
    if (o.volume_points) {
      l.push_back({"in the swept volume", kInside});
      l.push_back({"removed as the target's", kTarget});
    }
    if (o.other_points) l.push_back({"other points", kOther});
  } else {
    if (o.volume_points) l.push_back({"segments", SegmentColor(0)});
    if (o.other_points) l.push_back({"not in a segment", kUnsegmented});
  }
  if (o.estimated_poses) {
    l.push_back({"estimated pose (accepted)", {kEstimated.r, kEstimated.g, kEstimated.b, 1}});
    l.push_back({"estimated pose (rejected)", {kRejected.r, kRejected.g, kRejected.b, 1}});
    l.push_back({"the grasped part", {kChosenPart.r, kChosenPart.g, kChosenPart.b, 1}});
  }
  if (o.true_poses) l.push_back({"true pose (outline)", {0.95f, 0.95f, 0.95f, 1}});
  if (o.swept_volumes) {
    l.push_back({"approach sweep", {kApproachSweep.r, kApproachSweep.g, kApproachSweep.b, 1}});
    l.push_back({"closing sweep", {kClosingSweep.r, kClosingSweep.g, kClosingSweep.b, 1}});
  }
  if (o.candidates) {
    for (const auto f : {core::CandidateFate::kChosen, core::CandidateFate::kLowerIndex,
                         core::CandidateFate::kPredictedFailure, core::CandidateFate::kUnreachable,
                         core::CandidateFate::kCollidesWithBox, core::CandidateFate::kLaterSubset})
      l.push_back({std::string(core::CandidateFateName(f)), FateColor(f)});
  }
  return l;
}

namespace {

// The target: the chosen candidate's pose (its index and the pose), checked against the trial.
std::pair<std::optional<size_t>, std::optional<core::Pose>> TargetOf(const TrialView& trial) {
  std::optional<core::Pose> X_WO_target;
  std::optional<size_t> target_pose;
  if (trial.chosen_candidate) {
    const auto c = static_cast<size_t>(*trial.chosen_candidate);
    BINPICK_THROW_UNLESS(c < trial.candidates.size(), "trial " << trial.id << ": chosen candidate "
                                                               << c << " of "
                                                               << trial.candidates.size());
    const auto object = static_cast<size_t>(trial.candidates[c].object);
    BINPICK_THROW_UNLESS(object < trial.poses.size(), "trial " << trial.id << ": candidate " << c
                                                               << " refers to pose " << object
                                                               << " of " << trial.poses.size());
    target_pose = object;
    X_WO_target = trial.poses[object].X_WO;
  }

  return {target_pose, X_WO_target};
}

// The cloud, classified by the executed grasp's swept volume (or coloured by segment), as
// point layers; counts the classes into `out`.
void AddCloud(const TrialView& trial, std::span<const Eigen::Vector3f> cloud_W,
              const TrialAssets& assets, const TrialSceneOptions& o,
              const std::optional<core::Pose>& X_WO_target, TrialScene& out) {
  Scene& s = out.scene;
  const core::GripperModel& g = assets.gripper;
  std::vector<Rgba> colors(cloud_W.size(), kOther);
  std::vector<uint8_t> cls(cloud_W.size(), 0);  // 0 other, 1 inside, 2 target
  if (trial.executed_grasp) {
    const core::CloudIndex index(cloud_W);
    const core::FeatureExtractor extractor(g, assets.features);
    std::vector<core::ClassifiedPoint> points;
    std::unique_ptr<core::TargetSurface> surface;
    core::TargetInstance target;
    if (assets.part_mesh && X_WO_target) {
      surface = std::make_unique<core::TargetSurface>(*assets.part_mesh);
      target = {surface.get(), *X_WO_target};
    }
    extractor.Compute(index, *trial.executed_grasp, surface ? &target : nullptr, &points);
    for (const auto& p : points) cls[p.index] = p.is_target ? 2 : 1;
  }
  float zlo = 1e9f, zhi = -1e9f;
  for (const auto& p : cloud_W)
    if (p.allFinite()) zlo = std::min(zlo, p.z()), zhi = std::max(zhi, p.z());
  if (o.coloring == CloudColoring::kSegment) std::fill(colors.begin(), colors.end(), kUnsegmented);
  for (size_t i = 0; i < cloud_W.size(); ++i) {
    if (!cloud_W[i].allFinite()) continue;
    const float t = zhi > zlo ? (cloud_W[i].z() - zlo) / (zhi - zlo) : 0.5f;
    if (cls[i] == 1)
      ++out.inside;
    else if (cls[i] == 2)
      ++out.target;
    else
      ++out.other;
    if (o.coloring == CloudColoring::kClass) {
      colors[i] = cls[i] == 1 ? kInside : cls[i] == 2 ? kTarget : Shade(kOther, 0.55f + 0.45f * t);
    }
  }
  if (o.coloring == CloudColoring::kSegment) {
    for (size_t k = 0; k < trial.segments.size(); ++k)
      for (const int i : trial.segments[k].indices) {
        BINPICK_THROW_UNLESS(i >= 0 && static_cast<size_t>(i) < cloud_W.size(),
                             "trial " << trial.id << ": segment " << k << " has point " << i
                                      << " of a cloud of " << cloud_W.size());
        colors[static_cast<size_t>(i)] = SegmentColor(static_cast<int>(k));
      }
  }
  if (o.coloring == CloudColoring::kClass) {
    // the others; then the points inside the volume, drawn last and larger, so that they are
    // never hidden
    if (o.other_points) {
      PointLayer cloud{"cloud", {}, {}, o.point_size_px};
      for (size_t i = 0; i < cloud_W.size(); ++i)
        if (cls[i] == 0 || o.volume_points) {
          cloud.points.push_back(cloud_W[i]);
          cloud.colors.push_back(colors[i]);
        }
      s.points.push_back(std::move(cloud));
    }
    if (o.volume_points && out.inside + out.target > 0) {
      PointLayer inside{"swept-volume points", {}, {}, o.point_size_px + 1.5f};
      for (size_t i = 0; i < cloud_W.size(); ++i)
        if (cls[i] != 0) {
          inside.points.push_back(cloud_W[i]);
          inside.colors.push_back(cls[i] == 1 ? kInside : kTarget);
        }
      s.points.push_back(std::move(inside));
    }
  } else {
    // by segment: the segments' points are the first class, the rest the other
    std::vector<uint8_t> in_segment(cloud_W.size(), 0);
    for (const auto& seg : trial.segments)
      for (const int i : seg.indices) in_segment[static_cast<size_t>(i)] = 1;
    PointLayer cloud{"cloud", {}, {}, o.point_size_px};
    for (size_t i = 0; i < cloud_W.size(); ++i)
      if (in_segment[i] ? o.volume_points : o.other_points) {
        cloud.points.push_back(cloud_W[i]);
        cloud.colors.push_back(colors[i]);
      }
    s.points.push_back(std::move(cloud));
  }
}

// The bin (or, without one, the cloud's bounds) as the overview the top and front views frame.
void AddBinAndOverview(std::span<const Eigen::Vector3f> cloud_W, const TrialAssets& assets,
                       const TrialSceneOptions& o, TrialScene& out) {
  Scene& s = out.scene;
  if (!assets.bin.empty()) {
    out.overview = assets.bin.front();
    for (const core::Box& b : assets.bin) {
      out.overview.lo = out.overview.lo.cwiseMin(b.lo);
      out.overview.hi = out.overview.hi.cwiseMax(b.hi);
      if (o.bin)
        s.boxes.push_back({"bin", b, core::Pose::Identity(), kBin, {0.62f, 0.60f, 0.56f, 0.8f}});
    }
  } else {
    core::Box b;
    bool any = false;
    for (const auto& p : cloud_W) {
      if (!p.allFinite()) continue;
      const Eigen::Vector3d q = p.cast<double>();
      if (!any) b.lo = b.hi = q, any = true;
      b.lo = b.lo.cwiseMin(q);
      b.hi = b.hi.cwiseMax(q);
    }
    out.overview =
        any ? b : core::Box{Eigen::Vector3d::Constant(-0.1), Eigen::Vector3d::Constant(0.1)};
  }
}

// The part at each estimated pose (the grasped one highlighted) and at its true pose.
void AddParts(const TrialView& trial, const TrialAssets& assets, const TrialSceneOptions& o,
              const std::optional<size_t>& target_pose, Scene& s) {
  if (assets.part_mesh) {
    for (size_t k = 0; k < trial.poses.size(); ++k) {
      const auto& pose = trial.poses[k];
      if (o.estimated_poses) {
        const Rgba c = target_pose == k ? kChosenPart : pose.accepted ? kEstimated : kRejected;
        s.meshes.push_back({"pose " + std::to_string(k), assets.part_mesh, pose.X_WO, c, false});
      }
      if (o.true_poses && pose.X_WO_true)
        s.meshes.push_back(
            {"true pose " + std::to_string(k), assets.part_mesh, *pose.X_WO_true, kTruth, true});
    }
  }
}

// The executed grasp: swept volumes, the gripper closed and at its approach, the grasp frame.
void AddGrasp(const TrialView& trial, const core::GripperModel& g, const TrialSceneOptions& o,
              TrialScene& out) {
  Scene& s = out.scene;
  if (trial.executed_grasp) {
    const core::Grasp& grasp = *trial.executed_grasp;
    out.X_WG = grasp.X_WG;
    core::Pose X_GA = core::Pose::Identity();
    X_GA.translation() = Eigen::Vector3d(0, 0, -g.approach_distance);
    const core::Pose X_WA = grasp.X_WG * X_GA;
    if (o.swept_volumes) {
      const core::SweptVolume volume(g, grasp.preshape_opening, grasp.grasp_opening);
      for (const core::Finger f : {core::Finger::kPlusY, core::Finger::kMinusY}) {
        s.boxes.push_back({"approach sweep",
                           volume.approach_box(f),
                           grasp.X_WG,
                           kApproachSweep,
                           {kApproachSweep.r, kApproachSweep.g, kApproachSweep.b, 0.7f}});
        s.boxes.push_back({"closing sweep",
                           volume.closing_box(f),
                           grasp.X_WG,
                           kClosingSweep,
                           {kClosingSweep.r, kClosingSweep.g, kClosingSweep.b, 0.9f}});
        Grow(out.grasp_region, volume.approach_box(f), grasp.X_WG);
      }
    }
    if (o.gripper) {
      for (const core::Box& b : core::GripperBoxes(g, grasp.grasp_opening))
        s.meshes.push_back({"gripper", BoxMesh(b), grasp.X_WG, kGripper, false});
      for (const core::Box& b : core::GripperBoxes(g, grasp.preshape_opening))
        s.meshes.push_back({"gripper at approach", BoxMesh(b), X_WA, kGhost, false});
    }
    for (const core::Box& b : core::GripperBoxes(g, grasp.preshape_opening))
      Grow(out.grasp_region, b, grasp.X_WG);
    if (o.grasp_axes) {
      core::Pose X_WT = grasp.X_WG;
      X_WT.translation() = grasp.X_WG * Eigen::Vector3d(0, 0, g.tip_z());
      s.lines.push_back(AxesLayer("grasp frame", X_WT, 0.03, 2.5f));
    }
  }
}

// Every candidate's finger-tip centre and approach, coloured by its fate.
void AddCandidates(const TrialView& trial, const core::GripperModel& g, const TrialSceneOptions& o,
                   Scene& s) {
  if (o.candidates && !trial.candidates.empty()) {
    LineLayer l{"candidates", {}, {}, 1.5f};
    // later-subset first so that the evaluated ones draw over them, the chosen one last
    std::vector<size_t> order(trial.candidates.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    auto rank = [&](size_t i) {
      switch (trial.candidates[i].fate) {
        case core::CandidateFate::kLaterSubset:
          return 0;
        case core::CandidateFate::kChosen:
          return 2;
        default:
          return 1;
      }
    };
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t a, size_t b) { return rank(a) < rank(b); });
    for (const size_t i : order) {
      const auto& c = trial.candidates[i];
      const core::Pose& X = c.grasp_W.X_WG;
      const Eigen::Vector3d tip = X * Eigen::Vector3d(0, 0, g.tip_z());
      const Eigen::Vector3d back = X * Eigen::Vector3d(0, 0, g.tip_z() - 0.02);
      const double half = std::max(c.grasp_W.preshape_opening / 2, 0.005);
      const Rgba col = FateColor(c.fate);
      l.ends.push_back(tip.cast<float>());
      l.ends.push_back(back.cast<float>());
      l.colors.push_back(col);
      l.ends.push_back((X * Eigen::Vector3d(0, -half, g.tip_z())).cast<float>());
      l.ends.push_back((X * Eigen::Vector3d(0, half, g.tip_z())).cast<float>());
      l.colors.push_back(col);
    }
    s.lines.push_back(std::move(l));
  }
}

}  // namespace

TrialScene BuildTrialScene(const TrialView& trial, std::span<const Eigen::Vector3f> cloud_W,
                           const TrialAssets& assets, const TrialSceneOptions& o) {
  TrialScene out;
  out.scene.revision = NewSceneRevision();
  const auto [target_pose, X_WO_target] = TargetOf(trial);
  AddCloud(trial, cloud_W, assets, o, X_WO_target, out);
  AddBinAndOverview(cloud_W, assets, o, out);
  AddParts(trial, assets, o, target_pose, out.scene);
  AddGrasp(trial, assets.gripper, o, out);
  AddCandidates(trial, assets.gripper, o, out.scene);
  return out;
}

OrbitCamera TrialCamera(const TrialScene& scene, ViewPreset preset, double aspect) {
  if (preset == ViewPreset::kGrasp && scene.grasp_region && scene.X_WG) {
    OrbitCamera c = OrbitCamera::Fit(*scene.grasp_region, ViewPreset::kGrasp, aspect);
    // look across the closing plane (along the grasp's x), from its upper side and a little
    // above, so that both fingers and the part between them are seen side by side
    Eigen::Vector3d dir = scene.X_WG->linear().col(0);
    if (dir.z() < 0) dir = -dir;
    dir = (dir + 0.25 * Eigen::Vector3d::UnitZ()).normalized();
    c.pitch = std::asin(std::clamp(dir.z(), -1.0, 1.0));
    c.yaw = std::atan2(dir.x(), -dir.y());
    return c;
  }
  return OrbitCamera::Fit(scene.overview,
                          preset == ViewPreset::kGrasp ? ViewPreset::kFront : preset, aspect);
}

}  // namespace binpick::render
