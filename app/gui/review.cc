// The review session without ImGui: the suspect queue ranked on a worker thread, stepped
// through with a verdict per trial, and undone.
#include <algorithm>
#include <string>

#include "app/gui/view.h"

namespace binpick::app {

int ReviewView::length() const {
  if (!queue) return 0;
  const int n = static_cast<int>(queue->suspects.size());
  return size > 0 ? std::min(size, n) : std::max(1, (n + 9) / 10);
}

const Suspect* CurrentSuspect(const ReviewView& review) {
  if (!review.queue || static_cast<int>(review.position()) >= review.length()) return nullptr;
  return &review.queue->suspects[review.position()];
}

core::Result<core::Unit> StartReview(Workbench& wb, ReviewView& review) {
  using R = core::Result<core::Unit>;
  if (review.running()) return R::Error("the queue is being ranked");
  SuspectInputs inputs;
  try {
    inputs = ReadSuspectInputs(wb.store(), review.options);
  } catch (const std::invalid_argument& e) {
    return R::Error(std::string("cannot rank: ") + e.what());
  }
  review.queue.reset();
  review.corrected.clear();
  review.future = std::async(
      std::launch::async,
      [in = std::move(inputs), options = review.options] { return RankSuspects(in, options); });
  review.message = "ranking " + std::string(core::ModelKindName(review.options.kind)) +
                   " out of fold (" + std::to_string(review.options.folds) + " folds)";
  return R::Ok({});
}

bool PollReview(Workbench& wb, ReviewView& review, bool block) {
  if (review.running()) {
    if (!block && review.future.wait_for(std::chrono::seconds(0)) != std::future_status::ready)
      return false;
    try {
      review.queue = review.future.get();
      review.message = ReviewProgress(review);
      if (const Suspect* s = CurrentSuspect(review)) wb.Select(s->trial_id);
    } catch (const std::exception& e) {
      review.message = std::string("ranking failed: ") + e.what();
    }
  }
  return review.queue.has_value();
}

core::Result<core::Unit> ReviewVerdict(Workbench& wb, ReviewView& review, storage::Label label,
                                       const std::string& reason) {
  using R = core::Result<core::Unit>;
  const Suspect* s = CurrentSuspect(review);
  if (s == nullptr)
    return R::Error(review.queue ? "every trial of the review is reviewed" : "no review queue");
  if (!wb.Select(s->trial_id)) return R::Error("trial " + std::to_string(s->trial_id) + " is gone");
  const TrialRow* row = wb.Row(s->trial_id);
  const bool correct = row != nullptr && row->label != label;
  if (correct) {
    auto change = wb.Relabel(label, reason.empty() ? "suspect review" : reason);
    if (!change) return R::Error(change.error());
  }
  review.corrected.push_back(correct);
  review.message = ReviewProgress(review);
  if (const Suspect* next = CurrentSuspect(review)) wb.Select(next->trial_id);
  return R::Ok({});
}

core::Result<core::Unit> ReviewUndo(Workbench& wb, ReviewView& review) {
  using R = core::Result<core::Unit>;
  if (!review.queue || review.corrected.empty()) return R::Error("nothing reviewed to undo");
  const bool was_correction = review.corrected.back();
  const int64_t id = review.queue->suspects[review.corrected.size() - 1].trial_id;
  if (was_correction) {
    // the session's newest change is this trial's correction: verdicts are taken in order
    auto undone = wb.Undo();
    if (!undone) return R::Error(undone.error());
    if (undone.value().trial_id != id)
      return R::Error("the newest change is not trial " + std::to_string(id) + "'s");
  }
  review.corrected.pop_back();
  wb.Select(id);
  review.message = ReviewProgress(review);
  return R::Ok({});
}

std::string ReviewProgress(const ReviewView& review) {
  const int corrected =
      static_cast<int>(std::count(review.corrected.begin(), review.corrected.end(), true));
  const int reviewed = static_cast<int>(review.corrected.size());
  return std::to_string(reviewed) + " of " + std::to_string(review.length()) + " reviewed, " +
         std::to_string(reviewed - corrected) + " confirmed, " + std::to_string(corrected) +
         " corrected";
}

}  // namespace binpick::app
