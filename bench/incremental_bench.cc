// Incremental perception against the whole pipeline, on the same frames (docs/performance.md):
// each bin is a pile picked until it ends, as `binpick clear --incremental` picks it. Every
// frame after a bin's first is decided twice, by the whole pipeline and with the bin's earlier
// frame kept (core::PriorPerception), both in training mode on one thread by default; the
// incremental decision's grasp is executed. Each decision's poses are scored against the
// simulator's truth: a part at least half visible is found when an accepted estimate is within
// 5 mm and 5° of it (modulo its symmetry). Reported: the median decision time of each, the
// fraction found by each, and the accepted poses that are wrong.
//   build/bench/binpick_incremental_bench [BINS] [PART] [--seed S] [--threads N] [--picks N]
//       [--reestimate-rejected] [--no-track] [--max-changed F] [--grow PX] [--min-overlap F]
//       [--cloud]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <tbb/global_control.h>

#include "app/workflows/assets.h"
#include "app/workflows/trial_runner.h"
#include "core/perception/segmentation.h"
#include "core/pipeline/picking_pipeline.h"
#include "core/sim/simulated_cell.h"

namespace {

using namespace binpick;

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())))];
}

double Stage(const core::Decision& d, const std::string& name) {
  for (const auto& [stage, seconds] : d.timings) {
    if (stage == name) return seconds;
  }
  return 0;
}

// What one way of deciding adds up to over the frames after each bin's first.
struct Tally {
  int half_visible = 0, found = 0, accepted = 0, wrong = 0, kept = 0, tracked = 0, estimated = 0;
  std::vector<double> decide, pose, segment, candidates, select;
};

// Scores a decision's accepted poses against the truth.
void Score(const core::Decision& d, const std::vector<core::Pose>& truth,
           const std::vector<double>& visible, const core::PartSymmetry& symmetry, Tally& t) {
  std::set<size_t> found;
  for (const auto& e : d.estimates) {
    if (!e) continue;
    (e->kept ? t.kept : e->tracked ? t.tracked : t.estimated) += 1;
    if (!e->accepted) continue;
    ++t.accepted;
    bool right = false;
    for (size_t q = 0; q < truth.size(); ++q) {
      const core::PoseError err = core::ComparePoses(e->X_WO, truth[q], symmetry);
      if (err.translation <= 0.005 && err.rotation <= 5 * M_PI / 180) {
        right = true;
        found.insert(q);
      }
    }
    t.wrong += !right;
  }
  for (size_t q = 0; q < visible.size(); ++q) {
    if (visible[q] < 0.5) continue;
    ++t.half_visible;
    t.found += found.count(q) > 0;
  }
  t.decide.push_back(Stage(d, "decide"));
  t.pose.push_back(Stage(d, "pose"));
  t.segment.push_back(Stage(d, "cloud") + Stage(d, "segment"));
  t.candidates.push_back(Stage(d, "candidates"));
  t.select.push_back(Stage(d, "select"));
}

void Print(const char* name, const Tally& t) {
  std::printf(
      "  %-12s decision median %6.1f ms (90th percentile %6.1f): cloud and segmentation %5.1f, "
      "pose estimation %6.1f, candidates %5.1f, selection %5.1f ms\n"
      "  %-12s found %d of %d half-visible parts (%.1f %%); accepted %d, wrong %d; estimates "
      "kept %d, tracked %d, estimated %d\n",
      name, 1000 * Median(t.decide), 1000 * Quantile(t.decide, 0.9), 1000 * Median(t.segment),
      1000 * Median(t.pose), 1000 * Median(t.candidates), 1000 * Median(t.select), "", t.found,
      t.half_visible, 100.0 * t.found / std::max(1, t.half_visible), t.accepted, t.wrong, t.kept,
      t.tracked, t.estimated);
}

struct Options {
  int bins = 10;
  std::string part = "l_bracket";
  uint64_t seed = 160000;
  int threads = 1, picks = 12;
  bool frame = true;
  core::PriorPerception keep;
};

std::optional<Options> Parse(int argc, char** argv) {
  Options o;
  std::vector<std::string> positional;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto value = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    const char* v = nullptr;
    if (a == "--seed" && (v = value())) {
      o.seed = std::strtoull(v, nullptr, 10);
    } else if (a == "--threads" && (v = value())) {
      o.threads = std::atoi(v);
    } else if (a == "--picks" && (v = value())) {
      o.picks = std::atoi(v);
    } else if (a == "--max-changed" && (v = value())) {
      o.keep.max_changed = std::atof(v);
    } else if (a == "--grow" && (v = value())) {
      o.keep.grow = std::atoi(v);
    } else if (a == "--min-overlap" && (v = value())) {
      o.keep.min_overlap = std::atof(v);
    } else if (a == "--reestimate-rejected") {
      o.keep.reestimate_rejected = true;
    } else if (a == "--no-track") {
      o.keep.track = false;
    } else if (a == "--cloud") {
      o.frame = false;
    } else if (a.rfind("--", 0) == 0) {
      std::fprintf(stderr, "binpick_incremental_bench: unknown or incomplete option %s\n",
                   a.c_str());
      return std::nullopt;
    } else {
      positional.push_back(a);
    }
  }
  if (!positional.empty()) o.bins = std::atoi(positional[0].c_str());
  if (positional.size() > 1) o.part = positional[1];
  if (o.bins < 1 || o.threads < 1 || o.picks < 1) {
    std::fprintf(stderr, "binpick_incremental_bench: BINS, --threads and --picks must be >= 1\n");
    return std::nullopt;
  }
  return o;
}

