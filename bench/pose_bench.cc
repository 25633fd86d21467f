// Pose estimation against the simulated cell's ground truth (figures in docs/performance.md):
// piles are dropped, captured and segmented; every part-sized segment gets a CVFH/CRH + ICP
// estimate; each segment is matched to the part most of its points belong to (per-pixel ground
// truth), and each estimate is right when it is within 5 mm and 5° (modulo the part's symmetry)
// of that part or of any other (a segment mostly of one part can give its neighbour's pose).
// Reported: the fraction of the parts at least half visible with a right accepted estimate,
// the rate of accepted wrong poses, and the time of each stage.
//   build/bench/binpick_pose_bench [PILES] [PART] [SUBDIVISIONS] [-v [DIR]] [--frame]
// -v prints every segment's estimate against the truth (and, with DIR, writes a picture of each
// pile: its pixels by true part, and by segment); --frame segments the depth frame
// (SegmentFrame) and judges poses by the whole frame (PoseEstimationConfig::frame_ranking).
// For sweeps, the environment overrides configuration fields: BP_FLIP (flipped), BP_TURNS
// (frame_winner_turns), BP_PLANES (frame_planes), BP_PAIR (pair_fraction), BP_REFINED (refined
// and frame_refined), BP_NEAREST (nearest views), BP_MAXV (the violation gates), BP_RANKED
// (frame_ranked), BP_ROUNDS (scene_rounds), BP_AMB (ambiguity_fraction), BP_POLISH
// (frame_polished), BP_ICPIT (icp_iterations), BP_MIN_INLIERS (frame_min_inliers),
// BP_CONTAINER_MARGIN (container_margin), BP_NO_CONTAINER=1 (no container_W), BP_MAX_FRACTION
// (the segmentation's max_fraction), BP_FIRST_SEED (the first pile's seed, 5000);
// BP_POSES=1 with -v prints each estimate's and its truth's pose matrices.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "app/workflows/assets.h"
#include "core/camera.h"
#include "core/part_model.h"
#include "core/perception/pose_estimation.h"
#include "core/perception/segmentation.h"
#include "core/sim/simulated_cell.h"
#include "render/image.h"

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

void Colour(int id, uint8_t* px) {
  static const uint8_t k[][3] = {{230, 25, 75},  {60, 180, 75},   {255, 225, 25}, {0, 130, 200},
                                 {245, 130, 48}, {145, 30, 180},  {70, 240, 240}, {240, 50, 230},
                                 {210, 245, 60}, {250, 190, 212}, {0, 128, 128},  {170, 110, 40}};
  const auto* c = k[static_cast<size_t>(id) % 12];
  px[0] = c[0];
  px[1] = c[1];
  px[2] = c[2];
  px[3] = 255;
}

