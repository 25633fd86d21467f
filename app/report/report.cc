#include "app/report/report.h"

#include <imgui.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "app/report/replay_frames.h"
#include "app/report/trial_pictures.h"
#include "app/workflows/assets.h"
#include "app/workflows/bins.h"
#include "app/workflows/failure_analysis.h"
#include "app/workflows/learning.h"
#include "app/workflows/replay.h"
#include "app/workflows/stored_features.h"
#include "app/workflows/stores.h"
#include "app/workflows/suspects.h"
#include "app/workflows/text.h"
#include "core/file_io.h"
#include "core/linear_svm.h"
#include "core/version.h"
#include "render/charts.h"

namespace binpick::app {
namespace {

std::string Html(const std::string& s) {
  std::string o;
  for (const char c : s) {
    switch (c) {
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '&':
        o += "&amp;";
        break;
      case '"':
        o += "&quot;";
        break;
      default:
        o += c;
    }
  }
  return o;
}

std::string Fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

// The images of a report, written as they are drawn.
class ImageWriter {
 public:
  explicit ImageWriter(std::filesystem::path dir) : dir_(std::move(dir)) {
    std::filesystem::create_directories(dir_ / "img");
  }
  // Writes img/name.png and returns its path relative to the report.
  std::string Write(const std::string& name, const render::Image& image) {
    const std::string rel = "img/" + name + ".png";
    if (auto w = render::WritePng(dir_ / rel, image); !w) throw std::runtime_error(w.error());
    ++count_;
    return rel;
  }
  int count() const { return count_; }

