// The workbench's jobs on worker threads, without ImGui: retraining and running a cell.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>

#include "app/cell_rpc/grpc_cell.h"
#include "app/gui/view.h"
#include "app/workflows/parallel.h"
#include "app/workflows/stores.h"

namespace binpick::app {

core::Result<core::Unit> StartRetrain(Workbench& wb, RetrainJob& job) {
  using R = core::Result<core::Unit>;
  if (job.running() || job.result)
    return R::Error("a training is running or waiting for keep or discard");
  try {
    job.prepared = PrepareTraining(wb.store(), job.kind);
    job.prepared->data.ValidateForTraining();
  } catch (const std::invalid_argument& e) {
    job.prepared.reset();
    return R::Error(std::string("cannot train: ") + e.what());
  }
  job.started = std::chrono::steady_clock::now();
  job.progress = std::make_shared<RetrainJob::Progress>();
  job.progress->total = ModelsToTrain(job.prepared->data, job.folds);
  // the worker gets its own copy of the data: the store stays on this thread
  job.future = std::async(std::launch::async, [data = job.prepared->data, params = job.params,
                                               folds = job.folds, progress = job.progress] {
    return TrainAndValidate(data, params, folds, [progress](int done, int total) {
      progress->total = total;
      progress->done = done;
    });
  });
  job.message = "training " + std::string(core::ModelKindName(job.kind)) + " on " +
                std::to_string(job.prepared->items.size()) + " labelled trials";
  return R::Ok({});
}

bool PollRetrain(RetrainJob& job, bool block) {
  if (job.running()) {
    if (!block && job.future.wait_for(std::chrono::seconds(0)) != std::future_status::ready)
      return false;
    try {
      job.result = job.future.get();
      const double s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - job.started).count();
      char buf[64];
      std::snprintf(buf, sizeof buf, " in %.2f s", s);
      job.message = "trained" + std::string(buf) + ": keep or discard";
    } catch (const std::exception& e) {
      job.message = std::string("training failed: ") + e.what();
      job.prepared.reset();
    }
  }
  return job.result.has_value();
}

core::Result<int64_t> KeepRetrained(Workbench& wb, RetrainJob& job) {
  using R = core::Result<int64_t>;
  if (!job.result || !job.prepared) return R::Error("no trained model to keep");
  if (job.point >= 0 && job.point < static_cast<int>(job.result->curve.size())) {
    ApplyOperatingPoint(*job.result, job.prepared->data,
                        job.result->curve[static_cast<size_t>(job.point)]);
  }
  job.point = -1;
  const StoredTraining stored =
      KeepTraining(wb.store(), *job.prepared, job.params, std::move(*job.result));
  job.result.reset();
  job.prepared.reset();
  job.message = "kept as model " + std::to_string(stored.model_id);
  wb.Reload();
  return R::Ok(stored.model_id);
}

core::Result<core::Unit> ChooseOperatingPoint(RetrainJob& job, double target) {
  using R = core::Result<core::Unit>;
  if (!job.result) return R::Error("no trained model waiting for keep or discard");
  if (!(target > 0 && target <= 1)) return R::Error("target precision must be in (0, 1]");
  if (job.result->curve.empty()) return R::Error("the model was not cross-validated");
  if (!job.prepared) return R::Error("the waiting model's training set is not at hand");
  const auto point = core::PointForPrecision(ReachableCurve(*job.result, job.prepared->data),
                                             target, kMinOperatingPointSupport);
  if (!point) {
    return R::Error("no threshold reaches precision " + std::to_string(target) +
                    " in cross-validation with at least " +
                    std::to_string(kMinOperatingPointSupport) + " picks predicted to succeed");
  }
  job.point =
      static_cast<int>(std::find(job.result->curve.begin(), job.result->curve.end(), *point) -
                       job.result->curve.begin());
  return R::Ok({});
}

void DiscardRetrained(RetrainJob& job) {
  job.point = -1;
  job.result.reset();
  job.prepared.reset();
  job.message = "discarded";
}

RunJob::RunJob() = default;

RunJob::~RunJob() {
  if (thread.joinable()) {
    progress->cancel = true;
    thread.join();
  }
}

core::Result<core::Unit> StartRun(Workbench& wb, RunJob& job) {
  using R = core::Result<core::Unit>;
  if (job.running()) return R::Error("a run is going on");
  if (job.thread.joinable()) job.thread.join();
  job.request.store = wb.store().location();
  job.request.cell = std::string(job.cell_url.data());
  if (!job.request.cell.empty()) {
    if (const auto endpoint = cell_rpc::ParseCellUrl(job.request.cell); !endpoint)
      return R::Error(endpoint.error() + " (empty: the simulated cell)");
  }
  job.request.model.reset();
  if (job.discriminator) {
    const std::vector<storage::ModelRecord>& models = wb.models();
    if (job.model) {
      if (std::none_of(models.begin(), models.end(),
                       [&](const storage::ModelRecord& m) { return m.id == *job.model; }))
        return R::Error("pick with model " + std::to_string(*job.model) + ": the store has none");
      job.request.model = job.model;
    } else {
      if (models.empty()) return R::Error("pick needs a model: retrain one first");
      job.request.model = models.back().id;  // the newest, whatever its kind
    }
  }
  job.progress = std::make_unique<CellRunProgress>();
  job.reloaded_at = 0;
  job.last_reload = std::chrono::steady_clock::now();
  job.thread = std::thread([request = job.request, progress = job.progress.get()] {
    RunCellTrials(request, *progress);
  });
  return R::Ok({});
}

std::optional<std::string> PollRun(Workbench& wb, RunJob& job, bool force) {
  if (!job.progress) return std::nullopt;
  const int trials = job.progress->trials;
  const auto now = std::chrono::steady_clock::now();
  const bool finished = job.progress->done;
  if (trials != job.reloaded_at &&
      (force || finished || now - job.last_reload > std::chrono::seconds(1))) {
    wb.Reload();
    job.reloaded_at = trials;
    job.last_reload = now;
  }
  if (finished && job.thread.joinable()) {
    job.thread.join();
    std::lock_guard lock(job.progress->mutex);
    if (!job.progress->error.empty()) return job.progress->error;
  }
  return std::nullopt;
}

}  // namespace binpick::app