// The pile's pixels coloured by true part (left) and by segment (right: part-sized segments in
// colour, brighter when accepted; other segments grey), for looking at failures.
void DumpPile(const std::string& dir, int pile, const core::DepthImage& image,
              const std::vector<int32_t>& object, const std::vector<core::Segment>& segments,
              const std::vector<std::optional<core::PoseEstimate>>& estimated) {
  const int w = image.camera.width, h = image.camera.height;
  render::Image out = render::Image::Filled(2 * w, h, 0, 0, 0);
  const std::vector<int> pixel_of = core::CloudPixels(image);
  for (size_t i = 0; i < object.size(); ++i) {
    const int x = static_cast<int>(i) % w, y = static_cast<int>(i) / w;
    if (image.depth[i] == 0) continue;
    if (object[i] >= 0) {
      Colour(object[i], out.at(x, y));
    } else {
      uint8_t* px = out.at(x, y);
      px[0] = px[1] = px[2] = 60;
    }
  }
  for (size_t s = 0; s < segments.size(); ++s) {
    for (const int i : segments[s].indices) {
      const int pix = pixel_of[static_cast<size_t>(i)];
      uint8_t* px = out.at(w + pix % w, pix / w);
      if (segments[s].part_sized) {
        Colour(static_cast<int>(s), px);
        const bool ok = estimated[s] && estimated[s]->accepted;
        if (!ok) {
          for (int c = 0; c < 3; ++c) px[c] = static_cast<uint8_t>(px[c] / 2);
        }
      } else {
        px[0] = px[1] = px[2] = 120;
      }
    }
  }
  // the bin's part of the frame, 3× enlarged
  int x0 = w, x1 = 0, y0 = h, y1 = 0;
  for (size_t i = 0; i < object.size(); ++i) {
    if (object[i] < 0) continue;
    x0 = std::min(x0, static_cast<int>(i) % w);
    x1 = std::max(x1, static_cast<int>(i) % w);
    y0 = std::min(y0, static_cast<int>(i) / w);
    y1 = std::max(y1, static_cast<int>(i) / w);
  }
  if (x1 < x0) return;
  x0 = std::max(0, x0 - 5), y0 = std::max(0, y0 - 5), x1 = std::min(w - 1, x1 + 5),
  y1 = std::min(h - 1, y1 + 5);
  const int cw = x1 - x0 + 1, ch = y1 - y0 + 1, k = 3;
  render::Image crop = render::Image::Filled(2 * cw * k + k, ch * k, 255, 255, 255);
  for (int half = 0; half < 2; ++half) {
    for (int y = 0; y < ch * k; ++y) {
      for (int x = 0; x < cw * k; ++x) {
        const uint8_t* src = out.at(half * w + x0 + x / k, y0 + y / k);
        std::copy(src, src + 4, crop.at(half * (cw * k + k) + x, y));
      }
    }
  }
  (void)render::WritePng(dir + "/pile" + std::to_string(pile) + ".png", crop);
}

// The configuration fields the environment overrides, for sweeps (see the top of this file).
void ApplyEnvironment(core::PoseEstimationConfig& pose_config) {
  if (const char* e = std::getenv("BP_FLIP")) pose_config.flipped = std::atoi(e);
  if (const char* e = std::getenv("BP_TURNS")) pose_config.frame_winner_turns = std::atoi(e);
  if (const char* e = std::getenv("BP_PLANES")) pose_config.frame_planes = std::atoi(e);
  if (const char* e = std::getenv("BP_PAIR")) pose_config.pair_fraction = std::atof(e);
  if (const char* e = std::getenv("BP_MAXV"))
    pose_config.max_violations = pose_config.frame_max_violations = std::atof(e);
  if (const char* e = std::getenv("BP_REFINED"))
    pose_config.refined = pose_config.frame_refined = std::atoi(e);
  if (const char* e = std::getenv("BP_NEAREST"))
    pose_config.nearest_views = pose_config.frame_nearest_views = std::atoi(e);
  if (const char* e = std::getenv("BP_RANKED")) pose_config.frame_ranked = std::atoi(e);
  if (const char* e = std::getenv("BP_ROUNDS")) pose_config.scene_rounds = std::atoi(e);
  if (const char* e = std::getenv("BP_AMB")) pose_config.ambiguity_fraction = std::atof(e);
  if (const char* e = std::getenv("BP_POLISH")) pose_config.frame_polished = std::atoi(e);
  if (const char* e = std::getenv("BP_ICPIT")) pose_config.icp_iterations = std::atoi(e);
  if (const char* e = std::getenv("BP_MIN_INLIERS")) pose_config.frame_min_inliers = std::atof(e);
}

// What the piles add up to.
struct Tally {
  int half_visible = 0, found = 0, accepted = 0, accepted_wrong = 0, estimates = 0;
  int rejected_right = 0, ambiguous = 0, with_segment = 0, right_other = 0;
  std::vector<double> segment_s, estimate_s, per_segment_s, t_err, r_err;
};

