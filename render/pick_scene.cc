#include "render/pick_scene.h"

#include <algorithm>

#include "core/error.h"
#include "core/grasp_planner.h"

namespace binpick::render {
namespace {

const Rgba kTarget{0.35f, 0.85f, 0.45f, 1};
const Rgba kTouched{0.98f, 0.55f, 0.20f, 1};
const Rgba kOther{0.62f, 0.64f, 0.68f, 1};
const Rgba kGripper{0.45f, 0.62f, 0.95f, 0.85f};
const Rgba kBin{0.42f, 0.40f, 0.38f, 0.14f};

}  // namespace

Scene PickMomentScene(const TrialAssets& assets, const PickMoment& m) {
  BINPICK_THROW_UNLESS(m.shown.size() == m.X_WO.size() && m.touched.size() == m.X_WO.size(),
                       "a pick moment of " << m.X_WO.size() << " parts with " << m.shown.size()
                                           << " shown and " << m.touched.size()
                                           << " touched flags");
  BINPICK_THROW_UNLESS(assets.part_mesh != nullptr, "a pick moment needs the part's mesh");
  Scene s;
  for (const core::Box& b : assets.bin)
    s.boxes.push_back({"bin", b, core::Pose::Identity(), kBin, kBin});
  for (size_t i = 0; i < m.X_WO.size(); ++i) {
    if (!m.shown[i]) continue;
    const bool target = static_cast<int>(i) == m.target;
    s.meshes.push_back({target         ? "target"
                        : m.touched[i] ? "touched"
                                       : "part",
                        assets.part_mesh, m.X_WO[i],
                        target         ? kTarget
                        : m.touched[i] ? kTouched
                                       : kOther,
                        true});
  }
  for (const core::Box& b : core::GripperBoxes(assets.gripper, m.opening))
    s.meshes.push_back({"gripper", BoxMesh(b), m.X_WG, kGripper, false});
  return s;
}

OrbitCamera PickCamera(const TrialAssets& assets, double lift, double transfer, double aspect) {
  // the bin and the space above it the part is lifted through; of the transfer only its start
  // (a frame that shows the whole carry makes the pile too small to read)
  core::Box region{Eigen::Vector3d(-0.09, -0.08, -0.01), Eigen::Vector3d(0.09, 0.08, 0.08)};
  for (const core::Box& b : assets.bin) {
    region.lo = region.lo.cwiseMin(b.lo);
    region.hi = region.hi.cwiseMax(b.hi);
  }
  region.hi.z() = std::max(region.hi.z(), lift + 0.04);
  region.hi.x() += std::min(transfer, 0.1);
  return OrbitCamera::Fit(region, ViewPreset::kFront, aspect);
}

std::vector<LegendEntry> PickLegend() {
  return {{"the target", kTarget},
          {"touched so far", kTouched},
          {"other parts", kOther},
          {"gripper", kGripper}};
}

}  // namespace binpick::render