 private:
  std::filesystem::path dir_;
  int count_ = 0;
};

template <typename Chart>
render::Image ChartImage(render::HeadlessUi& ui, const Chart& chart, int w, int h) {
  return ui.Frame(
      w, h,
      [&] {
        render::Draw(ImGui::GetBackgroundDrawList(),
                     render::Rect{0, 0, static_cast<float>(w), static_cast<float>(h)}, chart);
      },
      1);
}

struct Labelled {
  int64_t id = 0;
  int label = 0;  // +1 / −1
  core::SweptVolumeFeatures features;
};

enum class Category { kFalsePositive, kFalseNegative, kTruePositive, kTrueNegative, kOther };
const char* CategoryName(Category c) {
  switch (c) {
    case Category::kFalsePositive:
      return "false positive (failed, predicted success)";
    case Category::kFalseNegative:
      return "false negative (succeeded, predicted failure)";
    case Category::kTruePositive:
      return "true positive";
    case Category::kTrueNegative:
      return "true negative";
    case Category::kOther:
      return "unlabelled or without features";
  }
  return "";
}

const char* kStyle = R"(
body { font-family: DejaVu Sans, Helvetica, Arial, sans-serif; background: #1c1e22; color: #e6e8eb;
       margin: 24px; }
h1, h2, h3 { font-weight: 600; } h2 { border-bottom: 1px solid #444; padding-bottom: 4px; }
table { border-collapse: collapse; margin: 8px 0 16px 0; }
td, th { border: 1px solid #3a3d42; padding: 3px 10px; text-align: left; }
th { background: #2a2d32; }
.cards { display: flex; flex-wrap: wrap; gap: 16px; }
.card { background: #25272c; border: 1px solid #3a3d42; border-radius: 4px; padding: 10px; }
.card h3 { margin: 0 0 6px 0; font-size: 15px; }
.fp { border-left: 5px solid #e5534b; } .fn { border-left: 5px solid #d29922; }
.tp, .tn { border-left: 5px solid #3fb950; } .other { border-left: 5px solid #777; }
img { display: block; margin: 4px 0; }
.row { display: flex; gap: 8px; flex-wrap: wrap; align-items: flex-start; }
code { color: #9ecbff; }
.muted { color: #9aa0a6; }
)";

// "Why picks failed": failures by first cause (pose right or off), and every cell of the
// breakdown with its trials, each linked to its card when the gallery shows it
void FailureSection(std::ostringstream& h, const FailureBreakdown& b, render::HeadlessUi& ui,
                    ImageWriter& images, const std::set<int64_t>& in_gallery) {
  h << "<h2 id=\"failures\">Why picks failed</h2>\n";
  if (b.executed == 0) {
    h << "<p>No executed pick in the store.</p>\n";
    return;
  }
  h << "<p>" << b.executed << " executed pick(s), " << b.failures
    << " failure(s). Each failure's first cause is named by the rule of docs/failures.md from "
       "what the cell measured; <code>binpick failures STORE</code> prints the same, "
       "<code>binpick show STORE N</code> one trial's cause in words.</p>\n";
  if (b.failures > 0) {
    const render::BarChart chart = FailuresByCauseChart(b);
    const int height = 70 + 30 * static_cast<int>(chart.labels.size());
    h << "<img src=\"" << images.Write("failures_by_cause", ChartImage(ui, chart, 620, height))
      << "\" alt=\"failures by first cause\">\n";
  }
  h << "<table><tr><th>result</th><th>first cause</th><th>pose</th><th>predicted";
  if (b.model) h << " (model " << *b.model << ")";
  h << "</th><th>picks</th><th>trials</th></tr>\n";
  for (const BreakdownCell& c : b.cells) {
    h << "<tr><td>" << (c.result ? core::PickResultName(*c.result) : "unknown") << "</td><td>"
      << core::PickCauseName(c.cause) << "</td><td>" << PoseClassName(c.pose) << "</td><td>"
      << PredictionName(c.predicted_success) << "</td><td>" << c.trials.size() << "</td><td>";
    for (size_t k = 0; k < c.trials.size(); ++k) {
      const int64_t id = c.trials[k];
      if (k > 0) h << " ";
      if (in_gallery.count(id) > 0) {
        h << "<a href=\"#trial-" << id << "\">" << id << "</a>";
      } else {
        h << id;
      }
    }
    h << "</td></tr>\n";
  }
  h << "</table>\n";
}

// The failed pick replayed, its key moments side by side (the first touch, each phase's end),
// as an <img>; a note instead when it cannot be replayed (an older store, a changed cell)
std::string ReplayStrip(const storage::Store& store, render::HeadlessUi& ui, ImageWriter& images,
                        int64_t id, int frame_height, int* replayed) {
  auto setup = PrepareReplay(store, id);
  if (!setup) return "<p class=\"muted\">not replayed: " + Html(setup.error()) + "</p>";
  ReplaySetup s = std::move(setup).value();
  const RecordedReplay recorded = RecordReplay(s, 40);
  std::vector<render::Image> frames;
  const int frame_width = frame_height * 4 / 3;
  for (size_t k : KeyFrames(recorded))
    frames.push_back(DrawReplayFrame(ui, s, recorded, k, frame_width, frame_height));
  ++*replayed;
  const std::string note = recorded.comparison.reproduced() ? "" : " (NOT reproduced)";
  return "<div><img src=\"" +
         images.Write("trial_" + std::to_string(id) + "_replay", SideBySide(frames)) +
         "\" alt=\"trial " + std::to_string(id) +
         " replayed\"><span class=\"muted\">the pick replayed" + note +
         ": the first touch of a neighbour and the end of each phase</span></div>";
}

// What the store's summary counts, and the covered trials without their sensor data.
struct TrialTally {
  std::map<std::string, std::map<std::string, int>> counts;  // by label, outcome, source, …
  std::vector<Labelled> labelled;                            // with their features
  std::map<int64_t, storage::TrialRecord> light;             // without sensor data
  int relabelled = 0;
  std::string first_date, last_date;
};

TrialTally TallyTrials(const storage::Store& store,
                       const std::vector<storage::TrialSummary>& rows) {
  TrialTally tally;
  auto& [counts, labelled, light, relabelled, first_date, last_date] = tally;
  for (const auto& r : rows) {
    auto t = store.LoadTrial(r.id, false);
    if (!t) continue;
    ++counts["label"][std::string(storage::LabelName(t->label))];
    ++counts["outcome"][std::string(storage::OutcomeName(t->outcome))];
    ++counts["source"][std::string(storage::SourceName(t->source))];
    ++counts["status"][std::string(storage::TrialStatusName(t->status))];
    ++counts["mode"][t->mode ? std::string(storage::TrialModeName(*t->mode)) : "none"];
    if (t->outcome != storage::Outcome::kUnknown && storage::LabelOf(t->outcome) != t->label)
      ++relabelled;
    if (first_date.empty() || t->created_at < first_date) first_date = t->created_at;
    if (t->created_at > last_date) last_date = t->created_at;
    if (t->label != storage::Label::kUnlabelled && t->features)
      labelled.push_back({t->id, t->label == storage::Label::kSuccess ? 1 : -1, *t->features});
    light.emplace(r.id, std::move(*t));
  }
  return tally;
}

// The two views of a trial card.
struct CardViews {
  SnapshotOptions front;
  SnapshotOptions grasp;
};

// One model's section: provenance, operating point, confusion matrices, its predicted values,
// precision by threshold and, for an SVM, the (sum h, sum d) plane; its verdict on each labelled
// trial into `verdicts`.
// "Labels to review": the first of the store's suspect queue (RankSuspects, the paper's forest
// out of fold, as binpick suspects and the GUI's Review panel rank), each with its evidence
void ReviewSection(std::ostringstream& h, const storage::Store& store,
                   const std::set<int64_t>& in_gallery) {
  h << "<h2 id=\"review\">Labels to review</h2>\n";
  // as many folds as the smaller class allows, at most 5
  SuspectOptions options;
  storage::TrialFilter f;
  f.with_predictions = false;
  int pos = 0, neg = 0;
  for (const storage::TrialSummary& r : store.ListTrials(f)) {
    if (!r.has_features) continue;
    pos += r.label == storage::Label::kSuccess;
    neg += r.label == storage::Label::kFailure;
  }
  options.folds = std::clamp(std::min(pos, neg), 2, 5);
  SuspectQueue q;
  try {
    q = RankSuspects(store, options);
  } catch (const std::invalid_argument& e) {
    h << "<p>No review queue: " << Html(e.what()) << ".</p>\n";
    return;
  }
  const size_t shown = std::min<size_t>(15, q.suspects.size());
  h << "<p>The " << shown << " of " << q.suspects.size()
    << " labelled trials whose labels are likeliest wrong, by the suspect score of "
       "docs/learning.md#suspect-scores (the forest's out-of-fold probability of the label, the "
       "outcome sensor's margin, the width read against the width planned; "
    << options.folds
    << " folds, seed 1); "
       "<code>binpick suspects STORE</code> lists the whole queue, the GUI's Review panel steps "
       "through it.</p>\n<table><tr><th>rank</th><th>trial</th><th>label</th><th>p(success)</th>"
       "<th>opening read / planned [mm]</th><th>sensor margin [sd]</th><th>score</th>"
       "<th>result / first cause</th></tr>";
  char buf[64];
  for (size_t i = 0; i < shown; ++i) {
    const Suspect& s = q.suspects[i];
    h << "<tr><td>" << i + 1 << "</td><td>";
    if (in_gallery.contains(s.trial_id)) {
      h << "<a href=\"#trial-" << s.trial_id << "\">" << s.trial_id << "</a>";
    } else {
      h << s.trial_id;
    }
    std::snprintf(buf, sizeof buf, "%.3f", s.p_success);
    h << "</td><td>" << storage::LabelName(s.label) << "</td><td>" << buf << "</td><td>";
    const auto& open = s.sensed.readings.opening_after_lift;
    if (open) {
      std::snprintf(buf, sizeof buf, "%.1f / %.1f", *open * 1000,
                    s.planned_opening.value_or(0) * 1000);
      h << buf;
    } else {
      h << "-";
    }
    h << "</td><td>";
    if (s.sensed.margin) {
      std::snprintf(buf, sizeof buf, "%+.1f", *s.sensed.margin);
      h << buf;
    } else {
      h << "-";
    }
    std::snprintf(buf, sizeof buf, "%.3f", s.score);
    h << "</td><td>" << buf << "</td><td>"
      << (s.result ? core::PickResultName(*s.result) : std::string_view("unknown")) << " / "
      << core::PickCauseName(s.cause) << "</td></tr>";
  }
  h << "</table>\n";
}

// "Bins": the bins binpick clear picked until they ended, their figures with intervals and
// each bin's row; nothing for a store without bins
void BinSection(std::ostringstream& h, const storage::Store& store) {
  const std::vector<storage::BinRecord> bins = store.Bins();
  if (bins.empty()) return;
  const BinFigures f = FigureBins(bins);
  h << "<h2 id=\"bins\">Bins</h2>\n<p>Bins picked until each ended (<code>binpick clear</code>; "
       "end reasons and cell time in docs/robot-cell.md#emptying-a-bin). Parts cleared and the "
       "picks an hour have percentile-bootstrap intervals over the bins, the rates Wilson "
       "intervals.</p>\n<pre>"
    << Html(BinFiguresText(f)) << "</pre>\n";
  const size_t shown = std::min<size_t>(30, bins.size());
  h << "<p>The first " << shown << " of " << bins.size()
    << " bins (<code>binpick bins STORE</code> lists them all):</p>\n<pre>";
  h << Html(BinTableText(std::vector<storage::BinRecord>(bins.begin(), bins.begin() + shown)))
    << "</pre>\n";
}

void ModelSection(std::ostringstream& h, const storage::Store& store, const storage::ModelRecord& m,
                  const std::vector<Labelled>& labelled, render::HeadlessUi& ui,
                  ImageWriter& images, std::map<int64_t, core::Prediction>& verdicts) {
  const auto model = core::DeserializeModel(m.bytes);
  // a model on an extra feature set reads counts recomputed from each trial's cloud
  StoredFeatures extra(store, model->extra_features());
  core::ConfusionMatrix now_cm;
  render::ValueHistogramChart vh;
  vh.title = "model " + std::to_string(m.id) + ": predicted value by label";
  if (m.kind != core::ModelKind::kLinearSvm) {
    vh.x_label = "predicted success probability";
    vh.lo = 0, vh.hi = 1;
  } else {
    vh.x_label = "SVM decision value";
  }
  vh.threshold = model->threshold();
  for (const auto& l : labelled) {
    if (model->layout().bins_y * model->layout().bins_z !=
        static_cast<int>(l.features.histogram.size()))
      continue;
    std::optional<core::SweptVolumeFeatures> read = l.features;
    if (model->extra_features()) read = extra.Of(l.id);
    if (!read) continue;
    const core::Prediction p = model->Predict(*read);
    verdicts[l.id] = p;
    now_cm.Add(l.label, p.success ? 1 : -1);
    (l.label > 0 ? vh.success_values : vh.failure_values).push_back(p.score);
  }
  if (m.kind == core::ModelKind::kLinearSvm) {
    double lo = -1, hi = 1;
    for (const auto* v : {&vh.success_values, &vh.failure_values})
      for (double x : *v) lo = std::min(lo, x), hi = std::max(hi, x);
    const double span = std::max({std::abs(lo), std::abs(hi), std::abs(vh.threshold)});
    vh.lo = -span, vh.hi = span;
  }
  const auto cv = nlohmann::json::parse(m.cv_json.empty() ? "{}" : m.cv_json);
  h << "<h3>Model " << m.id << ": " << core::ModelKindName(m.kind) << "</h3>\n<table>"
    << "<tr><td>created</td><td>" << Html(m.created_at) << "</td></tr>"
    << "<tr><td>trained on</td><td>" << m.training_size << " trials</td></tr>"
    << "<tr><td>features</td><td>"
    << (model->extra_features()
            ? "the paper's and " + std::string(core::ExtraFeaturesName(*model->extra_features()))
            : std::string("the paper's"))
    << "</td></tr>"
    << "<tr><td>training-set digest</td><td><code>" << Html(m.training_digest)
    << "</code></td></tr><tr><td>parameters</td><td><code>" << Html(m.params_json)
    << "</code></td></tr><tr><td>model</td><td>" << Html(DescribeModel(*model)) << "</td></tr>";
  if (cv.contains("folds"))
    h << "<tr><td>cross-validation</td><td>" << cv["folds"].get<int>() << " folds, seed "
      << cv.value("seed", 0) << "</td></tr>";
  const std::vector<core::OperatingPoint> curve = StoredCurve(m.cv_json);
  const std::optional<core::OperatingPoint> op = PointAt(curve, model->threshold());
  h << "<tr><td>decision threshold</td><td>" << model->threshold();
  if (cv.contains("target_precision"))
    h << " (set for precision " << cv["target_precision"].get<double>() << ")";
  if (op) {
    h << "; cross-validated precision " << Html(RateText(op->true_positives, op->predicted_success))
      << ", lets through " << Html(RateText(op->predicted_success, op->total));
  }
  h << "</td></tr></table>\n<div class=\"row\">";
  if (const auto pooled = CrossValidatedConfusion(m.cv_json)) {
    render::ConfusionChart c{"model " + std::to_string(m.id) + ": cross-validated (at training)",
                             *pooled};
    h << "<img src=\""
      << images.Write("model_" + std::to_string(m.id) + "_cv", ChartImage(ui, c, 420, 260))
      << "\" alt=\"cross-validated confusion matrix\">";
  }
  render::ConfusionChart cnow{"model " + std::to_string(m.id) + ": on today's " +
                                  std::to_string(now_cm.total()) +
                                  " labels (training set included)",
                              now_cm};
  h << "<img src=\""
    << images.Write("model_" + std::to_string(m.id) + "_now", ChartImage(ui, cnow, 420, 260))
    << "\" alt=\"confusion matrix on the current labels\">";
  h << "<img src=\""
    << images.Write("model_" + std::to_string(m.id) + "_values", ChartImage(ui, vh, 420, 260))
    << "\" alt=\"histogram of predicted values\">";
  if (!curve.empty()) {
    h << "<img src=\""
      << images.Write("model_" + std::to_string(m.id) + "_pr",
                      ChartImage(ui,
                                 PrecisionRateChart("model " + std::to_string(m.id) +
                                                        ": cross-validated precision by threshold",
                                                    curve, op),
                                 420, 260))
      << "\" alt=\"cross-validated precision against the share of picks let through\">";
  }
  if (const auto* svm = dynamic_cast<const core::LinearSvm*>(model.get())) {
    const auto [a, c] = svm->RawHyperplane();
    render::FeaturePlaneChart plane;
    plane.title = "model " + std::to_string(m.id) + ": the (sum h, sum d) plane";
    for (const auto& l : labelled)
      plane.points.push_back({l.features.sum_h, l.features.sum_d, l.label});
    plane.line = std::array<double, 3>{a[0], a[1], c - model->threshold()};
    h << "<img src=\""
      << images.Write("model_" + std::to_string(m.id) + "_plane", ChartImage(ui, plane, 520, 400))
      << "\" alt=\"SVM feature plane\">";
  }
  h << "</div>\n";
}

// One trial's card in the gallery: the pile from the front, the grasp close up, the replayed
// pick of a failed simulated one, the histogram, and the trial's outcome, features and each
// model's verdict.
void TrialCard(std::ostringstream& h, storage::Store& store, TrialAssetCache& assets,
               render::HeadlessUi& ui, ImageWriter& images, const ReportOptions& o,
               const CardViews& views, Category category, int64_t id, const storage::TrialRecord& t,
               const std::map<int64_t, std::map<int64_t, core::Prediction>>& predicted,
               const core::FeatureConfig& fc, ReportResult& result) {
  const SnapshotOptions& front = views.front;
  const SnapshotOptions& grasp = views.grasp;
  const std::string tag = std::to_string(id);
  const char* css = category == Category::kFalsePositive   ? "fp"
                    : category == Category::kFalseNegative ? "fn"
                    : category == Category::kTruePositive  ? "tp"
                    : category == Category::kTrueNegative  ? "tn"
                                                           : "other";
  h << "<div class=\"card " << css << "\" id=\"trial-" << id << "\"><h3>trial " << id << ": "
    << CategoryName(category) << "</h3><div class=\"row\">";
  PreparedTrial prepared = PrepareTrial(store, assets, id, front.scene);
  h << "<img src=\"" << images.Write("trial_" + tag + "_front", DrawTrial(ui, prepared, front))
    << "\" width=\"" << o.snapshot_width << "\" alt=\"trial " << id << " from the front\">";
  if (t.executed_grasp) {
    // the close-up without the bin's walls, which would stand between camera and grasp: a
    // changed scene, so a new revision (the renderer keeps buffers per revision)
    std::erase_if(prepared.scene.scene.boxes,
                  [](const render::BoxItem& b) { return b.name == "bin"; });
    prepared.scene.scene.revision = render::NewSceneRevision();
    h << "<img src=\"" << images.Write("trial_" + tag + "_grasp", DrawTrial(ui, prepared, grasp))
      << "\" width=\"" << o.snapshot_width << "\" alt=\"trial " << id << " grasp\">";
  }
  if (o.replays && t.source == storage::TrialSource::kSimulated &&
      t.status == storage::TrialStatus::kExecuted && t.outcome == storage::Outcome::kFailure) {
    h << ReplayStrip(store, ui, images, id, o.snapshot_height * 2 / 3, &result.replays);
  }
  if (t.features && static_cast<int>(t.features->histogram.size()) == fc.histogram_size())
    h << "<img src=\""
      << images.Write("trial_" + tag + "_hist",
                      ChartImage(ui, render::HistogramChart(*t.features, fc, "histogram of (d, h)"),
                                 o.snapshot_height, o.snapshot_height))
      << "\" alt=\"trial " << id << " histogram\">";
  h << "</div><table><tr><td>outcome</td><td>" << storage::OutcomeName(t.outcome)
    << "</td><td>label</td><td>" << storage::LabelName(t.label) << "</td><td>status</td><td>"
    << storage::TrialStatusName(t.status) << "</td></tr>";
  if (t.status == storage::TrialStatus::kExecuted)
    h << "<tr><td>result</td><td>"
      << (t.pick.result ? core::PickResultName(*t.pick.result) : "unknown")
      << "</td><td>first cause</td><td colspan=\"3\">" << Html(t.pick.cause_text) << "</td></tr>";
  if (t.features)
    h << "<tr><td>n</td><td>" << t.features->n << "</td><td>sum h</td><td>"
      << Fixed(t.features->sum_h, 4) << " m</td><td>sum d</td><td>" << Fixed(t.features->sum_d, 4)
      << " m</td></tr>";
  for (const auto& [model_id, v] : predicted)
    if (const auto it = v.find(id); it != v.end())
      h << "<tr><td>model " << model_id << "</td><td>"
        << (it->second.success ? "success" : "failure") << "</td><td>score</td><td>"
        << Fixed(it->second.score, 3) << "</td><td></td><td></td></tr>";
  h << "</table></div>\n";
}

}  // namespace

// The mean histograms of the labelled successes and failures, side by side.
void MeanHistogramSection(std::ostringstream& h, const std::vector<Labelled>& labelled,
                          const core::FeatureConfig& fc, render::HeadlessUi& ui,
                          ImageWriter& images) {
  if (labelled.empty()) return;
  h << "<h3>Features of the labelled trials</h3>\n<div class=\"row\">";
  for (const int label : {1, -1}) {
    render::HeatMapChart c;
    c.bins_y = fc.bins_y;
    c.bins_z = fc.bins_z;
    c.bin_width_y = fc.bin_width_y;
    c.bin_width_z = fc.bin_width_z;
    c.values.assign(static_cast<size_t>(fc.histogram_size()), 0.0);
    c.decimals = 1;
    int n = 0;
    for (const auto& l : labelled) {
      if (l.label != label || static_cast<int>(l.features.histogram.size()) != fc.histogram_size())
        continue;
      ++n;
      for (size_t i = 0; i < c.values.size(); ++i) c.values[i] += l.features.histogram[i];
    }
    for (double& v : c.values) v = n > 0 ? v / n : 0;
    c.title = std::string("mean histogram of ") + (label > 0 ? "successes" : "failures") + " (" +
              std::to_string(n) + ")";
    h << "<img src=\""
      << images.Write(label > 0 ? "mean_hist_success" : "mean_hist_failure",
                      ChartImage(ui, c, 420, 380))
      << "\" alt=\"" << Html(c.title) << "\">";
  }
  h << "</div>\n";
}

namespace {

ReportResult WriteReportInto(storage::Store& store, const ReportOptions& o,
                             const std::function<void(int, int)>& progress) {
  if (o.gallery < 0)
    throw std::invalid_argument("gallery size must be >= 0, got " + std::to_string(o.gallery));
  std::error_code ec;
  std::filesystem::create_directories(o.out_dir, ec);
  if (ec) throw std::runtime_error("cannot create " + o.out_dir.string() + ": " + ec.message());
  auto ui = MakeHeadlessUi();
  TrialAssetCache assets(store);
  ImageWriter images(o.out_dir);
  ReportResult result;

  const auto rows = store.ListTrials(o.filter);
  result.trials = static_cast<int>(rows.size());
  const auto models = store.ListModels(true);
  std::optional<storage::ModelRecord> gallery_model;
  if (o.model_id) {
    for (const auto& m : models)
      if (m.id == *o.model_id) gallery_model = m;
    if (!gallery_model)
      throw std::invalid_argument("no model " + std::to_string(*o.model_id) + " in " +
                                  store.path().string());
  } else if (!models.empty()) {
    gallery_model = models.back();
  }

  // counts, and the labelled trials with their features
  TrialTally tally = TallyTrials(store, rows);
  auto& [counts, labelled, light, relabelled, first_date, last_date] = tally;

  std::ostringstream h;
  const auto now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>binpick report: "
    << Html(store.path().filename().string()) << "</title>\n<style>" << kStyle
    << "</style></head><body>\n<h1>binpick report: <code>" << Html(store.path().string())
    << "</code></h1>\n<p class=\"muted\">written " << stamp << " by " << core::VersionString()
    << "; " << result.trials << " trial(s) covered";
  if (!first_date.empty()) h << ", recorded " << Html(first_date) << " to " << Html(last_date);
  h << ".</p>\n";

  // --- summary ----------------------------------------------------------------------------
  h << "<h2>Store</h2>\n<div class=\"row\">";
  for (const auto& [what, by] : counts) {
    h << "<table><tr><th>" << Html(what) << "</th><th>trials</th></tr>";
    for (const auto& [k, n] : by) h << "<tr><td>" << Html(k) << "</td><td>" << n << "</td></tr>";
    h << "</table>";
  }
  h << "</div>\n<p>" << labelled.size() << " labelled trial(s) with features; " << relabelled
    << " labelled otherwise than their observed outcome.</p>\n";

  // store-level charts: the mean histograms by label
  const core::FeatureConfig fc = store.layout().Config();
  MeanHistogramSection(h, labelled, fc, *ui, images);

  // --- models -------------------------------------------------------------------------------
  h << "<h2>Models</h2>\n";
  if (models.empty()) h << "<p>No model in the store (<code>binpick train</code> makes one).</p>\n";
  std::map<int64_t, std::map<int64_t, core::Prediction>> predicted;  // model → trial → verdict
  for (const auto& m : models) ModelSection(h, store, m, labelled, *ui, images, predicted[m.id]);

  // --- gallery ------------------------------------------------------------------------------
  std::vector<std::pair<Category, int64_t>> order;
  const auto* verdicts = gallery_model ? &predicted[gallery_model->id] : nullptr;
  for (const auto& r : rows) {
    const auto& t = light.at(r.id);
    Category c = Category::kOther;
    if (verdicts && t.label != storage::Label::kUnlabelled) {
      if (const auto it = verdicts->find(r.id); it != verdicts->end()) {
        const bool ok = t.label == storage::Label::kSuccess;
        c = ok ? (it->second.success ? Category::kTruePositive : Category::kFalseNegative)
               : (it->second.success ? Category::kFalsePositive : Category::kTrueNegative);
      }
    }
    order.emplace_back(c, r.id);
  }
  // false positives, false negatives, the other failed picks, then the rest
  auto rank = [&](const std::pair<Category, int64_t>& e) {
    if (e.first == Category::kFalsePositive || e.first == Category::kFalseNegative)
      return static_cast<int>(e.first);
    const storage::TrialRecord& t = light.at(e.second);
    const bool failed =
        t.status == storage::TrialStatus::kExecuted && t.outcome == storage::Outcome::kFailure;
    return failed ? 2 : 3 + static_cast<int>(e.first);
  };
  std::stable_sort(order.begin(), order.end(),
                   [&](const auto& a, const auto& b) { return rank(a) < rank(b); });
  if (static_cast<int>(order.size()) > o.gallery) order.resize(static_cast<size_t>(o.gallery));
  result.gallery = static_cast<int>(order.size());
  std::set<int64_t> in_gallery;
  for (const auto& e : order) in_gallery.insert(e.second);
  std::vector<int64_t> covered;  // the report's trials, in id order as listed
  for (const auto& r : rows) covered.push_back(r.id);
  FailureSection(
      h,
      BreakDownPicks(store, gallery_model ? std::optional(gallery_model->id) : std::nullopt,
                     &covered),
      *ui, images, in_gallery);
  ReviewSection(h, store, in_gallery);
  BinSection(h, store);
  h << "<h2>Gallery</h2>\n<p>" << order.size() << " of " << rows.size() << " trial(s)";
  if (gallery_model)
    h << ", ordered by model " << gallery_model->id << " ("
      << core::ModelKindName(gallery_model->kind)
      << "): false positives, then false negatives, then the other failed picks, then the rest";
  h << ". Left: the pile from the front; middle: the grasp close up (orange: points in the swept "
       "volume; green: the target's own points, removed); right: the 5 &times; 5 histogram.</p>\n"
       "<div class=\"cards\">\n";
  SnapshotOptions front;
  front.width = o.snapshot_width;
  front.height = o.snapshot_height;
  front.overlay = false;
  SnapshotOptions grasp = front;
  grasp.view = render::ViewPreset::kGrasp;
  const CardViews views{front, grasp};
  int done = 0;
  for (const auto& [category, id] : order) {
    TrialCard(h, store, assets, *ui, images, o, views, category, id, light.at(id), predicted, fc,
              result);
    ++done;
    if (progress) progress(done, result.gallery);
  }
  h << "</div>\n</body></html>\n";
  result.images = images.count();
  result.index = o.out_dir / "index.html";
  if (auto w = core::WriteTextFileAtomic(result.index, h.str()); !w)
    throw std::runtime_error(w.error());
  return result;
}

}  // namespace

ReportResult WriteReport(storage::Store& store, const ReportOptions& o,
                         const std::function<void(int, int)>& progress) {
  // a report that fails leaves no folder behind that it made (an interrupted one its pictures)
  std::error_code ec;
  const bool had_dir = std::filesystem::exists(o.out_dir, ec);
  const bool had_img = std::filesystem::exists(o.out_dir / "img", ec);
  try {
    return WriteReportInto(store, o, progress);
  } catch (...) {
    if (!had_dir) {
      std::filesystem::remove_all(o.out_dir, ec);
    } else if (!had_img) {
      std::filesystem::remove_all(o.out_dir / "img", ec);
    }
    throw;
  }
}

}  // namespace binpick::app
