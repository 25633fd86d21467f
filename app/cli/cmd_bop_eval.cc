// binpick bop-eval: the BOP challenge's MSSD and MSPD average recall of a results file against a
// BOP dataset folder (binpick export --bop).
#include <iomanip>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "app/cli/commands.h"
#include "app/report/bop_eval.h"

namespace binpick::app {

namespace {

struct BopEvalOptions {
  std::string dir;
  std::string results;
  bool json = false;
};

void RunBopEval(const BopEvalOptions& o) {
  const std::filesystem::path results =
      o.results.empty() ? std::filesystem::path(o.dir) / "binpick_binpick-test.csv"
                        : std::filesystem::path(o.results);
  const BopScores s = BopEvaluate(o.dir, results);
  if (o.json) {
    nlohmann::ordered_json j = {{"targets", s.targets},
                                {"estimates", s.estimates},
                                {"AR_MSSD", s.ar_mssd},
                                {"AR_MSPD", s.ar_mspd}};
    for (size_t k = 0; k < s.mssd_hits.size(); ++k) {
      j["mssd"].push_back({{"threshold", s.mssd_thresholds[k]}, {"recalled", s.mssd_hits[k]}});
      j["mspd"].push_back({{"threshold_px", s.mspd_thresholds[k]}, {"recalled", s.mspd_hits[k]}});
    }
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << s.targets << " targets (at least 10 % visible), " << s.estimates << " estimates\n"
            << std::fixed << std::setprecision(3) << "AR_MSSD " << s.ar_mssd << "   AR_MSPD "
            << s.ar_mspd << "\n";
  std::cout << "  MSSD recall at 0.05 d: " << RateText(s.mssd_hits.front(), s.targets)
            << "; at 0.50 d: " << RateText(s.mssd_hits.back(), s.targets) << "\n";
  std::cout << "  MSPD recall at " << std::setprecision(0) << s.mspd_thresholds.front()
            << " px: " << RateText(s.mspd_hits.front(), s.targets) << "; at "
            << s.mspd_thresholds.back() << " px: " << RateText(s.mspd_hits.back(), s.targets)
            << "\n";
}

}  // namespace

void RegisterBopEvalCommand(CLI::App& app) {
  auto o = std::make_shared<BopEvalOptions>();
  CLI::App* c = app.add_subcommand(
      "bop-eval", "The BOP challenge's MSSD and MSPD average recall of pose estimates");
  c->add_option("dir", o->dir, "A BOP dataset folder (binpick export STORE --bop DIR)")->required();
  c->add_option("--results", o->results,
                "BOP results CSV (default DIR/binpick_binpick-test.csv, binpick's estimates)");
  c->add_flag("--json", o->json, "Print JSON: the counts recalled at every threshold");
  c->callback([o] { RunBopEval(*o); });
}

}  // namespace binpick::app
