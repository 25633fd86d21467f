// The workbench's headless scripts: one line a call, the same actions as the window's.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <optional>
#include <sstream>
#include <thread>

#include "app/gui/internal.h"
#include "app/gui/view.h"
#include "app/workflows/parallel.h"

namespace binpick::app {

using internal::kLayerToggles;
using internal::Number;
using internal::SetStatus;
using internal::WholeNumber;

namespace {

using R = core::Result<core::Unit>;

// one script line being run: its action word, the rest of it, and where it acts
struct Line {
  Workbench& wb;
  ViewState& v;
  const std::string& line;
  std::string cmd;
  std::istringstream in;
  R bad(const std::string& why) const { return R::Error("script line '" + line + "': " + why); }
  R from_change(const core::Result<storage::LabelChange>& r) {
    SetStatus(v, r, cmd);
    return r ? R::Ok({}) : bad(r.error());
  }
};

// select, next, prev, label, undo, redo
std::optional<R> SelectionAction(Line& l) {
  if (l.cmd == "select") {
    int64_t id = 0;
    if (!(l.in >> id)) return l.bad("select needs a trial id");
    return l.wb.Select(id) ? R::Ok({}) : l.bad("no trial " + std::to_string(id));
  }
  if (l.cmd == "next") return l.wb.Next() ? R::Ok({}) : l.bad("no next trial");
  if (l.cmd == "prev") return l.wb.Previous() ? R::Ok({}) : l.bad("no previous trial");
  if (l.cmd == "label") {
    std::string name, reason, word;
    l.in >> name;
    while (l.in >> word) reason += (reason.empty() ? "" : " ") + word;
    const auto label = storage::ParseLabel(name);
    if (!label) return l.bad("label must be success, failure or unlabelled");
    return l.from_change(l.wb.Relabel(*label, reason));
  }
  if (l.cmd == "undo") return l.from_change(l.wb.Undo());
  if (l.cmd == "redo") return l.from_change(l.wb.Redo());
  return std::nullopt;
}

// filter key=value ...: the browser's filter
std::optional<R> FilterAction(Line& l) {
  if (l.cmd == "filter") {
    RowFilter f;
    std::string kv;
    while (l.in >> kv) {
      const auto eq = kv.find('=');
      if (eq == std::string::npos) return l.bad("filter takes key=value pairs");
      const std::string k = kv.substr(0, eq), val = kv.substr(eq + 1);
      if (k == "label") {
        f.label = storage::ParseLabel(val);
        if (!f.label) return l.bad("bad label " + val);
      } else if (k == "outcome") {
        f.outcome = storage::ParseOutcome(val);
        if (!f.outcome) return l.bad("bad outcome " + val);
      } else if (k == "predicted") {
        if (val != "success" && val != "failure")
          return l.bad("predicted must be success or failure");
        f.predicted_success = val == "success";
      } else if (k == "source") {
        f.source = storage::ParseSource(val);
        if (!f.source) return l.bad("bad source " + val);
      } else if (k == "part") {
        f.part_id = WholeNumber(val);
        if (!f.part_id) return l.bad("part must be a part id, got " + val);
      } else if (k == "model") {
        f.chosen_by = val == "none" ? std::optional<int64_t>(0) : WholeNumber(val);
        if (!f.chosen_by || (val != "none" && *f.chosen_by < 1))
          return l.bad("model must be a model id or none, got " + val);
      } else if (k == "from" || k == "to") {
        if (!IsDay(val)) return l.bad(k + " must be a day YYYY-MM-DD, got " + val);
        (k == "from" ? f.from_date : f.to_date) = val;
      } else if (k == "uncertainty" || k == "priority") {
        const std::optional<double> x = Number(val);
        if (!x) return l.bad(k + " must be a number, got " + val);
        (k == "uncertainty" ? f.min_uncertainty : f.min_priority) = *x;
      } else if (k == "result") {
        f.result = core::ParsePickResult(val);
        if (!f.result) return l.bad("bad result " + val);
      } else if (k == "cause") {
        f.cause = core::ParsePickCause(val);
        if (!f.cause) return l.bad("bad cause " + val);
      } else if (k == "bin") {
        f.bin = WholeNumber(val);
        if (!f.bin || *f.bin < 1) return l.bad("bin must be a bin id, got " + val);
      } else {
        return l.bad("unknown filter key " + k);
      }
    }
    if (!f.from_date.empty() && !f.to_date.empty() && f.from_date > f.to_date)
      return l.bad("from " + f.from_date + " is after to " + f.to_date);
    l.wb.SetFilter(f);
    // the browser's day fields show the script's filter
    std::snprintf(l.v.from_day.data(), l.v.from_day.size(), "%s", f.from_date.c_str());
    std::snprintf(l.v.to_day.data(), l.v.to_day.size(), "%s", f.to_date.c_str());
    return R::Ok({});
  }
  return std::nullopt;
}

// order, view, layer, panel
std::optional<R> ViewAction(Line& l) {
  if (l.cmd == "order") {
    std::string o;
    l.in >> o;
    if (o == "id")
      l.wb.SetOrder(RowOrder::kId);
    else if (o == "newest")
      l.wb.SetOrder(RowOrder::kIdDescending);
    else if (o == "review")
      l.wb.SetOrder(RowOrder::kReview);
    else if (o == "date")
      l.wb.SetOrder(RowOrder::kDate);
    else if (o == "uncertainty")
      l.wb.SetOrder(RowOrder::kUncertainty);
    else if (o == "bin")
      l.wb.SetOrder(RowOrder::kBin);
    else
      return l.bad("order must be id, newest, review, date, uncertainty or bin");
    return R::Ok({});
  }
  if (l.cmd == "view") {
    std::string name;
    l.in >> name;
    const auto p = render::ParseViewPreset(name);
    if (!p) return l.bad("view must be top, front or grasp");
    l.v.preset = *p;
    l.v.camera_fitted = false;
    return R::Ok({});
  }
  if (l.cmd == "layer" || l.cmd == "panel") {
    std::string name, state;
    l.in >> name >> state;
    if (state != "on" && state != "off") return l.bad("say on or off");
    const bool on = state == "on";
    if (l.cmd == "panel" && name == "help")
      l.v.show_help = on;
    else if (l.cmd == "panel" && name == "candidates")
      l.v.show_candidates = on;
    else if (l.cmd == "panel" && name == "history")
      l.v.show_history = on;
    else if (l.cmd == "panel" && name == "poses")
      l.v.open_poses = on;
    else if (l.cmd == "panel" && name == "retrain")
      l.v.retrain.open = on;
    else if (l.cmd == "panel" && name == "run")
      l.v.run.open = on;
    else if (l.cmd == "panel" && name == "failures")
      l.v.failures.open = on;
    else if (l.cmd == "layer" && std::any_of(std::begin(kLayerToggles), std::end(kLayerToggles),
                                             [&](const auto& t) { return name == t.first; })) {
      for (const auto& [toggle, member] : kLayerToggles)
        if (name == toggle) l.v.layers.*member = on;
    } else if (l.cmd == "layer" && name == "segments")
      l.v.layers.coloring = on ? render::CloudColoring::kSegment : render::CloudColoring::kClass;
    else
      return l.bad("unknown " + l.cmd + " " + name);
    return R::Ok({});
  }
  return std::nullopt;
}

// replay, frame, breakdown, confusion
std::optional<R> ReplayAction(Line& l) {
  if (l.cmd == "replay") {
    std::string what;
    l.in >> what;
    if (what == "off") {
      CloseReplayView(l.v.replay);
      l.v.camera_fitted = false;
      return R::Ok({});
    }
    if (!what.empty()) return l.bad("replay, or replay off");
    if (const auto r = StartReplayView(l.wb, l.v.replay); !r) return l.bad(r.error());
    if (!PollReplayView(l.v.replay, true)) return l.bad("the replay failed: " + l.v.replay.message);
    l.v.replay.playing = false;  // a script shows the frames it names
    return R::Ok({});
  }
  if (l.cmd == "frame") {
    std::string n;
    l.in >> n;
    const auto index = WholeNumber(n);
    if (!index) return l.bad("frame takes a frame number");
    return ShowReplayFrame(l.v.replay, static_cast<int>(*index)) ? R::Ok({})
                                                                 : l.bad("no replay is shown");
  }
  if (l.cmd == "breakdown") {
    std::string n;
    l.in >> n;
    const auto index = WholeNumber(n);
    if (!index || *index < 0) return l.bad("breakdown takes a cell number from 0");
    const auto r = ShowBreakdownCell(l.wb, l.v.failures, static_cast<size_t>(*index));
    return r ? R::Ok({}) : l.bad(r.error());
  }
  if (l.cmd == "confusion") {
    std::string outcome, predicted;
    l.in >> outcome >> predicted;
    const bool ok = (outcome == "success" || outcome == "failure") &&
                    (predicted == "success" || predicted == "failure");
    if (!ok) return l.bad("confusion success|failure success|failure (outcome, then prediction)");
    const auto r =
        ShowConfusionCell(l.wb, l.v.failures, outcome == "success", predicted == "success");
    return r ? R::Ok({}) : l.bad(r.error());
  }
  return std::nullopt;
}

// retrain, operating-point, keep, discard
std::optional<R> LearningAction(Line& l) {
  if (l.cmd == "retrain") {
    std::string kind;
    l.in >> kind;
    const auto k = core::ParseModelKind(kind);
    if (!k) return l.bad("retrain svm, rf or gbt");
    l.v.retrain.kind = *k;
    int folds = 0;
    if (l.in >> folds) l.v.retrain.folds = folds;
    const auto r = StartRetrain(l.wb, l.v.retrain);
    return r ? R::Ok({}) : l.bad(r.error());
  }
  if (l.cmd == "operating-point") {
    double target = 0;
    PollRetrain(l.v.retrain, true);
    if (!(l.in >> target)) return l.bad("operating-point PRECISION (in (0, 1])");
    const auto r = ChooseOperatingPoint(l.v.retrain, target);
    return r ? R::Ok({}) : l.bad(r.error());
  }
  if (l.cmd == "keep") {
    PollRetrain(l.v.retrain, true);
    const auto r = KeepRetrained(l.wb, l.v.retrain);
    if (!r) return l.bad(r.error());
    l.v.status = "stored model " + std::to_string(r.value());
    return R::Ok({});
  }
  if (l.cmd == "discard") {
    PollRetrain(l.v.retrain, true);
    if (!l.v.retrain.result) return l.bad("no trained model to discard");
    DiscardRetrained(l.v.retrain);
    return R::Ok({});
  }
  return std::nullopt;
}

// The options of `run` after TRIALS SEED, applied to the Run panel's job: a grpc:// URL, then
// key=value settings and flags named as the command line's options; an error names the word.
std::optional<std::string> RunOptions(std::istringstream& in, RunJob& job) {
  std::string word;
  std::string cell;
  while (in >> word) {
    const size_t eq = word.find('=');
    const std::string key = word.substr(0, eq),
                      value = eq == std::string::npos ? "" : word.substr(eq + 1);
    CellRunRequest& r = job.request;
    if (word.find("://") != std::string::npos) {
      cell = word;
    } else if (word == "fresh-pile") {
      r.fresh_pile = true;
    } else if (word == "stop-on-predicted-failure") {
      r.stop_on_predicted_failure = true;
    } else if (key == "model" && internal::WholeNumber(value) &&
               *internal::WholeNumber(value) > 0) {
      job.model = *internal::WholeNumber(value);
    } else if (key == "perception" && ParsePerception(value)) {
      r.perception = *ParsePerception(value);
    } else if (key == "outcome-sensor" && core::kOutcomeSensorNames.Parse(value)) {
      r.outcome_sensor = *core::kOutcomeSensorNames.Parse(value);
    } else if (key == "workers" && internal::WholeNumber(value) &&
               *internal::WholeNumber(value) >= 1 && *internal::WholeNumber(value) <= 64) {
      r.workers = static_cast<int>(*internal::WholeNumber(value));
    } else if (key == "choose-by" && (value == "index" || value == "score")) {
      r.rule = core::ParseChoiceRule(value);
    } else if ((key == "arm-force-limit" || key == "collision-stop") && internal::Number(value) &&
               *internal::Number(value) >= 0) {
      (key == "arm-force-limit" ? r.arm.force_limit : r.arm.collision_stop) =
          *internal::Number(value);
    } else {
      return "run: cannot read " + word;
    }
  }
  if (cell.size() >= job.cell_url.size()) return "cell URL too long: " + cell;
  job.cell_url.fill('\0');
  std::copy(cell.begin(), cell.end(), job.cell_url.begin());
  return std::nullopt;
}

// run, cancel, wait: the simulated cell, or the cell at a grpc:// URL
std::optional<R> RunAction(Line& l) {
  if (l.cmd == "run") {
    std::string what;
    int trials = 0;
    uint64_t seed = 1;
    if (!(l.in >> what >> trials >> seed) || (what != "collect" && what != "pick") || trials < 1)
      return l.bad("run collect|pick TRIALS SEED [CELL-URL] [key=value...]");
    if (l.v.run.running()) return l.bad("a run is going on");
    // each run line starts from the command line's defaults
    RunJob& job = l.v.run;
    job.request = CellRunRequest{};
    job.model.reset();
    if (const auto error = RunOptions(l.in, job)) return l.bad(*error);
    job.discriminator = what == "pick";
    job.request.trials = trials;
    job.request.seed = seed;
    const auto r = StartRun(l.wb, job);
    return r ? R::Ok({}) : l.bad(r.error());
  }
  if (l.cmd == "cancel") {
    if (!l.v.run.running()) return l.bad("no run is going on");
    l.v.run.progress->cancel = true;
    return R::Ok({});
  }
  if (l.cmd == "wait") {
    PollRetrain(l.v.retrain, true);
    // PollRun joins the finished run and reports its error, once
    while (l.v.run.progress && !l.v.run.progress->done)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (const auto error = PollRun(l.wb, l.v.run, true)) return l.bad("the run stopped: " + *error);
    return R::Ok({});
  }
  return std::nullopt;
}

// review [svm|rf|gbt] [N], review success|failure [REASON], review back, review off: the review
// session, its ranking waited for
std::optional<R> ReviewAction(Line& l) {
  if (l.cmd != "review") return std::nullopt;
  ReviewView& r = l.v.review;
  std::string word;
  l.in >> word;
  if (word == "success" || word == "failure") {
    PollReview(l.wb, r, true);
    std::string reason;
    std::getline(l.in >> std::ws, reason);
    const auto done = ReviewVerdict(l.wb, r, *storage::ParseLabel(word), reason);
    return done ? R::Ok({}) : l.bad(done.error());
  }
  if (word == "back") {
    const auto done = ReviewUndo(l.wb, r);
    return done ? R::Ok({}) : l.bad(done.error());
  }
  if (word == "off") {
    PollReview(l.wb, r, true);
    r.open = false;
    return R::Ok({});
  }
  if (!word.empty()) {
    const auto kind = core::ParseModelKind(word);
    if (!kind) return l.bad("review svm|rf|gbt [N], review success|failure|back|off");
    r.options.kind = *kind;
    int n = 0;
    if (l.in >> n) r.size = std::max(0, n);
  }
  r.open = true;
  const auto started = StartReview(l.wb, r);
  if (!started) return l.bad(started.error());
  PollReview(l.wb, r, true);
  return R::Ok({});
}

}  // namespace

core::Result<core::Unit> RunScriptLine(Workbench& wb, ViewState& v, const std::string& line) {
  Line l{wb, v, line, "", std::istringstream(line)};
  if (!(l.in >> l.cmd) || l.cmd[0] == '#') return R::Ok({});
  for (auto action : {SelectionAction, FilterAction, ViewAction, ReplayAction, LearningAction,
                      RunAction, ReviewAction}) {
    if (std::optional<R> r = action(l)) return *r;
  }
  return l.bad("unknown action " + l.cmd);
}

}  // namespace binpick::app
