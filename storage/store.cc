#include "storage/store.h"

#include "storage/formats.h"

#include <openssl/evp.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <ctime>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/version.h"
#include "storage/codecs.h"
#include "storage/database.h"
#include "storage/store_impl.h"

namespace binpick::storage {

using core::Result;
using internal::Exec;
using internal::Hex;
using internal::LabelColumn;
using internal::NowUtc;
using internal::ReadPose;
using internal::Statement;
using internal::Transaction;

// --- names -------------------------------------------------------------------------------

std::string_view LabelName(Label l) { return kLabelNames.Name(l); }
std::string_view OutcomeName(Outcome o) { return kOutcomeNames.Name(o); }
std::string_view SourceName(TrialSource s) { return kSourceNames.Name(s); }
std::optional<Label> ParseLabel(std::string_view s) { return kLabelNames.Parse(s); }
std::optional<Outcome> ParseOutcome(std::string_view s) { return kOutcomeNames.Parse(s); }
std::optional<TrialSource> ParseSource(std::string_view s) { return kSourceNames.Parse(s); }
Label LabelOf(Outcome o) {
  return o == Outcome::kSuccess   ? Label::kSuccess
         : o == Outcome::kFailure ? Label::kFailure
                                  : Label::kUnlabelled;
}

std::string_view TrialModeName(TrialMode m) { return kTrialModeNames.Name(m); }
std::string_view TrialStatusName(TrialStatus s) { return kTrialStatusNames.Name(s); }
std::optional<TrialMode> ParseTrialMode(std::string_view s) { return kTrialModeNames.Parse(s); }
std::optional<TrialStatus> ParseTrialStatus(std::string_view s) {
  return kTrialStatusNames.Parse(s);
}

namespace internal {

std::optional<core::CandidateFate> ParseFate(std::string_view s) {
  return core::ParseCandidateFate(s);
}

std::string NowUtc() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  const auto ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm tm{};
  gmtime_r(&t, &tm);
  std::ostringstream s;
  s << std::put_time(&tm, "%Y-%m-%dT%H:%M:%S") << "." << std::setw(3) << std::setfill('0') << ms
    << "Z";
  return s.str();
}

// poses bind and read as 7 columns: px py pz qw qx qy qz
void BindPose(Statement& s, int first, const core::Pose& X) {
  const Eigen::Quaterniond q(X.linear());
  const Eigen::Vector3d p = X.translation();
  s.Bind(first, p.x()).Bind(first + 1, p.y()).Bind(first + 2, p.z());
  s.Bind(first + 3, q.w()).Bind(first + 4, q.x()).Bind(first + 5, q.y()).Bind(first + 6, q.z());
}
void BindNullPose(Statement& s, int first) {
  for (int i = 0; i < 7; ++i) s.BindNull(first + i);
}
core::Pose ReadPose(const Statement& s, int first) {
  core::Pose X = core::Pose::Identity();
  X.linear() = Eigen::Quaterniond(s.Double(first + 3), s.Double(first + 4), s.Double(first + 5),
                                  s.Double(first + 6))
                   .normalized()
                   .toRotationMatrix();
  X.translation() = Eigen::Vector3d(s.Double(first), s.Double(first + 1), s.Double(first + 2));
  return X;
}

namespace {

std::vector<uint8_t> HistogramBlob(const std::vector<int>& h) {
  std::vector<uint8_t> out(h.size() * 4);
  for (std::size_t i = 0; i < h.size(); ++i) {
    const int32_t v = h[i];
    std::memcpy(&out[i * 4], &v, 4);
  }
  return out;
}
std::vector<int> HistogramFromBlob(const std::vector<uint8_t>& b) {
  std::vector<int> h(b.size() / 4);
  for (std::size_t i = 0; i < h.size(); ++i) {
    int32_t v = 0;
    std::memcpy(&v, &b[i * 4], 4);
    h[i] = v;
  }
  return h;
}

}  // namespace

// features bind and read as 5 columns: n sum_h sum_d histogram removed_as_target
void BindFeatures(Statement& s, int first, const std::optional<core::SweptVolumeFeatures>& f) {
  if (!f) {
    for (int i = 0; i < 5; ++i) s.BindNull(first + i);
    return;
  }
  s.Bind(first, f->n)
      .Bind(first + 1, f->sum_h)
      .Bind(first + 2, f->sum_d)
      .Bind(first + 3, HistogramBlob(f->histogram));
  s.Bind(first + 4, f->removed_as_target);
}
std::optional<core::SweptVolumeFeatures> ReadFeatures(const Statement& s, int first) {
  if (s.IsNull(first)) return std::nullopt;
  core::SweptVolumeFeatures f;
  f.n = static_cast<int>(s.Int(first));
  f.sum_h = s.Double(first + 1);
  f.sum_d = s.Double(first + 2);
  f.histogram = HistogramFromBlob(s.Blob(first + 3));
  f.removed_as_target = static_cast<int>(s.Int(first + 4));
  return f;
}

Label LabelColumn(const Statement& s, int col) {
  return ParseLabel(s.Text(col)).value_or(Label::kUnlabelled);
}

std::string Hex(const unsigned char* d, unsigned n) {
  std::ostringstream s;
  for (unsigned i = 0; i < n; ++i)
    s << std::hex << std::setw(2) << std::setfill('0') << static_cast<int>(d[i]);
  return s.str();
}

}  // namespace internal

