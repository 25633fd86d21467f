// binpick learning-curve: precision and accuracy of the discriminators against the number of
// training trials, on a held-out part of a store's executed picks (the paper's stated future
// work, docs/results.md).
#include <imgui.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <numeric>
#include <sstream>

#include "app/cli/commands.h"
#include "app/cli/terminal.h"
#include "app/report/trial_pictures.h"
#include "app/workflows/assets.h"
#include "app/workflows/learning.h"
#include "app/workflows/stores.h"
#include "core/cloud_index.h"
#include "core/error.h"
#include "core/evaluation.h"
#include "core/features.h"
#include "core/random.h"
#include "core/target_surface.h"
#include "render/charts.h"

namespace binpick::app {
namespace {

struct CurveOptions {
  std::string store;
  std::string part = "l_bracket";
  std::vector<int> sizes = {25, 50, 100, 200, 400, 700, 1000};
  double test_fraction = 0.3;
  int repeats = 5;
  uint64_t seed = 1;
  std::string plot;
  bool beyond_paper = false;
};

struct Item {
  core::SweptVolumeFeatures coarse;  // the store's 5 × 5 features
  core::SweptVolumeFeatures fine;    // recomputed, 10 × 10 bins of 5 mm
  // with --beyond-paper: each extra feature set, as a histogram of its counts
  std::vector<core::SweptVolumeFeatures> extra;
  int label = 0;
};

struct Column {
  std::string name;
  core::ModelKind kind;
  bool fine;
  int extra = -1;  // index into Item::extra, -1 for the store's or the fine features
};

// One draw's mean counts: k of n summed over `draws` draws, divided by their number and rounded.
// The table prints them and the chart plots their rate, so the two agree point for point.
struct MeanCounts {
  int k = 0;
  int n = 0;
};
MeanCounts MeanOf(long k, long n, int draws) {
  if (draws <= 0) return {};
  const int mn = static_cast<int>(std::lround(double(n) / draws));
  return {std::min(static_cast<int>(std::lround(double(k) / draws)), mn), mn};
}

// Draws `series` (precision and accuracy of each column, in percent) into the PNG `o.plot`.
void WriteCurveChart(const CurveOptions& o, size_t held_out,
                     const std::vector<render::LineSeries>& series) {
  render::LineChart chart;
  chart.title = "learning curves on " + std::filesystem::path(o.store).filename().string() + ": " +
                std::to_string(held_out) + " held-out picks, mean of " + std::to_string(o.repeats) +
                " draws";
  chart.x_label = "training picks";
  chart.y_label = "held-out precision (bright) and accuracy (dim) [%]";
  chart.series = series;
  auto ui = MakeHeadlessUi();
  const render::Image im = ui->Frame(
      900, 560,
      [&] {
        render::Draw(ImGui::GetBackgroundDrawList(), render::Rect{0, 0, 900, 560}, chart);
      },
      1);
  if (auto w = render::WritePng(o.plot, im); !w) throw std::runtime_error(w.error());
  std::cout << "\nwrote " << o.plot << "\n";
}

// Every labelled executed pick of the store with its stored, finer and (with --beyond-paper)
// extra features; throws when fewer than 20 or when the recomputed features contradict the
// stored ones (another part or gripper).
std::vector<Item> LoadItems(const storage::Store& store, const CurveOptions& o,
                            const core::FeatureConfig& fine_config) {
  const core::PartModel part = LoadPart(o.part);
  const core::TargetSurface surface(part.mesh);
  const core::GripperModel gripper = LoadGripper("");
  const core::FeatureExtractor fine_extractor(gripper, fine_config);
  const core::FeatureExtractor paper_extractor(gripper, store.layout().Config());

  std::vector<Item> items;
  const auto rows = store.ListTrials({});
  Progress progress("features", static_cast<int>(rows.size()));
  int done = 0;
  for (const auto& row : rows) {
    progress.Step(++done);
    if (row.label == storage::Label::kUnlabelled || !row.has_features) continue;
    const auto t = store.LoadTrial(row.id, false);
    if (!t->executed_grasp || !t->chosen_candidate) continue;
    auto cloud = store.LoadCloud(row.id);
    if (!cloud) throw std::runtime_error(cloud.error());
    const core::CloudIndex index(cloud.value());
    const auto& pose = t->poses.at(
        static_cast<size_t>(t->candidates.at(static_cast<size_t>(*t->chosen_candidate)).object));
    const core::TargetInstance target{&surface, pose.X_WO};
    Item it;
    it.coarse = *t->features;
    it.fine = fine_extractor.Compute(index, *t->executed_grasp, &target);
    if (o.beyond_paper) {
      for (const core::ExtraFeatures set : core::AllExtraFeatures()) {
        core::SweptVolumeFeatures e;
        e.histogram = core::ComputeExtraFeatures(set, paper_extractor, cloud.value(), index,
                                                 *t->executed_grasp, &target);
        it.extra.push_back(std::move(e));
      }
    }
    it.label = t->label == storage::Label::kSuccess ? 1 : -1;
    // the finer histogram bins the same points: anything else means another part or gripper
    // (up to a point at the target's 3 mm margin may flip, and the sums agree to 2e-4 relative,
    // measured: the stored poses went through quaternions)
    if (std::abs(it.fine.n - it.coarse.n) > std::max(2, it.coarse.n / 100) ||
        std::abs(it.fine.sum_h - it.coarse.sum_h) > 0.002 + 0.02 * std::abs(it.coarse.sum_h)) {
      throw std::runtime_error("trial " + std::to_string(row.id) + ": recomputed features (n " +
                               std::to_string(it.fine.n) + ") differ from the stored ones (n " +
                               std::to_string(it.coarse.n) + "): is --part-type " + o.part +
                               " the trials' part?");
    }
    items.push_back(std::move(it));
  }
  if (items.size() < 20) {
    throw std::invalid_argument("learning-curve needs at least 20 labelled picks, " + o.store +
                                " has " + std::to_string(items.size()));
  }
  return items;
}

void RunCurve(const CurveOptions& o) {
  auto store = OpenStore(o.store);
  core::FeatureConfig fine_config;
  fine_config.bins_y = fine_config.bins_z = 10;
  fine_config.bin_width_y = fine_config.bin_width_z = 0.005;
  const std::vector<Item> items = LoadItems(*store, o, fine_config);
  core::Rng rng(o.seed);
  std::vector<size_t> order(items.size());
  std::iota(order.begin(), order.end(), 0);
  core::Shuffle(std::span<size_t>(order), rng);
  const size_t n_test = std::max<size_t>(10, static_cast<size_t>(o.test_fraction * items.size()));
  const std::vector<size_t> test(order.begin(),
                                 order.begin() + static_cast<std::ptrdiff_t>(n_test));
  const std::vector<size_t> pool(order.begin() + static_cast<std::ptrdiff_t>(n_test), order.end());

  const core::FeatureLayout coarse_layout = store->layout();
  const core::FeatureLayout fine_layout = core::FeatureLayout::Of(fine_config);
  std::vector<Column> columns = {{"SVM (sum h, sum d)", core::ModelKind::kLinearSvm, false},
                                 {"RF 5x5 (25-D)", core::ModelKind::kRandomForest, false},
                                 {"RF 10x10 (100-D)", core::ModelKind::kRandomForest, true},
                                 {"GBT 5x5 (25-D)", core::ModelKind::kBoostedTrees, false}};
  if (o.beyond_paper) {
    const std::vector<core::ExtraFeatures> sets = core::AllExtraFeatures();
    for (size_t k = 0; k < sets.size(); ++k) {
      const int dim = core::ExtraFeaturesSize(sets[k], coarse_layout.Config());
      columns.push_back({"RF " + std::string(core::ExtraFeaturesName(sets[k])) + " (" +
                             std::to_string(dim) + "-D)",
                         core::ModelKind::kRandomForest, false, static_cast<int>(k)});
    }
  }
  auto dataset = [&](const std::vector<size_t>& idx, const Column& c) {
    std::vector<core::SweptVolumeFeatures> f;
    std::vector<int> y;
    for (const size_t i : idx) {
      f.push_back(c.extra >= 0 ? items[i].extra[static_cast<size_t>(c.extra)]
                  : c.fine     ? items[i].fine
                               : items[i].coarse);
      y.push_back(items[i].label);
    }
    if (c.extra >= 0) {
      // an extra set's counts as a one-row histogram of its length
      core::FeatureLayout flat;
      flat.bins_y = static_cast<int>(f.front().histogram.size());
      flat.bins_z = 1;
      return core::MakeDataset(c.kind, flat, f, y);
    }
    return core::MakeDataset(c.kind, c.fine ? fine_layout : coarse_layout, f, y);
  };
  int test_pos = 0;
  for (const size_t i : test) test_pos += items[i].label > 0;
  std::cout << "learning curves on " << storage::ShownLocation(o.store) << ": " << items.size()
            << " labelled picks; " << test.size() << " held out (" << test_pos
            << " success), training sets drawn from " << pool.size() << "; mean of " << o.repeats
            << " draws (seed " << o.seed << ")\n"
            << "precision = success among the held-out picks predicted to succeed; accuracy over "
               "all held-out picks;\neach rate is of one draw's mean counts (the draws' counts "
               "averaged and rounded), [lo, hi] its Wilson 95 % interval; the chart plots the "
               "same rates\n\n";
  std::cout << "| training trials |";
  for (const Column& c : columns) std::cout << " " << c.name << " precision | accuracy |";
  std::cout << "\n| --- |";
  for (size_t k = 0; k < columns.size(); ++k) std::cout << " --- | --- |";
  std::cout << "\n";
  TrainingParams params;
  // the chart's series: precision and accuracy of each column, in percent
  std::vector<render::LineSeries> series;
  const render::Rgba colours[] = {
      {0.95f, 0.75f, 0.25f, 1}, {0.35f, 0.75f, 0.95f, 1}, {0.75f, 0.45f, 0.95f, 1},
      {0.45f, 0.90f, 0.45f, 1}, {0.95f, 0.45f, 0.45f, 1}, {0.95f, 0.95f, 0.95f, 1},
      {0.45f, 0.55f, 0.95f, 1}, {0.95f, 0.60f, 0.85f, 1}, {0.60f, 0.95f, 0.85f, 1}};
  BINPICK_DEMAND(columns.size() <= std::size(colours));  // a colour per column
  for (size_t k = 0; k < columns.size(); ++k) {
    series.push_back({columns[k].name + " precision", {}, {}, colours[k]});
    render::Rgba faint = colours[k];
    faint.r *= 0.6f, faint.g *= 0.6f, faint.b *= 0.6f;
    series.push_back({columns[k].name + " accuracy", {}, {}, faint});
  }
  for (const int size : o.sizes) {
    if (static_cast<size_t>(size) > pool.size()) break;
    std::cout << "| " << size << " |";
    for (const Column& c : columns) {
      // counts summed over the repeats; each repeat predicts the same held-out picks, so the
      // intervals are those of one repeat's counts (the means), not of their sum
      long tp = 0, predicted = 0, correct = 0, judged = 0;
      int n = 0;
      const core::Dataset test_set = dataset(test, c);
      for (int r = 0; r < o.repeats; ++r) {
        std::vector<size_t> draw = pool;
        core::Rng draw_rng(core::SplitMix64(o.seed * 1000003 + static_cast<uint64_t>(size) * 31 +
                                            static_cast<uint64_t>(r)));
        core::Shuffle(std::span<size_t>(draw), draw_rng);
        draw.resize(static_cast<size_t>(size));
        const core::Dataset train = dataset(draw, c);
        const auto [pos, neg] = train.ClassCounts();
        if (pos == 0 || neg == 0) continue;
        params.seed = draw_rng();
        const TrainedModel m = TrainAndValidate(train, params, 0);
        const core::ConfusionMatrix cm = core::Evaluate(*m.model, test_set);
        tp += cm.succeeded_identified_success;
        predicted += cm.succeeded_identified_success + cm.failed_identified_success;
        correct += cm.succeeded_identified_success + cm.failed_identified_failure;
        judged += cm.total();
        ++n;
      }
      std::ostringstream cell;
      const size_t k = static_cast<size_t>(&c - columns.data());
      const MeanCounts shown_precision = MeanOf(tp, predicted, n);
      const MeanCounts shown_accuracy = MeanOf(correct, judged, n);
      if (shown_precision.n > 0) {
        series[2 * k].x.push_back(size);
        series[2 * k].y.push_back(100.0 * shown_precision.k / shown_precision.n);
      }
      if (shown_accuracy.n > 0) {
        series[2 * k + 1].x.push_back(size);
        series[2 * k + 1].y.push_back(100.0 * shown_accuracy.k / shown_accuracy.n);
      }
      cell << (shown_precision.n > 0 ? RateText(shown_precision.k, shown_precision.n) : "n/a")
           << " | "
           << (shown_accuracy.n > 0 ? RateText(shown_accuracy.k, shown_accuracy.n) : "n/a");
      std::cout << " " << cell.str() << " |";
    }
    std::cout << "\n" << std::flush;
  }
  if (!o.plot.empty()) WriteCurveChart(o, test.size(), series);
}

}  // namespace

void RegisterCurveCommand(CLI::App& app) {
  auto o = std::make_shared<CurveOptions>();
  CLI::App* c = app.add_subcommand(
      "learning-curve",
      "Precision and accuracy of the SVM, the 5 x 5 and a 10 x 10 random forest and 5 x 5 "
      "boosted trees against the number of training picks, on a held-out part of a store's "
      "labelled picks");
  c->add_option("store", o->store, "Store: a file (SQLite) or a postgresql:// URL")->required();
  c->add_option("--part-type", o->part, "The trials' part (for the finer histogram's target)")
      ->capture_default_str();
  c->add_option("--sizes", o->sizes, "Training-set sizes, comma-separated")
      ->delimiter(',')
      ->capture_default_str();
  c->add_option("--test-fraction", o->test_fraction, "Held-out fraction")
      ->capture_default_str()
      ->check(CLI::Range(0.05, 0.9));
  c->add_option("--repeats", o->repeats, "Draws per size")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  c->add_option("--seed", o->seed, "Seed")->capture_default_str();
  c->add_option("--plot", o->plot, "Also draw the curves into this PNG (no display needed)");
  c->add_flag("--beyond-paper", o->beyond_paper,
              "Also compare random forests on the feature sets beyond the paper's, recomputed "
              "from each trial's cloud: fitted-bins, per-finger, along-width, below-tips "
              "(docs/learning.md)");
  c->callback([o] { RunCurve(*o); });
}

}  // namespace binpick::app
