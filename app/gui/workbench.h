#pragma once
/// @file
/// The GUI's state and every action behind it, without pixels: the trial list with its
/// filter, order and selection, relabelling with undo and redo across trials, the review queue.
/// The GUI (gui_view.h) draws a Workbench and calls these actions; tests and headless scripts
/// call them directly. Every label change is written to the store at once.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/pick_analysis.h"
#include "core/result.h"
#include "storage/store.h"

namespace binpick::app {

/// One row of the trial browser.
struct TrialRow {
  int64_t id = 0;
  std::string created_at;            ///< ISO 8601 UTC
  std::optional<int64_t> chosen_by;  ///< the model that chose the grasp (discriminator mode)
  storage::TrialSource source = storage::TrialSource::kImported;
  std::optional<int64_t> part_id;
  storage::Outcome outcome = storage::Outcome::kUnknown;
  storage::Label label = storage::Label::kUnlabelled;
  bool has_features = false;
  std::optional<core::PickResult> result;             ///< of an executed pick, when known
  core::PickCause cause = core::PickCause::kUnknown;  ///< its first cause (docs/failures.md)
  std::optional<core::Prediction> svm;                ///< by the newest SVM model
  std::optional<core::Prediction> rf;                 ///< by the newest random forest
  /// How much a relabel would matter, for the review queue: the forest's uncertainty
  /// 1 − |2p − 1| in [0, 1], + 1 when the SVM and the forest disagree, + 1 when the label
  /// differs from the observed outcome. 0 without predictions.
  double review_priority = 0;
  std::optional<int64_t> bin;  ///< the bin it picked from (binpick clear)
  int bin_pick = 0;            ///< its index in the bin, 0 for the first
};

/// The browser's filter; empty fields do not filter.
struct RowFilter {
  std::optional<storage::Label> label;
  std::optional<storage::Outcome> outcome;
  std::optional<bool> predicted_success;  ///< by the forest, else the SVM
  std::optional<storage::TrialSource> source;
  std::optional<int64_t> part_id;
  /// > 0: the trials whose grasp that model chose (discriminator mode); 0: the trials no model
  /// chose (training mode, imported).
  std::optional<int64_t> chosen_by;
  /// Created on or after / on or before these days (YYYY-MM-DD, UTC, inclusive); empty: open.
  std::string from_date, to_date;
  double min_priority = 0;  ///< keep rows whose review priority is at least this
  /// > 0: keep rows at least this uncertain (Uncertainty; rows without predictions go).
  double min_uncertainty = 0;
  std::optional<core::PickResult> result;  ///< executed picks that ended so
  std::optional<core::PickCause> cause;    ///< executed picks of this first cause
  std::optional<int64_t> bin;              ///< the trials of this bin (binpick clear)
  /// Only these trials (increasing ids): a cell of the failure breakdown or of a confusion
  /// matrix clicked; `trials_what` says which, for the browser's line.
  std::optional<std::vector<int64_t>> trials;
  std::string trials_what;
};

/// Whether `text` is a day YYYY-MM-DD (month 01–12, day 01–31).
bool IsDay(const std::string& text);

/// The browser's order: by id (creation order), by id newest first, by the review queue, by
/// creation time newest first (imported trials keep their own times, so this can differ from
/// the id order), by the models' uncertainty, most uncertain first (see Uncertainty), or by
/// bin: each bin's trials (binpick clear) in the order they were picked, bin by bin, then the
/// others by id.
enum class RowOrder { kId, kIdDescending, kReview, kDate, kUncertainty, kBin };

/// The GUI's state over one open store. One thread uses it.
class Workbench {
 public:
  /// Opens the store and loads its trial list. An error value when the store cannot be opened.
  static core::Result<std::unique_ptr<Workbench>> Open(const std::string& path,
                                                       const std::string& user);
  /// Over a store already open (tests).
  Workbench(std::unique_ptr<storage::Store> store, std::string user);