// One pile's frame with its ground truth.
struct PileView {
  int pile = 0;
  const core::DepthImage* image = nullptr;
  const std::vector<Eigen::Vector3f>* cloud = nullptr;
  const std::vector<int>* truth = nullptr;  // the ground-truth part of each cloud point
  const std::vector<double>* visible = nullptr;
  const std::vector<core::Pose>* poses = nullptr;
};

// -v: one estimate of a part-sized segment against the truth of its majority part.
void PrintEstimate(const PileView& v, size_t s, int part, const core::Segment& segment,
                   const core::PoseEstimate& estimate, const core::PoseEstimator& estimator,
                   const core::PartSymmetry& symmetry) {
  const core::Pose& truth_pose = (*v.poses)[static_cast<size_t>(part)];
  const core::PoseError err = core::ComparePoses(estimate.X_WO, truth_pose, symmetry);
  std::printf(
      "pile %d segment %zu: part %d (%d of %zu points, %.0f %% visible): error norm "
      "%.2f mm, inliers %.2f, violations %.2f, %s%s -> %.1f mm %.1f deg from truth\n",
      v.pile, s, part,
      static_cast<int>(
          std::count_if(segment.indices.begin(), segment.indices.end(),
                        [&](int i) { return (*v.truth)[static_cast<size_t>(i)] == part; })),
      segment.indices.size(), 100 * (*v.visible)[static_cast<size_t>(part)], 1000 * estimate.error,
      estimate.inlier_fraction, estimate.violations, estimate.accepted ? "accepted" : "rejected",
      estimate.ambiguous ? " (ambiguous)" : "", 1000 * err.translation, err.rotation * 180 / M_PI);
  std::vector<Eigen::Vector3f> seg_points;
  for (const int i : segment.indices) seg_points.push_back((*v.cloud)[static_cast<size_t>(i)]);
  const core::PoseEstimate at_truth = estimator.Evaluate(seg_points, truth_pose, v.image);
  const Eigen::AngleAxisd rel(estimate.X_WO.linear().transpose() * truth_pose.linear());
  std::printf("    relative rotation about (%.2f %.2f %.2f) in O\n", rel.axis().x(), rel.axis().y(),
              rel.axis().z());
  if (std::getenv("BP_POSES")) {
    const Eigen::Matrix4d a = estimate.X_WO.matrix(), b = truth_pose.matrix();
    for (int r = 0; r < 3; ++r)
      std::printf("    est %7.3f %7.3f %7.3f %8.4f   true %7.3f %7.3f %7.3f %8.4f\n", a(r, 0),
                  a(r, 1), a(r, 2), a(r, 3), b(r, 0), b(r, 1), b(r, 2), b(r, 3));
  }
  // how far the part's vertices reach outside the box's inside (below the floor, beyond a
  // wall), at the estimate and at the truth: a part cannot be there
  std::printf("    outside the box by %.1f mm; at the truth %.1f mm\n", 1000 * estimate.outside,
              1000 * at_truth.outside);
  std::printf("    explained %d through %d; at the truth: explained %d through %d, error %.2f mm\n",
              estimate.explained_pixels, estimate.through_pixels, at_truth.explained_pixels,
              at_truth.through_pixels, 1000 * at_truth.error);
}

