// The workbench's headless scripts: one line a call, the same actions as the window's.
#include <algorithm>
#include <cstdio>
#include <sstream>

#include "app/gui_internal.h"
#include "app/gui_view.h"

namespace binpick::app {

using internal::kLayerToggles;
using internal::Number;
using internal::SetStatus;
using internal::WholeNumber;

core::Result<core::Unit> RunScriptLine(Workbench& wb, ViewState& v, const std::string& line) {
  using R = core::Result<core::Unit>;
  std::istringstream in(line);
  std::string cmd;
  if (!(in >> cmd) || cmd[0] == '#') return R::Ok({});
  auto bad = [&](const std::string& why) { return R::Error("script line '" + line + "': " + why); };
  auto from_change = [&](const core::Result<storage::LabelChange>& r) {
    SetStatus(v, r, cmd);
    return r ? R::Ok({}) : bad(r.error());
  };
  if (cmd == "select") {
    int64_t id = 0;
    if (!(in >> id)) return bad("select needs a trial id");
    return wb.Select(id) ? R::Ok({}) : bad("no trial " + std::to_string(id));
  }
  if (cmd == "next") return wb.Next() ? R::Ok({}) : bad("no next trial");
  if (cmd == "prev") return wb.Previous() ? R::Ok({}) : bad("no previous trial");
  if (cmd == "label") {
    std::string name, reason, word;
    in >> name;
    while (in >> word) reason += (reason.empty() ? "" : " ") + word;
    const auto l = storage::ParseLabel(name);
    if (!l) return bad("label must be success, failure or unlabelled");
    return from_change(wb.Relabel(*l, reason));
  }
  if (cmd == "undo") return from_change(wb.Undo());
  if (cmd == "redo") return from_change(wb.Redo());
  if (cmd == "filter") {
    RowFilter f;
    std::string kv;
    while (in >> kv) {
      const auto eq = kv.find('=');
      if (eq == std::string::npos) return bad("filter takes key=value pairs");
      const std::string k = kv.substr(0, eq), val = kv.substr(eq + 1);
      if (k == "label") {
        f.label = storage::ParseLabel(val);
        if (!f.label) return bad("bad label " + val);
      } else if (k == "outcome") {
        f.outcome = storage::ParseOutcome(val);
        if (!f.outcome) return bad("bad outcome " + val);
      } else if (k == "predicted") {
        if (val != "success" && val != "failure") return bad("predicted must be success or failure");
        f.predicted_success = val == "success";
      } else if (k == "source") {
        f.source = storage::ParseSource(val);
        if (!f.source) return bad("bad source " + val);
      } else if (k == "part") {
        f.part_id = WholeNumber(val);
        if (!f.part_id) return bad("part must be a part id, got " + val);
      } else if (k == "model") {
        f.chosen_by = val == "none" ? std::optional<int64_t>(0) : WholeNumber(val);
        if (!f.chosen_by || (val != "none" && *f.chosen_by < 1))
          return bad("model must be a model id or none, got " + val);
      } else if (k == "from" || k == "to") {
        if (!IsDay(val)) return bad(k + " must be a day YYYY-MM-DD, got " + val);
        (k == "from" ? f.from_date : f.to_date) = val;
      } else if (k == "uncertainty" || k == "priority") {
        const std::optional<double> x = Number(val);
        if (!x) return bad(k + " must be a number, got " + val);
        (k == "uncertainty" ? f.min_uncertainty : f.min_priority) = *x;
      } else if (k == "result") {
        f.result = core::ParsePickResult(val);
        if (!f.result) return bad("bad result " + val);
      } else if (k == "cause") {
        f.cause = core::ParsePickCause(val);
        if (!f.cause) return bad("bad cause " + val);
      } else {
        return bad("unknown filter key " + k);
      }
    }
    if (!f.from_date.empty() && !f.to_date.empty() && f.from_date > f.to_date)
      return bad("from " + f.from_date + " is after to " + f.to_date);
    wb.SetFilter(f);
    // the browser's day fields show the script's filter
    std::snprintf(v.from_day.data(), v.from_day.size(), "%s", f.from_date.c_str());
    std::snprintf(v.to_day.data(), v.to_day.size(), "%s", f.to_date.c_str());
    return R::Ok({});
  }
  if (cmd == "order") {
    std::string o;
    in >> o;
    if (o == "id") wb.SetOrder(RowOrder::kId);
    else if (o == "newest") wb.SetOrder(RowOrder::kIdDescending);
    else if (o == "review") wb.SetOrder(RowOrder::kReview);
    else if (o == "date") wb.SetOrder(RowOrder::kDate);
    else if (o == "uncertainty") wb.SetOrder(RowOrder::kUncertainty);
    else return bad("order must be id, newest, review, date or uncertainty");
    return R::Ok({});
  }
  if (cmd == "view") {
    std::string name;
    in >> name;
    const auto p = render::ParseViewPreset(name);
    if (!p) return bad("view must be top, front or grasp");
    v.preset = *p;
    v.camera_fitted = false;
    return R::Ok({});
  }
  if (cmd == "layer" || cmd == "panel") {
    std::string name, state;
    in >> name >> state;
    if (state != "on" && state != "off") return bad("say on or off");
    const bool on = state == "on";
    if (cmd == "panel" && name == "help") v.show_help = on;
    else if (cmd == "panel" && name == "candidates") v.show_candidates = on;
    else if (cmd == "panel" && name == "history") v.show_history = on;
    else if (cmd == "panel" && name == "retrain") v.retrain.open = on;
    else if (cmd == "panel" && name == "run") v.run.open = on;
    else if (cmd == "panel" && name == "failures") v.failures.open = on;
    else if (cmd == "layer" && std::any_of(std::begin(kLayerToggles), std::end(kLayerToggles),
                                           [&](const auto& t) { return name == t.first; })) {
      for (const auto& [toggle, member] : kLayerToggles)
        if (name == toggle) v.layers.*member = on;
    } else if (cmd == "layer" && name == "segments")
      v.layers.coloring = on ? render::CloudColoring::kSegment : render::CloudColoring::kClass;
    else return bad("unknown " + cmd + " " + name);
    return R::Ok({});
  }
  if (cmd == "replay") {
    std::string what;
    in >> what;
    if (what == "off") {
      CloseReplayView(v.replay);
      v.camera_fitted = false;
      return R::Ok({});
    }
    if (!what.empty()) return bad("replay, or replay off");
    if (const auto r = StartReplayView(wb, v.replay); !r) return bad(r.error());
    if (!PollReplayView(v.replay, true)) return bad("the replay failed: " + v.replay.message);
    v.replay.playing = false;  // a script shows the frames it names
    return R::Ok({});
  }
  if (cmd == "frame") {
    std::string n;
    in >> n;
    const auto index = WholeNumber(n);
    if (!index) return bad("frame takes a frame number");
    return ShowReplayFrame(v.replay, static_cast<int>(*index)) ? R::Ok({}) : bad("no replay is shown");
  }
  if (cmd == "breakdown") {
    std::string n;
    in >> n;
    const auto index = WholeNumber(n);
    if (!index || *index < 0) return bad("breakdown takes a cell number from 0");
    const auto r = ShowBreakdownCell(wb, v.failures, static_cast<size_t>(*index));
    return r ? R::Ok({}) : bad(r.error());
  }
  if (cmd == "confusion") {
    std::string outcome, predicted;
    in >> outcome >> predicted;
    const bool ok = (outcome == "success" || outcome == "failure") &&
                    (predicted == "success" || predicted == "failure");
    if (!ok) return bad("confusion success|failure success|failure (outcome, then prediction)");
    const auto r = ShowConfusionCell(wb, v.failures, outcome == "success", predicted == "success");
    return r ? R::Ok({}) : bad(r.error());
  }
  if (cmd == "retrain") {
    std::string kind;
    in >> kind;
    const auto k = core::ParseModelKind(kind);
    if (!k) return bad("retrain svm, rf or gbt");
    v.retrain.kind = *k;
    int folds = 0;
    if (in >> folds) v.retrain.folds = folds;
    const auto r = StartRetrain(wb, v.retrain);
    return r ? R::Ok({}) : bad(r.error());
  }
  if (cmd == "operating-point") {
    double target = 0;
    PollRetrain(v.retrain, true);
    if (!(in >> target)) return bad("operating-point PRECISION (in (0, 1])");
    const auto r = ChooseOperatingPoint(v.retrain, target);
    return r ? R::Ok({}) : bad(r.error());
  }
  if (cmd == "keep") {
    PollRetrain(v.retrain, true);
    const auto r = KeepRetrained(wb, v.retrain);
    if (!r) return bad(r.error());
    v.status = "stored model " + std::to_string(r.value());
    return R::Ok({});
  }
  if (cmd == "discard") {
    PollRetrain(v.retrain, true);
    if (!v.retrain.result) return bad("no trained model to discard");
    DiscardRetrained(v.retrain);
    return R::Ok({});
  }
  if (cmd == "run") {
    std::string what;
    int trials = 0;
    uint64_t seed = 1;
    if (!(in >> what >> trials >> seed) || (what != "collect" && what != "pick") || trials < 1)
      return bad("run collect|pick TRIALS SEED");
    v.run.discriminator = what == "pick";
    v.run.request.trials = trials;
    v.run.request.seed = seed;
    const auto r = StartRun(wb, v.run);
    return r ? R::Ok({}) : bad(r.error());
  }
  if (cmd == "cancel") {
    if (!v.run.running()) return bad("no run is going on");
    v.run.progress->cancel = true;
    return R::Ok({});
  }
  if (cmd == "wait") {
    PollRetrain(v.retrain, true);
    if (v.run.thread.joinable()) v.run.thread.join();
    if (const auto error = PollRun(wb, v.run, true)) return bad("the run stopped: " + *error);
    return R::Ok({});
  }
  return bad("unknown action " + cmd);
}

}  // namespace binpick::app
