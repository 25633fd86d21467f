// binpick export: trials as MCAP (Foxglove, rerun, ROS 2 tools), a trial's cloud as PCD, the
// labelled trials' features as CSV.
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include "app/cli/commands.h"
#include "app/cli/terminal.h"
#include "app/report/bop_export.h"
#include "app/report/mcap_export.h"
#include "app/workflows/stored_features.h"
#include "app/workflows/stores.h"
#include "core/file_io.h"
#include "core/numbers.h"
#include "storage/cloud_io.h"
#include "storage/formats.h"

namespace binpick::app {

using storage::Label;
using storage::Store;

namespace {

// --- export --------------------------------------------------------------------------------

struct ExportOptions {
  std::string store;
  int64_t trial = 0;
  std::string cloud;
  std::string features;
  int64_t model = 0;
  std::string mcap;
  std::string trials;  // "1-5,9"
  std::string label, outcome, source;
  std::string compression = "zstd";
  bool replay = false;
  std::string bop;
  int workers = DefaultWorkers();
};

// "3", "1-5,9,12-14" as trial ids in the order given. @throws std::invalid_argument naming
// the part that is not one.
std::vector<int64_t> ParseTrialList(const std::string& text) {
  std::vector<int64_t> ids;
  std::stringstream in(text);
  std::string part;
  auto number = [&](const std::string& s) {
    const auto v = core::ParseWholeNumber(s);
    if (!v || *v <= 0)
      throw std::invalid_argument("--trials: '" + s + "' is not a trial id (in '" + text + "')");
    return *v;
  };
  while (std::getline(in, part, ',')) {
    const auto dash = part.find('-');
    if (dash == std::string::npos) {
      ids.push_back(number(part));
      continue;
    }
    const int64_t lo = number(part.substr(0, dash)), hi = number(part.substr(dash + 1));
    if (hi < lo) throw std::invalid_argument("--trials: range '" + part + "' runs backwards");
    if (hi - lo > 10000000)
      throw std::invalid_argument("--trials: range '" + part + "' is too long");
    for (int64_t i = lo; i <= hi; ++i) ids.push_back(i);
  }
  if (ids.empty()) throw std::invalid_argument("--trials: no trial ids in '" + text + "'");
  return ids;
}

// The trials --trials names, or those the filters match. @throws when none.
std::vector<int64_t> SelectTrials(Store& store, const ExportOptions& o) {
  std::vector<int64_t> ids;
  if (!o.trials.empty()) {
    ids = ParseTrialList(o.trials);
  } else {
    storage::TrialFilter filter = MakeFilter(o.label, o.outcome, "", o.source, 0);
    filter.with_predictions = false;
    for (const auto& row : store.ListTrials(filter)) ids.push_back(row.id);
    if (ids.empty()) throw std::runtime_error("no trials in " + store.path().string() + " match");
  }
  return ids;
}

void RunBopExport(Store& store, const ExportOptions& o) {
  const std::vector<int64_t> ids = SelectTrials(store, o);
  InterruptToken interrupt;
  const BopExportReport r =
      ExportBop(store, ids, o.bop, o.workers, TerminalControl(interrupt, "export --bop"));
  std::cout << "wrote " << r.images << " frame(s) with " << r.objects
            << " ground-truth pose(s) and " << r.estimates << " estimate(s) of " << r.parts.size()
            << " part(s) to " << o.bop << " (BOP layout; estimates in binpick_binpick-test.csv)\n";
  for (const auto& why : r.skipped) std::cout << "  skipped: " << why << "\n";
}

void RunMcapExport(Store& store, const ExportOptions& o) {
  McapExportOptions options;
  if (o.compression == "none") {
    options.compression = storage::McapCompression::kNone;
  } else if (o.compression != "zstd") {
    throw std::invalid_argument("--compression must be zstd or none, got " + o.compression);
  }
  options.replay = o.replay;
  const std::vector<int64_t> ids = SelectTrials(store, o);
  InterruptToken interrupt;
  const McapExportReport r =
      ExportMcap(store, ids, o.mcap, options, TerminalControl(interrupt, "export"));
  std::cout << "wrote " << r.trials << " trial(s) to " << o.mcap << ": " << r.messages
            << " messages in " << r.chunks << " chunk(s), " << std::fixed << std::setprecision(1)
            << static_cast<double>(r.bytes) / 1e6 << " MB";
  if (o.replay) std::cout << "; " << r.replayed << " pick(s) replayed";
  std::cout << "\n";
  for (const auto& why : r.not_replayed) std::cout << "  not replayed: " << why << "\n";
}

void RunExport(const ExportOptions& o) {
  auto store = OpenStore(o.store);
  if (!o.mcap.empty()) RunMcapExport(*store, o);
  if (!o.bop.empty()) RunBopExport(*store, o);
  if (!o.cloud.empty()) {
    if (o.trial <= 0) throw CLI::ValidationError("--cloud", "needs --trial N");
    auto cloud = store->LoadCloud(o.trial);
    if (!cloud) throw std::runtime_error(cloud.error());
    if (auto w = storage::WriteCloudPcd(o.cloud, cloud.value()); !w)
      throw std::runtime_error(w.error());
    std::cout << "wrote trial " << o.trial << "'s cloud (" << cloud.value().size() << " points) to "
              << o.cloud << "\n";
  }
  if (!o.features.empty()) {
    std::unique_ptr<core::Discriminator> model;
    if (o.model > 0) model = LoadStoredModel(*store, o.model);
    // the CSV holds the paper's features; the model's verdict is on the features it reads
    StoredFeatures model_features(*store, model ? model->extra_features() : std::nullopt);
    storage::FeatureTable table;
    table.layout = store->layout();
    for (const auto& row : store->ListTrials({})) {
      if (row.label == Label::kUnlabelled || !row.has_features) continue;
      const auto trial = store->LoadTrial(row.id, false);
      std::optional<core::SweptVolumeFeatures> read;
      if (model) {
        read = model_features.Of(*trial);
        if (!read) continue;  // nothing to recompute the model's extra features for
      }
      table.rows.push_back(*trial->features);
      table.labels.push_back(row.label == Label::kSuccess ? 1 : -1);
      table.trial_ids.push_back(row.id);
      if (model) table.predictions.emplace_back(model->Predict(*read));
    }
    if (auto w = core::WriteTextFileAtomic(o.features, storage::FeatureTableToCsv(table)); !w) {
      throw std::runtime_error(w.error());
    }
    std::cout << "wrote " << table.rows.size() << " labelled trials' features to " << o.features
              << "\n";
  }
  if (o.cloud.empty() && o.features.empty() && o.mcap.empty() && o.bop.empty())
    throw CLI::ValidationError("export", "needs --mcap, --bop, --cloud or --features");
}

}  // namespace

void RegisterExportCommand(CLI::App& app) {
  auto ex = std::make_shared<ExportOptions>();
  CLI::App* exp = app.add_subcommand(
      "export",
      "Export trials for Foxglove, rerun and ROS 2 tools (MCAP), simulated frames as a BOP "
      "dataset, a trial's cloud (PCD) or the labelled trials' features (CSV)");
  exp->add_option("store", ex->store, "Store: a file (SQLite) or a postgresql:// URL")->required();
  exp->add_option("--trial", ex->trial, "Trial id (with --cloud)");
  exp->add_option("--cloud", ex->cloud, "PCD file to write the trial's cloud to");
  exp->add_option("--features", ex->features,
                  "CSV file to write every labelled trial's features to");
  exp->add_option("--model", ex->model, "With --features: add this model's predictions");
  exp->add_option(
      "--mcap", ex->mcap,
      "MCAP file to write the trials to (all, or --trials / --label / --outcome / --source)");
  exp->add_option("--trials", ex->trials, "With --mcap or --bop: these trial ids, e.g. 1-5,9");
  exp->add_option("--label", ex->label,
                  "With --mcap or --bop: trials labelled success, failure or unlabelled");
  exp->add_option("--outcome", ex->outcome,
                  "With --mcap or --bop: trials of outcome success, failure or unknown");
  exp->add_option("--source", ex->source,
                  "With --mcap or --bop: simulated, real, imported or synthetic trials");
  exp->add_option("--compression", ex->compression, "With --mcap: zstd or none")
      ->capture_default_str();
  exp->add_option("--bop", ex->bop,
                  "Folder to write the simulated frames to as a BOP dataset, with binpick's "
                  "estimates as a BOP results CSV (a new or empty folder)");
  AddWorkersOption(exp, ex->workers, "With --bop: piles rebuilt at once");
  exp->add_flag(
      "--replay", ex->replay,
      "With --mcap: replay each simulated pick and animate it on /replay (about 1 s a pick)");
  exp->callback([ex] { RunExport(*ex); });
}

}  // namespace binpick::app