  storage::Store& store() { return *store_; }
  const std::vector<TrialRow>& rows() const { return rows_; }
  /// Indexes into rows() of the rows the filter keeps, in the current order.
  const std::vector<size_t>& visible() const { return visible_; }
  /// The store's models (without their bytes), oldest first, as of the last Reload.
  const std::vector<storage::ModelRecord>& models() const { return models_; }
  std::optional<int64_t> newest_svm() const { return newest_svm_; }
  std::optional<int64_t> newest_rf() const { return newest_rf_; }
  std::optional<int64_t> newest_gbt() const { return newest_gbt_; }
  /// The newest model of `kind`.
  std::optional<int64_t> newest(core::ModelKind kind) const {
    return kind == core::ModelKind::kLinearSvm      ? newest_svm_
           : kind == core::ModelKind::kRandomForest ? newest_rf_
                                                    : newest_gbt_;
  }

  /// @throws std::invalid_argument for a from_date or to_date that is not YYYY-MM-DD, or
  ///   from_date after to_date; the filter is unchanged then.
  void SetFilter(const RowFilter& filter);
  const RowFilter& filter() const { return filter_; }
  void SetOrder(RowOrder order);
  RowOrder order() const { return order_; }
  /// Reloads the trial list and the models (after trials or models were added elsewhere);
  /// the selection stays when its trial still exists.
  void Reload();

  /// The selected trial's id, if any.
  std::optional<int64_t> selected() const { return selected_; }
  /// Selects trial `id` (whether or not the filter shows it); false for an unknown id.
  bool Select(int64_t id);
  /// The next / previous visible trial after the selection (the first / last when nothing
  /// visible is selected); false at the end of the list.
  bool Next();
  bool Previous();
  /// The selected trial's full record (sensor data not loaded), cached.
  const storage::TrialRecord* SelectedTrial();

  /// The store as the window names it: a file's name, or a URL up to its query, password masked.
  std::string store_name() const;
  /// Sets the selected trial's label, recorded with `reason` and the user. Clears the redo
  /// list. An error value when nothing is selected, or a conflict when the store's label is no
  /// longer the version this workbench shows (another window or process relabelled it): then
  /// nothing is written and the workbench shows the store's current label.
  core::Result<storage::LabelChange> Relabel(storage::Label label, const std::string& reason = "");
  /// Undoes the newest label change made in this session (on whichever trial) and selects that
  /// trial; an error value when there is none.
  core::Result<storage::LabelChange> Undo();
  /// Re-applies the change undone last; an error value when there is none.
  core::Result<storage::LabelChange> Redo();
  bool CanUndo() const { return !undo_.empty(); }
  bool CanRedo() const { return !redo_.empty(); }

  /// The row of trial `id`, or nullptr.
  const TrialRow* Row(int64_t id) const;
  /// The store's bins (binpick clear) as of the last Reload, in id order.
  const std::vector<storage::BinRecord>& bins() const { return bins_; }
  /// The bin `id`, or nullptr.
  const storage::BinRecord* Bin(int64_t id) const;

 private:
  void Refilter();
  // undo (true) or redo (false) the newest entry of its list
  core::Result<storage::LabelChange> Step(bool undo);
  void UpdateRow(int64_t id, storage::Label label);
  std::unique_ptr<storage::Store> store_;
  std::string user_;
  std::vector<TrialRow> rows_;
  std::vector<size_t> visible_;
  RowFilter filter_;
  RowOrder order_ = RowOrder::kId;
  std::optional<int64_t> selected_;
  std::optional<storage::TrialRecord> selected_trial_;
  std::vector<storage::ModelRecord> models_;
  std::vector<storage::BinRecord> bins_;
  std::optional<int64_t> newest_svm_, newest_rf_, newest_gbt_;
  std::vector<int64_t> undo_;  // trials whose newest session change can be undone, newest last
  std::vector<int64_t> redo_;
};

/// The review priority of a row from its predictions, label and outcome (see TrialRow).
double ReviewPriority(const TrialRow& row);
/// How unsure the models are of a row, in [0, 1]: the forest's 1 − |2p − 1| (p its predicted
/// probability of success), else the SVM's exp(−|score|) (1 on its boundary); −1 without
/// predictions, so such rows sort last.
double Uncertainty(const TrialRow& row);

}  // namespace binpick::app