std::string Sha256Hex(std::string_view bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int size = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest, &size, EVP_sha256(), nullptr) != 1) {
    throw std::runtime_error("OpenSSL could not compute SHA-256");
  }
  return Hex(digest, size);
}

std::string TrainingSetDigest(std::vector<TrainingItem> items) {
  std::sort(items.begin(), items.end(),
            [](const TrainingItem& a, const TrainingItem& b) { return a.trial_id < b.trial_id; });
  std::string text;
  for (const TrainingItem& t : items) {
    text += std::to_string(t.trial_id) + " " + std::to_string(t.label_version) + " " +
            std::string(LabelName(t.label)) + "\n";
  }
  return Sha256Hex(text);
}

Store::Store(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Store::~Store() = default;
const std::filesystem::path& Store::path() const { return impl_->path; }
core::FeatureLayout Store::layout() const { return impl_->layout; }

// --- parts, grippers, grasps ---------------------------------------------------------------

int64_t Store::AddPart(const std::string& name, const std::string& mesh_format,
                       std::span<const uint8_t> mesh, const std::string& units) {
  BINPICK_THROW_UNLESS(!name.empty(), "part name is empty");
  BINPICK_THROW_UNLESS(mesh_format == "stl" || mesh_format == "ply",
                       "mesh format must be stl or ply, got " << mesh_format);
  BINPICK_THROW_UNLESS(!mesh.empty(), "part " << name << " has an empty mesh");
  BINPICK_THROW_UNLESS(!FindPart(name), "a part named " << name << " exists already");
  auto s = impl_->Prepare(
      "INSERT INTO parts (name, units, mesh_format, mesh, created_at) VALUES (?, ?, ?, ?, ?)");
  s.Bind(1, name).Bind(2, units).Bind(3, mesh_format).Bind(4, mesh).Bind(5, NowUtc());
  s.Run();
  return impl_->raw()->LastInsertId();
}

std::optional<int64_t> Store::FindPart(const std::string& name) const {
  auto s = impl_->Prepare("SELECT id FROM parts WHERE name = ?");
  s.Bind(1, name);
  if (!s.Step()) return std::nullopt;
  return s.Int(0);
}

std::optional<std::string> Store::PartName(int64_t part_id) const {
  auto s = impl_->Prepare("SELECT name FROM parts WHERE id = ?");
  s.Bind(1, part_id);
  if (!s.Step()) return std::nullopt;
  return s.Text(0);
}

std::optional<std::pair<std::string, std::vector<uint8_t>>> Store::PartMesh(int64_t part_id) const {
  auto s = impl_->Prepare("SELECT mesh_format, mesh FROM parts WHERE id = ?");
  s.Bind(1, part_id);
  if (!s.Step()) return std::nullopt;
  return std::pair{s.Text(0), s.Blob(1)};
}

int64_t Store::AddGripper(const core::GripperModel& gripper) {
  gripper.Validate();
  auto s = impl_->Prepare("INSERT INTO grippers (name, model_json, created_at) VALUES (?, ?, ?)");
  s.Bind(1, gripper.name).Bind(2, core::GripperModelToJson(gripper)).Bind(3, NowUtc());
  s.Run();
  return impl_->raw()->LastInsertId();
}

std::optional<core::GripperModel> Store::LoadGripper(int64_t gripper_id) const {
  auto s = impl_->Prepare("SELECT model_json FROM grippers WHERE id = ?");
  s.Bind(1, gripper_id);
  if (!s.Step()) return std::nullopt;
  return core::ParseGripperModelJson(s.Text(0));
}

int64_t Store::AddCell(const core::CellInfo& cell) {
  cell.bin.Validate();
  cell.camera.Validate();
  cell.gripper.Validate();
  auto s = impl_->Prepare(
      "INSERT INTO cells (name, simulated, description, created_at) VALUES (?, ?, ?, ?)");
  s.Bind(1, cell.name)
      .Bind(2, static_cast<int64_t>(cell.simulated ? 1 : 0))
      .Bind(3, CellInfoToJson(cell))
      .Bind(4, NowUtc());
  s.Run();
  return impl_->raw()->LastInsertId();
}

std::optional<core::CellInfo> Store::LoadCell(int64_t cell_id) const {
  auto s = impl_->Prepare("SELECT description FROM cells WHERE id = ?");
  s.Bind(1, cell_id);
  if (!s.Step()) return std::nullopt;
  return ParseCellInfoJson(s.Text(0));
}

// Replaces the part's grasps inside the caller's transaction.
void Store::WriteGrasps(int64_t part_id, const std::vector<core::GraspRecord>& grasps) {
  auto del = impl_->Prepare("DELETE FROM grasps WHERE part_id = ?");
  del.Bind(1, part_id);
  del.Run();
  auto ins = impl_->Prepare(
      "INSERT INTO grasps (part_id, idx, px, py, pz, qw, qx, qy, qz, theta1, theta2, stability) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  for (std::size_t i = 0; i < grasps.size(); ++i) {
    const core::GraspRecord& g = grasps[i];
    BINPICK_THROW_UNLESS(g.finger_joint_angles.size() == 2,
                         "grasp " << i << " needs 2 finger joint angles");
    ins.Bind(1, part_id).Bind(2, static_cast<int64_t>(i));
    BindPose(ins, 3, g.X_OG);
    ins.Bind(10, g.finger_joint_angles[0]).Bind(11, g.finger_joint_angles[1]).Bind(12, g.stability);
    ins.Run();
  }
}

void Store::SetGraspDatabase(int64_t part_id, const std::vector<core::GraspRecord>& grasps) {
  BINPICK_THROW_UNLESS(PartMesh(part_id).has_value(), "no part with id " << part_id);
  Transaction tx(impl_->raw());
  if (impl_->dialect() == internal::Dialect::kPostgres) {
    // waits for any writer of a trial of the part (its foreign key holds the part's row)
    auto lock = impl_->Prepare("SELECT id FROM parts WHERE id = ? FOR UPDATE");
    lock.Bind(1, part_id);
    lock.Step();
  }
  {
    auto used = impl_->Prepare("SELECT count(*) FROM trials WHERE part_id = ?");
    used.Bind(1, part_id);
    used.Step();
    BINPICK_THROW_UNLESS(used.Int(0) == 0, "part " << part_id << " has " << used.Int(0)
                                                   << " trials: its grasp database stays as "
                                                      "they were picked with");
  }
  WriteGrasps(part_id, grasps);
  tx.Commit();
}

int64_t Store::EnsurePart(const std::string& name, const std::string& mesh_format,
                          std::span<const uint8_t> mesh,
                          const std::vector<core::GraspRecord>& grasps, const std::string& units,
                          const std::string& model_json) {
  BINPICK_THROW_UNLESS(!name.empty(), "part name is empty");
  BINPICK_THROW_UNLESS(mesh_format == "stl" || mesh_format == "ply",
                       "mesh format must be stl or ply, got " << mesh_format);
  BINPICK_THROW_UNLESS(!mesh.empty(), "part " << name << " has an empty mesh");
  const auto keep_model = [&](int64_t id) {
    if (model_json.empty()) return;
    auto set =
        impl_->Prepare("UPDATE parts SET model_json = ? WHERE id = ? AND model_json IS NULL");
    set.Bind(1, model_json).Bind(2, id);
    set.Run();
  };
  if (auto found = FindPart(name)) {
    keep_model(*found);
    return *found;
  }
  Transaction tx(impl_->raw());
  // A concurrent adder's uncommitted row makes PostgreSQL wait here for its commit; the
  // conflict then inserts nothing, and the SELECT below sees the committed row.
  auto ins = impl_->Prepare(
      "INSERT INTO parts (name, units, mesh_format, mesh, created_at) VALUES (?, ?, ?, ?, ?) "
      "ON CONFLICT (name) DO NOTHING RETURNING id");
  ins.Bind(1, name).Bind(2, units).Bind(3, mesh_format).Bind(4, mesh).Bind(5, NowUtc());
  const bool made = ins.Step();
  const std::optional<int64_t> id = made ? std::optional<int64_t>(ins.Int(0)) : std::nullopt;
  ins.Reset();
  if (id) {
    WriteGrasps(*id, grasps);
    keep_model(*id);
  }
  tx.Commit();
  if (id) return *id;
  const std::optional<int64_t> found = FindPart(name);
  BINPICK_DEMAND(found.has_value());  // the conflicting row is committed and stays
  keep_model(*found);
  return *found;
}

std::optional<std::string> Store::PartModelJson(int64_t part_id) const {
  auto s = impl_->Prepare("SELECT model_json FROM parts WHERE id = ?");
  s.Bind(1, part_id);
  if (!s.Step() || s.IsNull(0)) return std::nullopt;
  return s.Text(0);
}

std::vector<std::pair<int64_t, std::string>> Store::Parts() const {
  auto s = impl_->Prepare("SELECT id, name FROM parts ORDER BY id");
  std::vector<std::pair<int64_t, std::string>> parts;
  while (s.Step()) parts.emplace_back(s.Int(0), s.Text(1));
  return parts;
}

std::vector<core::GraspRecord> Store::LoadGraspDatabase(int64_t part_id) const {
  auto s = impl_->Prepare(
      "SELECT px, py, pz, qw, qx, qy, qz, theta1, theta2, stability FROM grasps WHERE part_id = ? "
      "ORDER BY idx");
  s.Bind(1, part_id);
  std::vector<core::GraspRecord> out;
  while (s.Step()) {
    core::GraspRecord g;
    g.X_OG = ReadPose(s, 0);
    g.finger_joint_angles = {s.Double(7), s.Double(8)};
    g.stability = s.Double(9);
    out.push_back(g);
  }
  return out;
}

// --- labels ----------------------------------------------------------------------------------

Result<LabelChange> Store::Relabel(int64_t trial_id, Label label, const std::string& by,
                                   const std::string& reason, std::optional<int> if_version) {
  Transaction tx(impl_->raw());
  int version = 0;
  const std::optional<Label> current = impl_->CurrentLabel(trial_id, &version);
  if (!current) return Result<LabelChange>::Error("no trial with id " + std::to_string(trial_id));
  if (if_version && *if_version != version) {
    const std::vector<LabelChange> history = History(trial_id);
    const std::string who = history.empty() ? "" : " by " + history.back().changed_by;
    return Result<LabelChange>::Error("conflict: trial " + std::to_string(trial_id) +
                                      " was relabelled" + who + " since version " +
                                      std::to_string(*if_version) + "; it is now '" +
                                      std::string(LabelName(*current)) + "' at version " +
                                      std::to_string(version) + ", and this change was not made");
  }
  LabelChange c = impl_->ApplyChange(trial_id, *current, version, label, by, reason, std::nullopt);
  tx.Commit();
  return Result<LabelChange>::Ok(std::move(c));
}

Result<LabelChange> Store::Undo(int64_t trial_id, const std::string& by) {
  using R = Result<LabelChange>;
  Transaction tx(impl_->raw());
  int version = 0;
  const std::optional<Label> current = impl_->CurrentLabel(trial_id, &version);
  if (!current) return R::Error("no trial with id " + std::to_string(trial_id));
  // the newest entry that is neither the ingest, nor undone, nor itself an undo
  auto s = impl_->Prepare(
      "SELECT id, old_label, version FROM label_changes WHERE trial_id = ? AND version > 0 AND "
      "undone_by IS NULL "
      "AND undoes IS NULL ORDER BY version DESC LIMIT 1");
  s.Bind(1, trial_id);
  if (!s.Step())
    return R::Error("trial " + std::to_string(trial_id) + " has no label change to undo");
  const int64_t target = s.Int(0);
  const Label restored = LabelColumn(s, 1);
  const int target_version = static_cast<int>(s.Int(2));
  s.Reset();
  LabelChange c = impl_->ApplyChange(trial_id, *current, version, restored, by,
                                     "undo of version " + std::to_string(target_version), target);
  auto mark = impl_->Prepare("UPDATE label_changes SET undone_by = ? WHERE id = ?");
  mark.Bind(1, c.id).Bind(2, target);
  mark.Run();
  tx.Commit();
  return R::Ok(std::move(c));
}

Result<LabelChange> Store::Redo(int64_t trial_id, const std::string& by) {
  using R = Result<LabelChange>;
  Transaction tx(impl_->raw());
  int version = 0;
  const std::optional<Label> current = impl_->CurrentLabel(trial_id, &version);
  if (!current) return R::Error("no trial with id " + std::to_string(trial_id));
  // the newest undo entry since the last plain relabel that no redo has reverted yet
  auto s = impl_->Prepare(
      "SELECT u.id, c.new_label, c.version FROM label_changes u JOIN label_changes c ON c.id = "
      "u.undoes "
      "WHERE u.trial_id = ?1 AND u.version > (SELECT coalesce(max(version), 0) FROM label_changes "
      "  WHERE trial_id = ?1 AND version > 0 AND undoes IS NULL AND redoes IS NULL) "
      "AND NOT EXISTS (SELECT 1 FROM label_changes r WHERE r.redoes = u.id) "
      "ORDER BY u.version DESC LIMIT 1");
  s.Bind(1, trial_id);
  if (!s.Step()) return R::Error("trial " + std::to_string(trial_id) + " has nothing to redo");
  const int64_t undo_entry = s.Int(0);
  const Label relabel = LabelColumn(s, 1);
  const int original_version = static_cast<int>(s.Int(2));
  s.Reset();
  LabelChange c =
      impl_->ApplyChange(trial_id, *current, version, relabel, by,
                         "redo of version " + std::to_string(original_version), std::nullopt);
  auto mark = impl_->Prepare("UPDATE label_changes SET redoes = ? WHERE id = ?");
  mark.Bind(1, undo_entry).Bind(2, c.id);
  mark.Run();
  c.redoes = undo_entry;
  tx.Commit();
  return R::Ok(std::move(c));
}

std::vector<LabelChange> Store::History(int64_t trial_id) const {
  auto s = impl_->Prepare(
      "SELECT id, version, old_label, new_label, changed_by, changed_at, reason, undoes, "
      "undone_by, redoes "
      "FROM label_changes "
      "WHERE trial_id = ? ORDER BY version");
  s.Bind(1, trial_id);
  std::vector<LabelChange> out;
  while (s.Step()) {
    LabelChange c;
    c.id = s.Int(0);
    c.trial_id = trial_id;
    c.version = static_cast<int>(s.Int(1));
    if (!s.IsNull(2)) c.old_label = LabelColumn(s, 2);
    c.new_label = LabelColumn(s, 3);
    c.changed_by = s.Text(4);
    c.changed_at = s.Text(5);
    c.reason = s.Text(6);
    c.undoes = s.OptInt(7);
    c.undone_by = s.OptInt(8);
    c.redoes = s.OptInt(9);
    out.push_back(std::move(c));
  }
  return out;
}

// --- models ----------------------------------------------------------------------------------

int64_t Store::AddModel(const ModelRecord& m, const std::vector<TrainingItem>& training_set) {
  BINPICK_THROW_UNLESS(!m.bytes.empty(), "model has no bytes");
  Transaction tx(impl_->raw());
  auto s = impl_->Prepare(
      "INSERT INTO models (kind, created_at, params_json, training_digest, training_size, cv_json, "
      "bytes, notes) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?)");
  s.Bind(1, core::ModelKindName(m.kind)).Bind(2, m.created_at.empty() ? NowUtc() : m.created_at);
  s.Bind(3, m.params_json)
      .Bind(4, TrainingSetDigest(training_set))
      .Bind(5, static_cast<int64_t>(training_set.size()));
  s.Bind(6, m.cv_json).Bind(7, m.bytes).Bind(8, m.notes);
  s.Run();
  const int64_t id = impl_->raw()->LastInsertId();
  auto t = impl_->Prepare(
      "INSERT INTO model_training_set (model_id, trial_id, label_version, label) VALUES (?, ?, ?, "
      "?)");
  for (const TrainingItem& item : training_set) {
    BINPICK_THROW_UNLESS(item.label != Label::kUnlabelled,
                         "trial " << item.trial_id << " is unlabelled; it cannot train");
    t.Bind(1, id).Bind(2, item.trial_id).Bind(3, item.label_version).Bind(4, LabelName(item.label));
    t.Run();
  }
  tx.Commit();
  return id;
}

namespace {

// The models' columns, the bytes last; ReadModel reads a row of them.
constexpr const char* kModelColumns =
    "SELECT id, kind, created_at, params_json, training_digest, training_size, cv_json, notes";

template <typename Statement>
ModelRecord ReadModel(Statement& s, bool with_bytes) {
  ModelRecord m;
  m.id = s.Int(0);
  m.kind = core::ParseModelKind(s.Text(1)).value_or(core::ModelKind::kLinearSvm);
  m.created_at = s.Text(2);
  m.params_json = s.Text(3);
  m.training_digest = s.Text(4);
  m.training_size = static_cast<int>(s.Int(5));
  m.cv_json = s.Text(6);
  m.notes = s.Text(7);
  if (with_bytes) m.bytes = s.Blob(8);
  return m;
}

}  // namespace

std::vector<ModelRecord> Store::ListModels(bool with_bytes) const {
  auto s = impl_->Prepare(std::string(kModelColumns) + (with_bytes ? ", bytes" : "") +
                          " FROM models ORDER BY id");
  std::vector<ModelRecord> out;
  while (s.Step()) out.push_back(ReadModel(s, with_bytes));
  return out;
}

std::optional<ModelRecord> Store::LoadModel(int64_t id) const {
  auto s = impl_->Prepare(std::string(kModelColumns) + ", bytes FROM models WHERE id = ?");
  s.Bind(1, id);
  if (!s.Step()) return std::nullopt;
  return ReadModel(s, true);
}

std::vector<TrainingItem> Store::TrainingSet(int64_t model_id) const {
  auto s = impl_->Prepare(
      "SELECT trial_id, label_version, label FROM model_training_set WHERE model_id = ? ORDER BY "
      "trial_id");
  s.Bind(1, model_id);
  std::vector<TrainingItem> out;
  while (s.Step()) out.push_back({s.Int(0), static_cast<int>(s.Int(1)), LabelColumn(s, 2)});
  return out;
}

void Store::AddPredictions(int64_t model_id,
                           const std::vector<std::pair<int64_t, core::Prediction>>& predictions) {
  Transaction tx(impl_->raw());
  auto s = impl_->Prepare(internal::kUpsertPrediction);
  const std::string now = NowUtc();
  for (const auto& [trial, p] : predictions) {
    s.Bind(1, model_id).Bind(2, trial).Bind(3, p.success ? 1 : 0).Bind(4, p.score).Bind(5, now);
    s.Run();
  }
  tx.Commit();
}

}  // namespace binpick::storage