// The cell's part index most of a segment's pixels show, or -1.
int TargetOf(const core::Decision& d, int pose, const sim::SimulatedCell& cell,
             const core::DepthImage& frame) {
  const std::vector<int> pixel_of = core::CloudPixels(frame);
  const core::Segment& s =
      d.segments[static_cast<size_t>(d.poses[static_cast<size_t>(pose)].first)];
  return core::MajorityLabel(s.indices,
                             [&](int i) {
                               return cell.last_frame()
                                   .object[static_cast<size_t>(pixel_of[static_cast<size_t>(i)])];
                             })
      .value_or(-1);
}

}  // namespace

int main(int argc, char** argv) {
  const std::optional<Options> parsed = Parse(argc, argv);
  if (!parsed) return 1;
  const Options& o = *parsed;
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism,
                              static_cast<size_t>(o.threads));
  std::unique_ptr<sim::SimulatedCell> cell;
  std::unique_ptr<core::PickingPipeline> pipeline;
  core::PartSymmetry symmetry;
  try {
    const sim::CellConfig config = app::CellConfigFor(app::LoadPart(o.part), app::kPartsPerPile);
    symmetry = config.part.Symmetry();
    cell = app::MakeCell(config);
    const storage::GraspDatabaseFile db = app::LoadGraspDatabase(o.part);
    pipeline =
        std::make_unique<core::PickingPipeline>(app::SimPipelineConfig(*cell, db.grasps, o.frame));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "binpick_incremental_bench: %s\n", e.what());
    return 1;
  }
  Tally whole, incremental;
  int picks = 0, frames = 0;
  for (int b = 0; b < o.bins; ++b) {
    const uint64_t seed = o.seed + static_cast<uint64_t>(b);
    if (auto pile = cell->NewPile(seed); !pile) {
      std::fprintf(stderr, "bin %d: %s\n", b, pile.error().c_str());
      return 1;
    }
    core::DepthImage before;
    core::Decision last;
    for (int k = 0; k < o.picks; ++k) {
      const auto frame = cell->Capture();
      if (!frame) {
        std::fprintf(stderr, "bin %d: %s\n", b, frame.error().c_str());
        return 1;
      }
      const std::vector<core::Pose> truth = cell->PartPoses();
      const std::vector<double> visible = cell->VisibleFractions();
      core::Decision full = pipeline->Decide(frame.value(), true, nullptr);
      core::Decision chosen_from;
      if (k == 0) {
        chosen_from = std::move(full);
      } else {
        core::PriorPerception prior = o.keep;
        prior.frame = &before;
        prior.segments = last.segments;
        prior.estimates = last.estimates;
        core::Decision inc = pipeline->Decide(frame.value(), true, nullptr,
                                              core::ChoiceRule::kIndex, {}, {}, &prior);
        Score(full, truth, visible, symmetry, whole);
        Score(inc, truth, visible, symmetry, incremental);
        ++frames;
        chosen_from = std::move(inc);
      }
      if (!chosen_from.chosen) break;
      const core::GraspCandidate& pick =
          chosen_from.candidates[static_cast<size_t>(*chosen_from.chosen)];
      core::PickRequest request{pick.grasp_W,
                                TargetOf(chosen_from, pick.object, *cell, frame.value()),
                                chosen_from.joints[static_cast<size_t>(*chosen_from.chosen)]};
      if (auto outcome = cell->Execute(request); !outcome) {
        std::fprintf(stderr, "bin %d pick %d: %s\n", b, k, outcome.error().c_str());
        return 1;
      }
      ++picks;
      before = frame.value();
      last = std::move(chosen_from);
      const std::vector<bool> in_bin = cell->PartsInBin();
      if (std::none_of(in_bin.begin(), in_bin.end(), [](bool x) { return x; })) break;
    }
    std::fprintf(stderr, "bin %d of %d (seed %llu): %d picks in all, %d frames compared\n", b + 1,
                 o.bins, static_cast<unsigned long long>(seed), picks, frames);
  }
  std::printf(
      "%s, %d bins of %d (seeds %llu..%llu), %s perception, training mode, %d thread(s), at most "
      "%d picks a bin; %d frames after a bin's first (max_changed %.3f, grow %d px, min_overlap "
      "%.2f, %s, %s):\n",
      o.part.c_str(), o.bins, app::kPartsPerPile, static_cast<unsigned long long>(o.seed),
      static_cast<unsigned long long>(o.seed + static_cast<uint64_t>(o.bins) - 1),
      o.frame ? "frame" : "cloud", o.threads, o.picks, frames, o.keep.max_changed, o.keep.grow,
      o.keep.min_overlap, o.keep.reestimate_rejected ? "rejected estimated again" : "rejected kept",
      o.keep.track ? "tracked" : "not tracked");
  Print("whole", whole);
  Print("incremental", incremental);
  return 0;
}
