// snapshot and report: pictures of a store with no display.
#include <cstdio>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>

#include "app/cli/commands.h"
#include "app/cli/terminal.h"
#include "app/report/report.h"
#include "app/report/trial_pictures.h"
#include "app/workflows/stores.h"

namespace binpick::app {
namespace {

struct SnapshotArgs {
  std::string store;
  int64_t trial = 0;
  std::string out;
  std::string view = "front";
  std::string size = "1024x768";
  std::string color_by = "class";
  bool candidates = false;
  bool plain = false;
  bool no_gripper = false;
  bool no_bin = false;
  bool no_poses = false;
};

void RunSnapshot(const SnapshotArgs& a) {
  SnapshotOptions o;
  const auto view = render::ParseViewPreset(a.view);
  if (!view) throw std::invalid_argument("--view must be top, front or grasp, got " + a.view);
  o.view = *view;
  std::tie(o.width, o.height) = ParseSize(a.size, 16, 16);
  if (a.color_by == "class")
    o.scene.coloring = render::CloudColoring::kClass;
  else if (a.color_by == "segment")
    o.scene.coloring = render::CloudColoring::kSegment;
  else
    throw std::invalid_argument("--color-by must be class or segment, got " + a.color_by);
  o.scene.candidates = a.candidates;
  o.scene.gripper = !a.no_gripper;
  o.scene.bin = !a.no_bin;
  o.scene.estimated_poses = o.scene.true_poses = !a.no_poses;
  o.overlay = !a.plain;
  if (a.out.size() < 4 || a.out.substr(a.out.size() - 4) != ".png")
    throw std::invalid_argument("--out must name a .png file, got " + a.out);
  auto store = OpenStore(a.store);
  auto ui = MakeHeadlessUi();
  TrialAssetCache assets(*store);
  const render::Image image = TrialSnapshot(*ui, *store, assets, a.trial, o);
  if (auto w = render::WritePng(a.out, image); !w) throw std::runtime_error(w.error());
  std::cout << "wrote " << a.out << " (" << image.width << "x" << image.height << ", trial "
            << a.trial << ", " << a.view << " view)\n";
}

struct ReportArgs {
  std::string store;
  std::string out;
  int64_t model = 0;
  std::string label, outcome, predicted, source;
  int gallery = 60;
  std::string size = "480x360";
  bool no_replays = false;
};

void RunReport(const ReportArgs& a) {
  auto store = OpenStore(a.store);
  ReportOptions o;
  o.out_dir = a.out;
  if (a.model > 0) o.model_id = a.model;
  o.filter = MakeFilter(a.label, a.outcome, a.predicted, a.source, a.model);
  o.gallery = a.gallery;
  o.replays = !a.no_replays;
  std::tie(o.snapshot_width, o.snapshot_height) = ParseSize(a.size, 16, 16);
  Progress progress("report gallery", a.gallery);
  const ReportResult r = WriteReport(*store, o, [&](int done, int total) {
    if (done == 1) progress = Progress("report gallery", total);
    progress.Step(done);
  });
  std::cout << "wrote " << r.index.string() << ": " << r.trials << " trial(s), " << r.gallery
            << " in the gallery (" << r.replays << " failed pick(s) replayed), " << r.images
            << " image(s)\n";
}

}  // namespace

void RegisterRenderCommands(CLI::App& app) {
  auto s = std::make_shared<SnapshotArgs>();
  CLI::App* snap = app.add_subcommand(
      "snapshot",
      "Render one trial (cloud, swept volumes, gripper, poses) to a PNG, no display needed");
  snap->add_option("store", s->store, "Store: a file (SQLite) or a postgresql:// URL")->required();
  snap->add_option("trial", s->trial, "Trial id")->required();
  snap->add_option("--out", s->out, "PNG file to write")->required();
  snap->add_option("--view", s->view, "top, front or grasp")->capture_default_str();
  snap->add_option("--size", s->size, "WxH in pixels")->capture_default_str();
  snap->add_option("--color-by", s->color_by, "class (swept volume / target / other) or segment")
      ->capture_default_str();
  snap->add_flag("--candidates", s->candidates, "Draw every candidate, coloured by its fate");
  snap->add_flag("--plain", s->plain, "No caption or legend");
  snap->add_flag("--no-gripper", s->no_gripper, "Hide the gripper");
  snap->add_flag("--no-bin", s->no_bin, "Hide the bin");
  snap->add_flag("--no-poses", s->no_poses, "Hide the estimated and true part poses");
  snap->callback([s] { RunSnapshot(*s); });

  auto r = std::make_shared<ReportArgs>();
  CLI::App* rep = app.add_subcommand(
      "report",
      "Write DIR/index.html with its PNGs: store summary, models, confusion matrices, "
      "feature charts and a gallery of trials (errors first); no display needed");
  rep->add_option("store", r->store, "Store: a file (SQLite) or a postgresql:// URL")->required();
  rep->add_option("--out", r->out, "Folder to write (created)")->required();
  rep->add_option("--model", r->model, "Model whose errors lead the gallery (default: newest)");
  rep->add_option("--label", r->label, "Only trials labelled success, failure or unlabelled");
  rep->add_option("--outcome", r->outcome, "Only trials with outcome success, failure or unknown");
  rep->add_option("--predicted", r->predicted,
                  "Only trials predicted success or failure by --model");
  rep->add_option("--source", r->source, "Only simulated, real, imported or synthetic trials");
  rep->add_option("--gallery", r->gallery, "Trials in the gallery")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  rep->add_option("--size", r->size, "Gallery snapshot size WxH")->capture_default_str();
  rep->add_flag("--no-replays", r->no_replays,
                "Do not replay the gallery's failed simulated picks into strips of frames");
  rep->callback([r] { RunReport(*r); });
}

}  // namespace binpick::app
