#include "app/gui/workbench.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string_view>

#include "core/error.h"

namespace binpick::app {

double ReviewPriority(const TrialRow& r) {
  double p = 0;
  if (r.rf) p += 1 - std::abs(2 * std::clamp(r.rf->score, 0.0, 1.0) - 1);
  if (r.rf && r.svm && r.rf->success != r.svm->success) p += 1;
  if (r.outcome != storage::Outcome::kUnknown && storage::LabelOf(r.outcome) != r.label) p += 1;
  return p;
}

double Uncertainty(const TrialRow& r) {
  if (r.rf) return 1 - std::abs(2 * std::clamp(r.rf->score, 0.0, 1.0) - 1);
  if (r.svm) return std::exp(-std::abs(r.svm->score));
  return -1;
}

core::Result<std::unique_ptr<Workbench>> Workbench::Open(const std::string& path,
                                                         const std::string& user) {
  using R = core::Result<std::unique_ptr<Workbench>>;
  auto store = storage::Store::Open(path, storage::Store::Mode::kOpenExisting);
  if (!store) return R::Error(store.error());
  return R::Ok(std::make_unique<Workbench>(std::move(store).value(), user));
}

Workbench::Workbench(std::unique_ptr<storage::Store> store, std::string user)
    : store_(std::move(store)), user_(std::move(user)) {
  Reload();
}

void Workbench::Reload() {
  newest_svm_.reset();
  newest_rf_.reset();
  newest_gbt_.reset();
  models_ = store_->ListModels();
  for (const auto& m : models_) {
    if (m.kind == core::ModelKind::kLinearSvm) newest_svm_ = m.id;
    if (m.kind == core::ModelKind::kRandomForest) newest_rf_ = m.id;
    if (m.kind == core::ModelKind::kBoostedTrees) newest_gbt_ = m.id;
  }
  rows_.clear();
  // the listing without predictions, then each newest model's
  storage::TrialFilter listing;
  listing.with_predictions = false;
  for (auto& s : store_->ListTrials(listing)) {
    TrialRow r;
    r.id = s.id;
    r.created_at = std::move(s.created_at);
    r.source = s.source;
    r.part_id = s.part_id;
    r.outcome = s.outcome;
    r.label = s.label;
    r.has_features = s.has_features;
    r.chosen_by = s.chosen_by;
    r.result = s.result;
    r.cause = s.cause;
    rows_.push_back(std::move(r));
  }
  auto predictions = [&](std::optional<int64_t> model, auto member) {
    if (!model) return;
    // both are in id order: merge them
    size_t i = 0;
    for (const auto& [trial, prediction] : store_->Predictions(*model)) {
      while (i < rows_.size() && rows_[i].id < trial) ++i;
      if (i == rows_.size()) break;
      if (rows_[i].id == trial) rows_[i].*member = prediction;
    }
  };
  bins_ = store_->Bins();
  {
    size_t i = 0;  // both in id order
    for (const storage::BinPick& p : store_->BinPicks()) {
      while (i < rows_.size() && rows_[i].id < p.trial) ++i;
      if (i == rows_.size()) break;
      if (rows_[i].id == p.trial) {
        rows_[i].bin = p.bin;
        rows_[i].bin_pick = p.pick;
      }
    }
  }
  predictions(newest_svm_, &TrialRow::svm);
  predictions(newest_rf_, &TrialRow::rf);
  for (auto& r : rows_) r.review_priority = ReviewPriority(r);
  if (selected_ && !Row(*selected_)) selected_.reset();
  selected_trial_.reset();
  Refilter();
}

bool IsDay(const std::string& t) {
  if (t.size() != 10 || t[4] != '-' || t[7] != '-') return false;
  for (const size_t i : {0, 1, 2, 3, 5, 6, 8, 9})
    if (t[i] < '0' || t[i] > '9') return false;
  const int month = std::stoi(t.substr(5, 2)), day = std::stoi(t.substr(8, 2));
  return month >= 1 && month <= 12 && day >= 1 && day <= 31;
}

void Workbench::SetFilter(const RowFilter& filter) {
  for (const std::string* d : {&filter.from_date, &filter.to_date})
    BINPICK_THROW_UNLESS(d->empty() || IsDay(*d), "a date must be YYYY-MM-DD, got '" << *d << "'");
  BINPICK_THROW_UNLESS(
      filter.from_date.empty() || filter.to_date.empty() || filter.from_date <= filter.to_date,
      "the from date " << filter.from_date << " is after the to date " << filter.to_date);
  BINPICK_THROW_UNLESS(!filter.chosen_by || *filter.chosen_by >= 0,
                       "a model id must be >= 0, got " << *filter.chosen_by);
  BINPICK_THROW_UNLESS(
      !filter.trials || std::is_sorted(filter.trials->begin(), filter.trials->end()),
      "the filter's trials must be in increasing id order");
  filter_ = filter;
  Refilter();
}

void Workbench::SetOrder(RowOrder order) {
  order_ = order;
  Refilter();
}

void Workbench::Refilter() {
  visible_.clear();
  for (size_t i = 0; i < rows_.size(); ++i) {
    const TrialRow& r = rows_[i];
    if (filter_.label && r.label != *filter_.label) continue;
    if (filter_.outcome && r.outcome != *filter_.outcome) continue;
    if (filter_.source && r.source != *filter_.source) continue;
    if (filter_.part_id && r.part_id != filter_.part_id) continue;
    if (filter_.chosen_by && r.chosen_by.value_or(0) != *filter_.chosen_by) continue;
    if (filter_.result && r.result != filter_.result) continue;
    if (filter_.cause && (!r.result || r.cause != *filter_.cause)) continue;
    if (filter_.bin && r.bin != filter_.bin) continue;
    if (filter_.trials && !std::binary_search(filter_.trials->begin(), filter_.trials->end(), r.id))
      continue;
    // the day is the time's first ten characters, and days compare as text
    const std::string_view day = std::string_view(r.created_at).substr(0, 10);
    if (!filter_.from_date.empty() && day < filter_.from_date) continue;
    if (!filter_.to_date.empty() && day > filter_.to_date) continue;
    if (filter_.predicted_success) {
      const auto& p = r.rf ? r.rf : r.svm;
      if (!p || p->success != *filter_.predicted_success) continue;
    }
    if (r.review_priority < filter_.min_priority) continue;
    if (filter_.min_uncertainty > 0 && Uncertainty(r) < filter_.min_uncertainty) continue;
    visible_.push_back(i);
  }
  switch (order_) {
    case RowOrder::kId:
      break;
    case RowOrder::kIdDescending:
      std::reverse(visible_.begin(), visible_.end());
      break;
    case RowOrder::kDate:
      // ISO 8601 UTC times compare as text; the same time, the newer id first
      std::stable_sort(visible_.begin(), visible_.end(), [&](size_t a, size_t b) {
        const int c = rows_[a].created_at.compare(rows_[b].created_at);
        return c != 0 ? c > 0 : rows_[a].id > rows_[b].id;
      });
      break;
    case RowOrder::kUncertainty:
      std::stable_sort(visible_.begin(), visible_.end(), [&](size_t a, size_t b) {
        return Uncertainty(rows_[a]) > Uncertainty(rows_[b]);
      });
      break;
    case RowOrder::kBin:
      std::stable_sort(visible_.begin(), visible_.end(), [&](size_t a, size_t b) {
        const TrialRow &x = rows_[a], &y = rows_[b];
        if (x.bin.has_value() != y.bin.has_value()) return x.bin.has_value();
        if (x.bin != y.bin) return *x.bin < *y.bin;
        return x.bin_pick < y.bin_pick;
      });
      break;
    case RowOrder::kReview:
      std::stable_sort(visible_.begin(), visible_.end(), [&](size_t a, size_t b) {
        return rows_[a].review_priority > rows_[b].review_priority;
      });
      break;
  }
}

const TrialRow* Workbench::Row(int64_t id) const {
  // rows are in id order
  const auto it = std::lower_bound(rows_.begin(), rows_.end(), id,
                                   [](const TrialRow& r, int64_t v) { return r.id < v; });
  return it != rows_.end() && it->id == id ? &*it : nullptr;
}

const storage::BinRecord* Workbench::Bin(int64_t id) const {
  const auto it = std::lower_bound(bins_.begin(), bins_.end(), id,
                                   [](const storage::BinRecord& b, int64_t v) { return b.id < v; });
  return it != bins_.end() && it->id == id ? &*it : nullptr;
}

bool Workbench::Select(int64_t id) {
  if (!Row(id)) return false;
  if (selected_ != id) selected_trial_.reset();
  selected_ = id;
  return true;
}

bool Workbench::Next() {
  if (visible_.empty()) return false;
  auto pos = std::find_if(visible_.begin(), visible_.end(),
                          [&](size_t i) { return selected_ && rows_[i].id == *selected_; });
  if (pos == visible_.end()) return Select(rows_[visible_.front()].id);
  if (pos + 1 == visible_.end()) return false;
  return Select(rows_[*(pos + 1)].id);
}

bool Workbench::Previous() {
  if (visible_.empty()) return false;
  auto pos = std::find_if(visible_.begin(), visible_.end(),
                          [&](size_t i) { return selected_ && rows_[i].id == *selected_; });
  if (pos == visible_.end()) return Select(rows_[visible_.back()].id);
  if (pos == visible_.begin()) return false;
  return Select(rows_[*(pos - 1)].id);
}

const storage::TrialRecord* Workbench::SelectedTrial() {
  if (!selected_) return nullptr;
  if (!selected_trial_ || selected_trial_->id != *selected_) {
    auto t = store_->LoadTrial(*selected_, false);
    if (!t) return nullptr;
    selected_trial_ = std::move(t);
  }
  return &*selected_trial_;
}

void Workbench::UpdateRow(int64_t id, storage::Label label) {
  const auto it = std::lower_bound(rows_.begin(), rows_.end(), id,
                                   [](const TrialRow& r, int64_t v) { return r.id < v; });
  if (it == rows_.end() || it->id != id) return;
  it->label = label;
  it->review_priority = ReviewPriority(*it);
  if (selected_trial_ && selected_trial_->id == id) selected_trial_.reset();
  Refilter();
}

std::string Workbench::store_name() const {
  const std::string where = store_->path().string();
  if (!storage::IsStoreUrl(where)) return store_->path().filename().string();
  return where.substr(0, where.find('?'));  // path() is masked already
}

core::Result<storage::LabelChange> Workbench::Relabel(storage::Label label,
                                                      const std::string& reason) {
  using R = core::Result<storage::LabelChange>;
  if (!selected_) return R::Error("no trial is selected");
  // only over the label this window shows (the selected trial's record, as its panel draws it):
  // another window or process may have changed it since
  const storage::TrialRecord* record = SelectedTrial();
  const std::optional<int> shown =
      record ? std::optional<int>(record->label_version) : std::nullopt;
  auto change = store_->Relabel(*selected_, label, user_, reason, shown);
  if (!change) {
    // show what the store holds now, so the next decision is made on it
    if (auto now = store_->LoadTrial(*selected_, false)) {
      UpdateRow(*selected_, now->label);
      selected_trial_ = std::move(now);
    }
    return change;
  }
  undo_.push_back(*selected_);
  redo_.clear();
  UpdateRow(*selected_, label);
  return change;
}

core::Result<storage::LabelChange> Workbench::Step(bool undo) {
  using R = core::Result<storage::LabelChange>;
  std::vector<int64_t>& from = undo ? undo_ : redo_;
  std::vector<int64_t>& to = undo ? redo_ : undo_;
  if (from.empty()) return R::Error(undo ? "nothing to undo in this session" : "nothing to redo");
  const int64_t id = from.back();
  auto change = undo ? store_->Undo(id, user_) : store_->Redo(id, user_);
  if (!change) return change;
  from.pop_back();
  to.push_back(id);
  Select(id);
  UpdateRow(id, change.value().new_label);
  return change;
}

core::Result<storage::LabelChange> Workbench::Undo() { return Step(true); }
core::Result<storage::LabelChange> Workbench::Redo() { return Step(false); }

}  // namespace binpick::app
