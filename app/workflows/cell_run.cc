#include "app/workflows/cell_run.h"

#include <chrono>
#include <exception>
#include <memory>
#include <thread>

#include "app/workflows/stores.h"

namespace binpick::app {

void RunCellTrials(const CellRunRequest& request, CellRunProgress& progress) {
  try {
    PickCrew crew(request.part, request.perception, request.cell.empty() ? request.workers : 1,
                  request.arm, request.cell);
    auto store = OpenOrCreateStore(request.store);
    std::unique_ptr<core::Discriminator> model;
    if (request.model) model = LoadStoredModel(*store, *request.model);
    crew.Begin(*store, request.seed);
    PickMode mode;
    mode.fresh_pile = request.fresh_pile;
    mode.outcome_sensor = request.outcome_sensor;
    if (model) {
      mode.training = false;
      mode.discriminator = model.get();
      mode.model_id = *request.model;
      mode.stop_on_predicted_failure = request.stop_on_predicted_failure;
      mode.rule = request.rule;
    }
    // the operator's stop reaches a remote cell's pick in progress
    std::atomic<bool> running{true};
    std::thread watch;
    if (!request.cell.empty()) {
      watch = std::thread([&] {
        while (running && !progress.cancel)
          std::this_thread::sleep_for(std::chrono::milliseconds(50));
        if (progress.cancel) crew.rig().cell->Cancel();
      });
    }
    struct Join {
      std::atomic<bool>& running;
      std::thread& t;
      ~Join() {
        running = false;
        if (t.joinable()) t.join();
      }
    } join{running, watch};
    RunControl control{&progress.cancel, {}};
    crew.Run(mode, request.trials, RunCount::kTrials, control,
             [&](const PickTrial& trial, int64_t) {
               if (trial.executed) {
                 ++progress.executed;
                 progress.successes += trial.success ? 1 : 0;
               }
               ++progress.trials;
             });
  } catch (const std::exception& e) {
    std::lock_guard lock(progress.mutex);
    progress.error = e.what();
  }
  progress.done = true;
}

}  // namespace binpick::app