// Scores one pile's estimates against its truth into `t`.
void ScorePile(const PileView& v, const std::vector<core::Segment>& segments,
               const std::vector<std::optional<core::PoseEstimate>>& estimated,
               const core::PoseEstimator& estimator, const core::PartSymmetry& symmetry,
               bool verbose, Tally& t) {
  const double tol_t = 0.005, tol_r = 5 * M_PI / 180;
  const std::vector<int>& truth = *v.truth;
  const std::vector<core::Pose>& poses = *v.poses;
  int sized = 0;
  std::map<int, bool> right_for_part;  // part → an accepted estimate within tolerance
  std::map<int, bool> segmented;       // part → the majority of a part-sized segment
  for (size_t s = 0; s < segments.size(); ++s) {
    const int part = core::MajorityLabel(segments[s].indices, [&](int i) {
                       return truth[static_cast<size_t>(i)];
                     }).value_or(-1);
    if (!segments[s].part_sized) {
      if (verbose && segments[s].indices.size() >= 200) {
        std::printf(
            "pile %d segment %zu (%zu points, majority part %d): not part-sized, "
            "extents %.1f %.1f %.1f mm\n",
            v.pile, s, segments[s].indices.size(), part, 1000 * segments[s].extents.x(),
            1000 * segments[s].extents.y(), 1000 * segments[s].extents.z());
      }
      continue;
    }
    ++sized;
    if (!estimated[s]) continue;
    ++t.estimates;
    if (part >= 0) segmented[part] = true;
    // the part the estimate is right for: the segment's majority part, or another (a segment
    // mostly of one part can give the pose of its neighbour, seen in the rest of the frame)
    int right_part = -1;
    for (size_t q = 0; q < poses.size(); ++q) {
      const core::PoseError err = core::ComparePoses(estimated[s]->X_WO, poses[q], symmetry);
      if (err.translation <= tol_t && err.rotation <= tol_r &&
          (right_part < 0 || static_cast<int>(q) == part)) {
        right_part = static_cast<int>(q);
      }
    }
    const bool right = right_part >= 0;
    if (right && right_part != part) ++t.right_other;
    if (right && estimated[s]->accepted) {
      const core::PoseError err =
          core::ComparePoses(estimated[s]->X_WO, poses[static_cast<size_t>(right_part)], symmetry);
      t.t_err.push_back(err.translation);
      t.r_err.push_back(err.rotation);
    }
    if (verbose && part >= 0)
      PrintEstimate(v, s, part, segments[s], *estimated[s], estimator, symmetry);
    t.ambiguous += estimated[s]->ambiguous;
    if (estimated[s]->accepted) {
      ++t.accepted;
      if (!right) ++t.accepted_wrong;
      if (right) right_for_part[right_part] = true;
    } else if (right) {
      ++t.rejected_right;
    }
  }
  if (sized > 0) t.per_segment_s.push_back(t.estimate_s.back() / sized);
  for (size_t i = 0; i < poses.size(); ++i) {
    if ((*v.visible)[i] < 0.5) continue;
    ++t.half_visible;
    t.found += right_for_part.count(static_cast<int>(i)) > 0;
    if (verbose && right_for_part.count(static_cast<int>(i)) == 0) {
      std::printf("pile %d part %zu (%.0f %% visible): missed%s\n", v.pile, i,
                  100 * (*v.visible)[i],
                  segmented.count(static_cast<int>(i)) ? "" : " (no part-sized segment of it)");
    }
    t.with_segment += segmented.count(static_cast<int>(i)) > 0;
  }
}

void PrintTally(const Tally& t, const core::PoseEstimationConfig& pose_config) {
  std::printf("  parts at least half visible:            %d\n", t.half_visible);
  std::printf("  of them with an accepted estimate within 5 mm and 5 deg: %d (%.1f %%)\n", t.found,
              100.0 * t.found / std::max(1, t.half_visible));
  std::printf("  of them the majority of a part-sized segment: %d\n", t.with_segment);
  std::printf("  estimates: %d, accepted (error <= %.3f m): %d\n", t.estimates,
              pose_config.max_error, t.accepted);
  std::printf(
      "  accepted but wrong (> 5 mm or > 5 deg from every part): %d (%.1f %% of accepted)\n",
      t.accepted_wrong, 100.0 * t.accepted_wrong / std::max(1, t.accepted));
  std::printf("  rejected but right: %d (ambiguous: %d of the %d estimates)\n", t.rejected_right,
              t.ambiguous, t.estimates);
  std::printf("  right estimates of a part other than the segment's majority: %d\n", t.right_other);
  std::printf("  accepted right, error vs truth: median %.2f mm, %.2f deg\n",
              1000 * Median(t.t_err), 180 / M_PI * Median(t.r_err));
  std::printf("  segmentation per pile:      median %.1f ms\n", 1000 * Median(t.segment_s));
  std::printf("  pose estimation per pile:   median %.1f ms (all part-sized segments)\n",
              1000 * Median(t.estimate_s));
  std::printf("  pose estimation per segment: median %.1f ms (pile time / segments)\n",
              1000 * Median(t.per_segment_s));
}

}  // namespace

