// Bins picked until they ended (binpick clear; docs/storage.md): one row each, the trials
// pointing at it.
#include <stdexcept>

#include "core/error.h"
#include "storage/database.h"
#include "storage/store.h"
#include "storage/store_impl.h"

namespace binpick::storage {

using internal::NowUtc;

namespace {

constexpr const char* kBinColumns =
    "id, created_at, pile_seed, part_id, cell_id, mode, model_id, parts, trials, picks, "
    "successes, exclusions, parts_left, parts_visible, end_reason, cell_seconds";

// the figures a bin changes as it is picked, bound from parameter `first` on
template <typename S>
void BindFigures(S& s, int first, const BinRecord& b) {
  s.Bind(first, b.parts)
      .Bind(first + 1, b.trials)
      .Bind(first + 2, b.picks)
      .Bind(first + 3, b.successes)
      .Bind(first + 4, b.exclusions)
      .Bind(first + 5, b.parts_left)
      .Bind(first + 6, b.parts_visible);
  if (b.end) {
    s.Bind(first + 7, core::kBinEndNames.Name(*b.end));
  } else {
    s.BindNull(first + 7);
  }
  s.Bind(first + 8, b.cell_seconds);
}

}  // namespace

int64_t Store::AddBin(const BinRecord& b) {
  if (b.part_id)
    BINPICK_THROW_UNLESS(PartName(*b.part_id), "bin of an unknown part " << *b.part_id);
  if (b.cell_id) {
    BINPICK_THROW_UNLESS(LoadCell(*b.cell_id), "bin of an unknown cell " << *b.cell_id);
  }
  if (b.model_id) {
    auto known = impl_->Prepare("SELECT 1 FROM models WHERE id = ?");
    known.Bind(1, *b.model_id);
    BINPICK_THROW_UNLESS(known.Step(), "bin picked by an unknown model " << *b.model_id);
  }
  auto s = impl_->Prepare(
      "INSERT INTO bins (created_at, pile_seed, part_id, cell_id, mode, model_id, parts, trials, "
      "picks, successes, exclusions, parts_left, parts_visible, end_reason, cell_seconds) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  s.Bind(1, b.created_at.empty() ? NowUtc() : b.created_at);
  if (b.pile_seed) {
    s.Bind(2, static_cast<int64_t>(*b.pile_seed));
  } else {
    s.BindNull(2);
  }
  s.Bind(3, b.part_id).Bind(4, b.cell_id).Bind(5, kTrialModeNames.Name(b.mode)).Bind(6, b.model_id);
  BindFigures(s, 7, b);
  s.Run();
  return impl_->raw()->LastInsertId();
}

void Store::UpdateBin(const BinRecord& b) {
  auto s = impl_->Prepare(
      "UPDATE bins SET parts = ?, trials = ?, picks = ?, successes = ?, exclusions = ?, "
      "parts_left = ?, parts_visible = ?, end_reason = ?, cell_seconds = ? WHERE id = ? "
      "RETURNING id");
  BindFigures(s, 1, b);
  s.Bind(10, b.id);
  BINPICK_THROW_UNLESS(s.Step(), "no bin with id " << b.id);
}

std::vector<BinRecord> Store::Bins() const {
  auto s = impl_->Prepare(std::string("SELECT ") + kBinColumns + " FROM bins ORDER BY id");
  std::vector<BinRecord> out;
  while (s.Step()) {
    BinRecord b;
    b.id = s.Int(0);
    b.created_at = s.Text(1);
    if (!s.IsNull(2)) b.pile_seed = static_cast<uint64_t>(s.Int(2));
    b.part_id = s.OptInt(3);
    b.cell_id = s.OptInt(4);
    b.mode = kTrialModeNames.Parse(s.TextView(5)).value_or(TrialMode::kTraining);
    b.model_id = s.OptInt(6);
    const auto opt_int = [&](int c) {
      return s.IsNull(c) ? std::nullopt : std::optional<int>(static_cast<int>(s.Int(c)));
    };
    b.parts = opt_int(7);
    b.trials = static_cast<int>(s.Int(8));
    b.picks = static_cast<int>(s.Int(9));
    b.successes = static_cast<int>(s.Int(10));
    b.exclusions = static_cast<int>(s.Int(11));
    b.parts_left = opt_int(12);
    b.parts_visible = opt_int(13);
    if (!s.IsNull(14)) b.end = core::kBinEndNames.Parse(s.TextView(14));
    b.cell_seconds = s.Double(15);
    out.push_back(std::move(b));
  }
  return out;
}

std::vector<int64_t> Store::BinTrials(int64_t bin_id) const {
  auto s = impl_->Prepare("SELECT id FROM trials WHERE bin_id = ? ORDER BY pile_pick, id");
  s.Bind(1, bin_id);
  std::vector<int64_t> out;
  while (s.Step()) out.push_back(s.Int(0));
  return out;
}

std::vector<BinPick> Store::BinPicks() const {
  auto s = impl_->Prepare(
      "SELECT id, bin_id, pile_pick FROM trials WHERE bin_id IS NOT NULL ORDER BY id");
  std::vector<BinPick> out;
  while (s.Step()) {
    out.push_back({s.Int(0), s.Int(1), s.IsNull(2) ? 0 : static_cast<int>(s.Int(2))});
  }
  return out;
}

}  // namespace binpick::storage
