// Pose estimation against the simulated cell's ground truth (figures in docs/performance.md):
// piles are dropped, captured and segmented; every part-sized segment gets a CVFH/CRH + ICP
// estimate; each segment is matched to the part most of its points belong to (per-pixel ground
// truth). Reported: the fraction of the parts at least half visible whose accepted estimate is
// within 5 mm and 5° (modulo the part's symmetry), the rate of accepted wrong poses, and the
// time of each stage.
//   build/bench/binpick_pose_bench [PILES] [PART] [SUBDIVISIONS] [-v]
// -v prints every segment's estimate against the truth.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/part_model.h"
#include "core/perception/pose_estimation.h"
#include "core/perception/segmentation.h"
#include "core/sim/simulated_cell.h"

namespace {

using namespace binpick;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  const int piles = argc > 1 ? std::atoi(argv[1]) : 20;
  const std::string part_name = argc > 2 ? argv[2] : "l_bracket";
  sim::CellConfig config;
  config.part = core::MakeBuiltInPart(part_name);
  core::PoseEstimationConfig pose_config;
  if (argc > 3) pose_config.sphere_subdivisions = std::atoi(argv[3]);
  const bool verbose = argc > 4 && std::string(argv[4]) == "-v";
  core::PartSymmetry symmetry;
  symmetry.axis_O = config.part.symmetry_axis;
  pose_config.symmetry = symmetry;

  auto t0 = Clock::now();
  const core::PoseEstimator estimator(config.part.mesh, pose_config);
  std::printf("view database: %d views in %.3f s\n", estimator.num_views(), Seconds(t0));
  auto made = sim::SimulatedCell::Create(config);
  if (!made) {
    std::fprintf(stderr, "%s\n", made.error().c_str());
    return 1;
  }
  auto cell = std::move(made).value();

  core::SegmentationConfig seg_config;
  seg_config.box_inside = {{-config.bin.inner_x / 2, -config.bin.inner_y / 2, 0},
                           {config.bin.inner_x / 2, config.bin.inner_y / 2, 1}};
  Eigen::Vector3d e = config.part.mesh.Bounds().Size();
  std::sort(e.data(), e.data() + 3, std::greater<>());
  seg_config.part_extents = e;

  const double tol_t = 0.005, tol_r = 5 * M_PI / 180;
  int half_visible = 0, found = 0, accepted = 0, accepted_wrong = 0, estimates = 0;
  int rejected_right = 0, ambiguous = 0;
  std::vector<double> segment_s, estimate_s, per_segment_s, t_err, r_err;
  for (int p = 0; p < piles; ++p) {
    if (auto pile = cell->NewPile(5000 + p); !pile) {
      std::fprintf(stderr, "pile %d: %s\n", p, pile.error().c_str());
      return 1;
    }
    const auto frame = cell->Capture();
    const core::DepthImage& image = frame.value();
    const std::vector<Eigen::Vector3f> cloud = core::DepthImageToCloud(image);
    std::vector<int> truth;  // the ground-truth part of each cloud point
    for (size_t i = 0; i < image.depth.size(); ++i) {
      if (image.depth[i] > 0) truth.push_back(cell->last_frame().object[i]);
    }
    const std::vector<double> visible = cell->VisibleFractions();
    const std::vector<core::Pose> poses = cell->PartPoses();

    auto s0 = Clock::now();
    const std::vector<core::Segment> segments = core::SegmentCloud(cloud, seg_config);
    segment_s.push_back(Seconds(s0));
    s0 = Clock::now();
    const auto estimated = estimator.EstimateSegments(image, cloud, segments);
    estimate_s.push_back(Seconds(s0));
    int sized = 0;
    std::map<int, bool> right_for_part;  // part → an accepted estimate within tolerance
    for (size_t s = 0; s < segments.size(); ++s) {
      if (!segments[s].part_sized) continue;
      ++sized;
      if (!estimated[s]) continue;
      ++estimates;
      const int part = core::MajorityLabel(segments[s].indices, [&](int i) {
                         return truth[static_cast<size_t>(i)];
                       }).value_or(-1);
      bool right = false;
      if (part >= 0) {
        const core::PoseError err =
            core::ComparePoses(estimated[s]->X_WO, poses[static_cast<size_t>(part)], symmetry);
        right = err.translation <= tol_t && err.rotation <= tol_r;
        if (estimated[s]->accepted) {
          t_err.push_back(err.translation);
          r_err.push_back(err.rotation);
        }
      }
      if (verbose && part >= 0) {
        const core::PoseError err =
            core::ComparePoses(estimated[s]->X_WO, poses[static_cast<size_t>(part)], symmetry);
        std::printf(
            "pile %d segment %zu: part %d (%d of %zu points, %.0f %% visible): error norm "
            "%.2f mm, inliers %.2f, violations %.2f, %s%s -> %.1f mm %.1f deg from truth\n",
            p, s, part,
            static_cast<int>(std::count_if(segments[s].indices.begin(), segments[s].indices.end(),
                                           [&](int i) { return truth[static_cast<size_t>(i)] == part; })),
            segments[s].indices.size(), 100 * visible[part],
            1000 * estimated[s]->error, estimated[s]->inlier_fraction, estimated[s]->violations,
            estimated[s]->accepted ? "accepted" : "rejected",
            estimated[s]->ambiguous ? " (ambiguous)" : "", 1000 * err.translation,
            err.rotation * 180 / M_PI);
      }
      ambiguous += estimated[s]->ambiguous;
      if (estimated[s]->accepted) {
        ++accepted;
        if (!right) ++accepted_wrong;
        if (right && part >= 0) right_for_part[part] = true;
      } else if (right) {
        ++rejected_right;
      }
    }
    if (sized > 0) per_segment_s.push_back(estimate_s.back() / sized);
    for (size_t i = 0; i < poses.size(); ++i) {
      if (visible[i] < 0.5) continue;
      ++half_visible;
      found += right_for_part.count(static_cast<int>(i)) > 0;
    }
  }
  std::printf("\n%s, %d piles of 9 (seeds 5000..%d), %d views, 2 threads:\n", part_name.c_str(),
              piles, 5000 + piles - 1, estimator.num_views());
  std::printf("  parts at least half visible:            %d\n", half_visible);
  std::printf("  of them with an accepted estimate within 5 mm and 5 deg: %d (%.1f %%)\n", found,
              100.0 * found / std::max(1, half_visible));
  std::printf("  estimates: %d, accepted (error <= %.3f m): %d\n", estimates, pose_config.max_error,
              accepted);
  std::printf("  accepted but wrong (> 5 mm or > 5 deg, or not a part): %d (%.1f %% of accepted)\n",
              accepted_wrong, 100.0 * accepted_wrong / std::max(1, accepted));
  std::printf("  rejected but right: %d (ambiguous: %d of the %d estimates)\n", rejected_right,
              ambiguous, estimates);
  std::printf("  accepted error vs truth: median %.2f mm, %.2f deg\n", 1000 * Median(t_err),
              180 / M_PI * Median(r_err));
  std::printf("  segmentation per pile:      median %.1f ms\n", 1000 * Median(segment_s));
  std::printf("  pose estimation per pile:   median %.1f ms (all part-sized segments)\n",
              1000 * Median(estimate_s));
  std::printf("  pose estimation per segment: median %.1f ms (pile time / segments)\n",
              1000 * Median(per_segment_s));
  return 0;
}