int main(int argc_in, char** argv_in) {
  // "--frame": SegmentFrame and frame ranking (binpick collect --perception frame); by default
  // SegmentCloud and poses judged by their segment
  std::vector<char*> args;
  bool by_frame = false;
  for (int i = 0; i < argc_in; ++i) {
    if (std::string(argv_in[i]) == "--frame") {
      by_frame = true;
    } else {
      args.push_back(argv_in[i]);
    }
  }
  const int argc = static_cast<int>(args.size());
  char** argv = args.data();
  const int piles = argc > 1 ? std::atoi(argv[1]) : 20;
  const std::string part_name = argc > 2 ? argv[2] : "l_bracket";
  sim::CellConfig config;
  // a built-in part by name, or any part file by path (a part of one's own: docs/parts.md)
  try {
    config.part = app::LoadPart(part_name);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "binpick_pose_bench: %s\n", e.what());
    return 1;
  }
  core::PoseEstimationConfig pose_config;
  if (argc > 3) pose_config.sphere_subdivisions = std::atoi(argv[3]);
  pose_config.frame_ranking = by_frame;
  ApplyEnvironment(pose_config);
  const int first_seed =
      std::getenv("BP_FIRST_SEED") ? std::atoi(std::getenv("BP_FIRST_SEED")) : 5000;
  const bool verbose = argc > 4 && std::string(argv[4]) == "-v";
  const std::string dump = argc > 5 ? argv[5] : "";
  const core::PartSymmetry symmetry = config.part.Symmetry();
  pose_config.symmetry = symmetry;

  const core::Box box_inside{{-config.bin.inner_x / 2, -config.bin.inner_y / 2, 0},
                             {config.bin.inner_x / 2, config.bin.inner_y / 2, 1}};
  if (!std::getenv("BP_NO_CONTAINER")) {
    pose_config.container_W = box_inside;
    pose_config.container_W->hi.z() = config.bin.wall_height;
  }
  if (const char* e = std::getenv("BP_CONTAINER_MARGIN"))
    pose_config.container_margin = std::atof(e);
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
  seg_config.box_inside = box_inside;
  Eigen::Vector3d e = config.part.mesh.Bounds().Size();
  std::sort(e.data(), e.data() + 3, std::greater<>());
  seg_config.part_extents = e;
  if (const char* v = std::getenv("BP_MAX_FRACTION")) seg_config.max_fraction = std::atof(v);

  Tally tally;
  for (int p = 0; p < piles; ++p) {
    if (auto pile = cell->NewPile(first_seed + p); !pile) {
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
    const std::vector<core::Segment> segments =
        by_frame ? core::SegmentFrame(image, seg_config) : core::SegmentCloud(cloud, seg_config);
    tally.segment_s.push_back(Seconds(s0));
    s0 = Clock::now();
    const auto estimated = estimator.EstimateSegments(image, cloud, segments);
    tally.estimate_s.push_back(Seconds(s0));
    if (!dump.empty()) DumpPile(dump, p, image, cell->last_frame().object, segments, estimated);
    const PileView view{p, &image, &cloud, &truth, &visible, &poses};
    ScorePile(view, segments, estimated, estimator, symmetry, verbose, tally);
  }
  std::printf("\n%s, %d piles of 9 (seeds %d..%d), %d views, 2 threads, %s:\n", part_name.c_str(),
              piles, first_seed, first_seed + piles - 1, estimator.num_views(),
              by_frame ? "SegmentFrame + frame ranking" : "SegmentCloud + segment ranking");
  PrintTally(tally, pose_config);
  return 0;
}
