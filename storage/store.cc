#include "storage/store.h"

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
#include "storage/codecs.h"
#include "storage/schema.h"
#include "storage/sqlite.h"

namespace binpick::storage {

using core::Result;
using internal::Exec;
using internal::SqliteError;
using internal::Statement;
using internal::Transaction;

// --- names -------------------------------------------------------------------------------

namespace {

// each enum's names, in one table that serves both directions
template <typename E>
using NameEntry = std::pair<E, std::string_view>;
constexpr NameEntry<Label> kLabelNames[] = {
    {Label::kSuccess, "success"}, {Label::kFailure, "failure"}, {Label::kUnlabelled, "unlabelled"}};
constexpr NameEntry<Outcome> kOutcomeNames[] = {
    {Outcome::kSuccess, "success"}, {Outcome::kFailure, "failure"}, {Outcome::kUnknown, "unknown"}};
constexpr NameEntry<TrialSource> kSourceNames[] = {{TrialSource::kSimulated, "simulated"},
                                                   {TrialSource::kReal, "real"},
                                                   {TrialSource::kImported, "imported"},
                                                   {TrialSource::kSynthetic, "synthetic"}};

template <typename E, std::size_t N>
std::string_view NameIn(const NameEntry<E> (&table)[N], E value) {
  for (const auto& [e, name] : table) {
    if (e == value) return name;
  }
  BINPICK_DEMAND(false);
  return {};
}
template <typename E, std::size_t N>
std::optional<E> ParseIn(const NameEntry<E> (&table)[N], std::string_view text) {
  for (const auto& [e, name] : table) {
    if (name == text) return e;
  }
  return std::nullopt;
}

}  // namespace

std::string_view LabelName(Label l) { return NameIn(kLabelNames, l); }
std::string_view OutcomeName(Outcome o) { return NameIn(kOutcomeNames, o); }
std::string_view SourceName(TrialSource s) { return NameIn(kSourceNames, s); }
std::optional<Label> ParseLabel(std::string_view s) { return ParseIn(kLabelNames, s); }
std::optional<Outcome> ParseOutcome(std::string_view s) { return ParseIn(kOutcomeNames, s); }
std::optional<TrialSource> ParseSource(std::string_view s) { return ParseIn(kSourceNames, s); }
Label LabelOf(Outcome o) {
  return o == Outcome::kSuccess   ? Label::kSuccess
         : o == Outcome::kFailure ? Label::kFailure
                                  : Label::kUnlabelled;
}

std::string_view TrialModeName(TrialMode m) {
  return m == TrialMode::kTraining ? "training" : "discriminator";
}
std::string_view TrialStatusName(TrialStatus s) {
  switch (s) {
    case TrialStatus::kExecuted:
      return "executed";
    case TrialStatus::kSkipped:
      return "skipped";
    case TrialStatus::kNothingToPick:
      return "nothing-to-pick";
  }
  return "executed";
}
std::optional<TrialMode> ParseTrialMode(std::string_view s) {
  for (auto m : {TrialMode::kTraining, TrialMode::kDiscriminator}) {
    if (TrialModeName(m) == s) return m;
  }
  return std::nullopt;
}
std::optional<TrialStatus> ParseTrialStatus(std::string_view s) {
  for (auto v : {TrialStatus::kExecuted, TrialStatus::kSkipped, TrialStatus::kNothingToPick}) {
    if (TrialStatusName(v) == s) return v;
  }
  return std::nullopt;
}

namespace {

std::optional<core::CandidateFate> ParseFate(std::string_view s) {
  for (auto f : {core::CandidateFate::kChosen, core::CandidateFate::kUnreachable,
                 core::CandidateFate::kCollidesWithBox, core::CandidateFate::kPredictedFailure,
                 core::CandidateFate::kLowerIndex, core::CandidateFate::kLaterSubset}) {
    if (core::CandidateFateName(f) == s) return f;
  }
  return std::nullopt;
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

}  // namespace

std::string TrainingSetDigest(std::vector<TrainingItem> items) {
  std::sort(items.begin(), items.end(),
            [](const TrainingItem& a, const TrainingItem& b) { return a.trial_id < b.trial_id; });
  std::string text;
  for (const TrainingItem& t : items) {
    text += std::to_string(t.trial_id) + " " + std::to_string(t.label_version) + " " +
            std::string(LabelName(t.label)) + "\n";
  }
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int size = 0;
  if (EVP_Digest(text.data(), text.size(), digest, &size, EVP_sha256(), nullptr) != 1) {
    throw std::runtime_error("OpenSSL could not compute SHA-256");
  }
  return Hex(digest, size);
}

// --- the store -----------------------------------------------------------------------------

struct Store::Impl {
  std::filesystem::path path;
  internal::DbHandle db;
  core::FeatureLayout layout;

  sqlite3* raw() const { return db.get(); }
  // throws std::invalid_argument for an inconsistent trial; writes nothing
  void CheckTrial(const TrialRecord& t) const;
  // writes one checked trial; the caller holds the transaction
  int64_t WriteTrial(const TrialRecord& t);

  struct SensorData {
    std::optional<core::DepthImage> depth;
    std::vector<Eigen::Vector3f> cloud;
  };
  // the trial's sensor data decoded: nullopt when it has none, an error when it does not decode
  std::optional<Result<SensorData>> ReadSensorData(int64_t id) const {
    auto sd = Prepare(
        "SELECT kind, data, width, height, fx, fy, cx, cy, depth_unit, cam_px, cam_py, cam_pz, "
        "cam_qw, cam_qx, cam_qy, cam_qz FROM sensor_data WHERE trial_id = ?");
    sd.Bind(1, id);
    if (!sd.Step()) return std::nullopt;
    SensorData out;
    const std::string where = "trial " + std::to_string(id) + ": ";
    if (sd.TextView(0) == "cloud") {
      auto cloud = DecodeCloud(sd.Blob(1));
      if (!cloud) return Result<SensorData>::Error(where + cloud.error());
      out.cloud = std::move(cloud).value();
      return Result<SensorData>::Ok(std::move(out));
    }
    core::DepthImage d;
    d.camera = {static_cast<int>(sd.Int(2)),
                static_cast<int>(sd.Int(3)),
                sd.Double(4),
                sd.Double(5),
                sd.Double(6),
                sd.Double(7)};
    d.depth_unit = sd.Double(8);
    d.X_WC = ReadPose(sd, 9);
    auto depth = DecodeDepthPng(sd.Blob(1), d.camera);
    if (!depth) return Result<SensorData>::Error(where + depth.error());
    d.depth = std::move(depth).value();
    out.depth = std::move(d);
    return Result<SensorData>::Ok(std::move(out));
  }
  // prepared statements, kept for reuse (declared after db: destroyed before it)
  mutable std::map<std::string, std::unique_ptr<Statement>, std::less<>> statements;
  // the statement for `sql`, prepared once and reset for this use; valid until the next
  // Prepare of the same text, so no caller keeps two uses of one statement alive at once
  internal::Lease Prepare(std::string_view sql) const {
    auto it = statements.find(sql);
    if (it == statements.end()) {
      it = statements.emplace(std::string(sql), std::make_unique<Statement>(db.get(), sql)).first;
    }
    return internal::Lease(*it->second);
  }

  std::optional<Label> CurrentLabel(int64_t trial_id, int* version) const {
    auto s = Prepare("SELECT label, label_version FROM trials WHERE id = ?");
    s.Bind(1, trial_id);
    if (!s.Step()) return std::nullopt;
    if (version != nullptr) *version = static_cast<int>(s.Int(1));
    return LabelColumn(s, 0);
  }

  // appends a history entry and sets the trial's label; returns the entry
  LabelChange ApplyChange(int64_t trial_id, Label old_label, int old_version, Label new_label,
                          const std::string& by, const std::string& reason,
                          std::optional<int64_t> undoes) {
    LabelChange c;
    c.trial_id = trial_id;
    c.version = old_version + 1;
    c.old_label = old_label;
    c.new_label = new_label;
    c.changed_by = by;
    c.changed_at = NowUtc();
    c.reason = reason;
    c.undoes = undoes;
    auto ins = Prepare(
        "INSERT INTO label_changes (trial_id, version, old_label, new_label, changed_by, "
        "changed_at, reason, undoes) "
        "VALUES (?, ?, ?, ?, ?, ?, ?, ?)");
    ins.Bind(1, trial_id)
        .Bind(2, c.version)
        .Bind(3, LabelName(old_label))
        .Bind(4, LabelName(new_label));
    ins.Bind(5, by).Bind(6, c.changed_at).Bind(7, reason).Bind(8, undoes);
    ins.Run();
    c.id = sqlite3_last_insert_rowid(raw());
    auto upd = Prepare("UPDATE trials SET label = ?, label_version = ? WHERE id = ?");
    upd.Bind(1, LabelName(new_label)).Bind(2, c.version).Bind(3, trial_id);
    upd.Run();
    return c;
  }
};

Store::Store(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Store::~Store() = default;
const std::filesystem::path& Store::path() const { return impl_->path; }
core::FeatureLayout Store::layout() const { return impl_->layout; }

Result<std::unique_ptr<Store>> Store::Open(const std::filesystem::path& path, Mode mode) {
  using R = Result<std::unique_ptr<Store>>;
  const std::string name = path.string();
  std::error_code ec;
  const bool exists = std::filesystem::exists(path, ec);
  if (!exists && mode == Mode::kOpenExisting)
    return R::Error("no such store: " + name + " (create one with 'binpick init')");
  if (exists && !std::filesystem::is_regular_file(path, ec))
    return R::Error(name + " is not a file");
  if (exists && std::filesystem::file_size(path, ec) > 0) {
    // refuse anything that is not SQLite before SQLite touches it
    char header[16] = {};
    std::ifstream in(path, std::ios::binary);
    in.read(header, sizeof(header));
    if (in.gcount() < 16 || std::memcmp(header, "SQLite format 3", 16) != 0) {
      return R::Error(name + " is not a binpick store (not a SQLite database)");
    }
  }
  sqlite3* raw = nullptr;
  // a Store is used from one thread at a time: no per-call mutex (SQLite's multi-thread mode)
  const int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX |
                    (mode == Mode::kCreate ? SQLITE_OPEN_CREATE : 0);
  const int rc = sqlite3_open_v2(name.c_str(), &raw, flags, nullptr);
  internal::DbHandle db(raw);
  if (rc != SQLITE_OK)
    return R::Error("cannot open store " + name + ": " +
                    (raw ? sqlite3_errmsg(raw) : sqlite3_errstr(rc)));
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  try {
    sqlite3_busy_timeout(db.get(), 5000);
    sqlite3_extended_result_codes(db.get(), 1);
    Exec(db.get(), "PRAGMA foreign_keys = ON");
    int version = 0;
    int app_id = 0;
    int objects = 0;
    {
      Statement v(db.get(), "PRAGMA user_version");
      v.Step();
      version = static_cast<int>(v.Int(0));
      Statement a(db.get(), "PRAGMA application_id");
      a.Step();
      app_id = static_cast<int>(a.Int(0));
      Statement o(db.get(), "SELECT count(*) FROM sqlite_schema");
      o.Step();
      objects = static_cast<int>(o.Int(0));
    }
    if (version > kSchemaVersion) {
      return R::Error(name + " has store schema version " + std::to_string(version) +
                      ", newer than this binpick reads (" + std::to_string(kSchemaVersion) +
                      "): use a newer binpick; the file was not changed");
    }
    if ((version > 0 || objects > 0) && app_id != internal::kApplicationId) {
      return R::Error(name + " is a SQLite database but not a binpick store");
    }
    if (version == 0 && mode == Mode::kOpenExisting)
      return R::Error(name + " is empty: create a store with 'binpick init'");
    Exec(db.get(), "PRAGMA journal_mode = WAL");
    Exec(db.get(), "PRAGMA synchronous = NORMAL");
    // reads through a memory map and a 64 MB page cache: listing 100,000 trials stays fast
    Exec(db.get(), "PRAGMA mmap_size = 268435456");
    Exec(db.get(), "PRAGMA cache_size = -65536");
    // forward migrations, each in its own transaction
    for (int v = version; v < kSchemaVersion; ++v) {
      Transaction tx(db.get());
      Exec(db.get(), internal::kMigrations[v]);
      if (v == 0) {
        Statement info(db.get(), "INSERT INTO store_info (key, value) VALUES (?, ?)");
        const core::FeatureConfig defaults;
        for (const auto& [k, val] : std::vector<std::pair<std::string, std::string>>{
                 {"created_at", NowUtc()},
                 {"created_by", "binpick 0.1.0"},
                 {"bins_y", std::to_string(defaults.bins_y)},
                 {"bins_z", std::to_string(defaults.bins_z)},
                 {"bin_width_y", std::to_string(defaults.bin_width_y)},
                 {"bin_width_z", std::to_string(defaults.bin_width_z)}}) {
          info.Bind(1, k).Bind(2, val);
          info.Run();
        }
        Exec(db.get(),
             ("PRAGMA application_id = " + std::to_string(internal::kApplicationId)).c_str());
      }
      Exec(db.get(), ("PRAGMA user_version = " + std::to_string(v + 1)).c_str());
      tx.Commit();
    }
    Statement info(db.get(), "SELECT key, value FROM store_info");
    while (info.Step()) {
      const std::string k = info.Text(0);
      const std::string val = info.Text(1);
      if (k == "bins_y") impl->layout.bins_y = std::stoi(val);
      if (k == "bins_z") impl->layout.bins_z = std::stoi(val);
      if (k == "bin_width_y") impl->layout.bin_width_y = std::stod(val);
      if (k == "bin_width_z") impl->layout.bin_width_z = std::stod(val);
    }
  } catch (const SqliteError& e) {
    return R::Error("cannot use store " + name + ": " + e.what());
  }
  impl->db = std::move(db);
  return R::Ok(std::unique_ptr<Store>(new Store(std::move(impl))));
}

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
  return sqlite3_last_insert_rowid(impl_->raw());
}

std::optional<int64_t> Store::FindPart(const std::string& name) const {
  auto s = impl_->Prepare("SELECT id FROM parts WHERE name = ?");
  s.Bind(1, name);
  if (!s.Step()) return std::nullopt;
  return s.Int(0);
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
  return sqlite3_last_insert_rowid(impl_->raw());
}

std::optional<core::GripperModel> Store::LoadGripper(int64_t gripper_id) const {
  auto s = impl_->Prepare("SELECT model_json FROM grippers WHERE id = ?");
  s.Bind(1, gripper_id);
  if (!s.Step()) return std::nullopt;
  return core::ParseGripperModelJson(s.Text(0));
}

void Store::SetGraspDatabase(int64_t part_id, const std::vector<core::GraspRecord>& grasps) {
  BINPICK_THROW_UNLESS(PartMesh(part_id).has_value(), "no part with id " << part_id);
  Transaction tx(impl_->raw());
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
  tx.Commit();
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

// --- trials ----------------------------------------------------------------------------------

int64_t Store::AddTrial(const TrialRecord& t) { return AddTrials({t}).at(0); }

std::vector<int64_t> Store::AddTrials(const std::vector<TrialRecord>& trials) {
  // check everything before writing anything
  for (const TrialRecord& t : trials) impl_->CheckTrial(t);
  Transaction tx(impl_->raw());
  std::vector<int64_t> ids;
  ids.reserve(trials.size());
  for (const TrialRecord& t : trials) ids.push_back(impl_->WriteTrial(t));
  tx.Commit();
  return ids;
}

void Store::Impl::CheckTrial(const TrialRecord& t) const {
  const int bins = layout.bins_y * layout.bins_z;
  auto check_features = [bins](const std::optional<core::SweptVolumeFeatures>& f,
                               const std::string& what) {
    BINPICK_THROW_UNLESS(!f || static_cast<int>(f->histogram.size()) == bins,
                         what << " has " << f->histogram.size()
                              << " histogram bins; the store's layout has " << bins);
  };
  check_features(t.features, "the trial's features");
  for (std::size_t i = 0; i < t.candidates.size(); ++i)
    check_features(t.candidates[i].features, "candidate " + std::to_string(i));
  BINPICK_THROW_UNLESS(
      !t.chosen_candidate ||
          (*t.chosen_candidate >= 0 && *t.chosen_candidate < static_cast<int>(t.candidates.size())),
      "chosen candidate " << t.chosen_candidate.value_or(-1) << " is outside the "
                          << t.candidates.size() << " candidates");
  if (t.depth) t.depth->Validate();
  for (std::size_t i = 0; i < t.segments.size(); ++i) {
    const std::vector<int>& idx = t.segments[i].indices;
    for (std::size_t k = 0; k < idx.size(); ++k) {
      BINPICK_THROW_UNLESS(idx[k] >= 0 && (k == 0 || idx[k] > idx[k - 1]),
                           "segment " << i << " point index " << idx[k] << " at " << k
                                      << " is negative or not increasing");
    }
  }
  for (std::size_t i = 0; i < t.poses.size(); ++i) {
    const auto& seg = t.poses[i].segment;
    BINPICK_THROW_UNLESS(
        !seg || (*seg >= 0 && *seg < static_cast<int>(t.segments.size())),
        "pose " << i << " names segment " << seg.value_or(-1) << " of " << t.segments.size());
  }
  for (const Eigen::Vector3f& p : t.cloud) {
    BINPICK_THROW_UNLESS(p.allFinite(), "the trial's cloud has a non-finite point");
  }
  for (const ContactRecord& c : t.contacts) {
    BINPICK_THROW_UNLESS(c.finger == 1 || c.finger == -1 || c.finger == 0,
                         "contact finger must be +1, -1 or 0 (the palm), got " << c.finger);
    BINPICK_THROW_UNLESS(
        c.phase == "approach" || c.phase == "closing" || c.phase == "lift" || c.phase == "transfer",
        "contact phase '" << c.phase << "' is not approach, closing, lift or transfer");
  }
}

int64_t Store::Impl::WriteTrial(const TrialRecord& t) {
  auto s = Prepare(
      "INSERT INTO trials (created_at, source, source_detail, seed, part_id, gripper_id, outcome, "
      "label, label_version, "
      "chosen_candidate, grasp_px, grasp_py, grasp_pz, grasp_qw, grasp_qx, grasp_qy, grasp_qz, "
      "grasp_preshape, "
      "grasp_opening, n, sum_h, sum_d, histogram, removed_as_target, pose_count, candidate_count, "
      "contact_count, mode, model_id, status, pile_seed, pile_pick, timings_json) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, 0, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, "
      "?, ?, ?, ?, ?, ?)");
  s.Bind(1, t.created_at.empty() ? NowUtc() : t.created_at)
      .Bind(2, SourceName(t.source))
      .Bind(3, t.source_detail);
  if (t.seed) {
    s.Bind(4, static_cast<int64_t>(*t.seed));
  } else {
    s.BindNull(4);
  }
  s.Bind(5, t.part_id)
      .Bind(6, t.gripper_id)
      .Bind(7, OutcomeName(t.outcome))
      .Bind(8, LabelName(t.label));
  s.Bind(9, t.chosen_candidate);
  if (t.executed_grasp) {
    BindPose(s, 10, t.executed_grasp->X_WG);
    s.Bind(17, t.executed_grasp->preshape_opening).Bind(18, t.executed_grasp->grasp_opening);
  } else {
    BindNullPose(s, 10);
    s.BindNull(17).BindNull(18);
  }
  BindFeatures(s, 19, t.features);
  s.Bind(24, static_cast<int64_t>(t.poses.size()))
      .Bind(25, static_cast<int64_t>(t.candidates.size()));
  s.Bind(26, static_cast<int64_t>(t.contacts.size()));
  if (t.mode) {
    s.Bind(27, TrialModeName(*t.mode));
  } else {
    s.BindNull(27);
  }
  s.Bind(28, t.model_id).Bind(29, TrialStatusName(t.status));
  if (t.pile_seed) {
    s.Bind(30, static_cast<int64_t>(*t.pile_seed));
  } else {
    s.BindNull(30);
  }
  s.Bind(31, t.pile_pick);
  if (t.timings.empty()) {
    s.BindNull(32);
  } else {
    nlohmann::ordered_json j = nlohmann::ordered_json::object();
    for (const auto& [stage, seconds] : t.timings) j[stage] = seconds;
    s.Bind(32, j.dump());
  }
  try {
    s.Run();
  } catch (const SqliteError& e) {
    if ((e.code() & 0xff) == SQLITE_CONSTRAINT) {
      throw std::invalid_argument(std::string("trial refers to an unknown part or gripper: ") +
                                  e.what());
    }
    throw;
  }
  const int64_t id = sqlite3_last_insert_rowid(raw());

  if (t.depth || !t.cloud.empty()) {
    auto sd = Prepare(
        "INSERT INTO sensor_data (trial_id, kind, data, points, width, height, fx, fy, cx, cy, "
        "depth_unit, cam_px, "
        "cam_py, cam_pz, cam_qw, cam_qx, cam_qy, cam_qz) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, "
        "?, ?, ?, ?, ?, ?, ?)");
    sd.Bind(1, id);
    if (t.depth) {
      const core::DepthImage& d = *t.depth;
      const auto png = EncodeDepthPng(d);
      const int64_t valid =
          std::count_if(d.depth.begin(), d.depth.end(), [](uint16_t v) { return v != 0; });
      sd.Bind(2, "depth_png")
          .Bind(3, png)
          .Bind(4, valid)
          .Bind(5, d.camera.width)
          .Bind(6, d.camera.height);
      sd.Bind(7, d.camera.fx)
          .Bind(8, d.camera.fy)
          .Bind(9, d.camera.cx)
          .Bind(10, d.camera.cy)
          .Bind(11, d.depth_unit);
      BindPose(sd, 12, d.X_WC);
    } else {
      sd.Bind(2, "cloud")
          .Bind(3, EncodeCloud(t.cloud))
          .Bind(4, static_cast<int64_t>(t.cloud.size()));
      for (int i = 5; i <= 18; ++i) sd.BindNull(i);
    }
    sd.Run();
  }
  auto segment = Prepare(
      "INSERT INTO segments (trial_id, idx, points, cx, cy, cz, ex, ey, ez, part_sized, indices) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  for (std::size_t i = 0; i < t.segments.size(); ++i) {
    const SegmentRecord& g = t.segments[i];
    segment.Bind(1, id)
        .Bind(2, static_cast<int64_t>(i))
        .Bind(3, static_cast<int64_t>(g.indices.size()));
    for (int k = 0; k < 3; ++k) segment.Bind(4 + k, g.centroid[k]).Bind(7 + k, g.extents[k]);
    segment.Bind(10, g.part_sized ? 1 : 0).Bind(11, EncodeIndices(g.indices));
    segment.Run();
  }
  auto pose = Prepare(
      "INSERT INTO part_poses (trial_id, idx, part_id, px, py, pz, qw, qx, qy, qz, error, true_px, "
      "true_py, true_pz, "
      "true_qw, true_qx, true_qy, true_qz, segment_idx, accepted, inlier_fraction) VALUES (?, ?, "
      "?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  for (std::size_t i = 0; i < t.poses.size(); ++i) {
    const PartPoseRecord& p = t.poses[i];
    pose.Bind(1, id).Bind(2, static_cast<int64_t>(i)).Bind(3, p.part_id);
    BindPose(pose, 4, p.X_WO);
    pose.Bind(11, p.error);
    if (p.X_WO_true) {
      BindPose(pose, 12, *p.X_WO_true);
    } else {
      BindNullPose(pose, 12);
    }
    pose.Bind(19, p.segment).Bind(20, p.accepted ? 1 : 0).Bind(21, p.inlier_fraction);
    pose.Run();
  }
  auto cand = Prepare(
      "INSERT INTO candidates (trial_id, idx, object_idx, grasp_idx, px, py, pz, qw, qx, qy, qz, "
      "preshape, opening, "
      "stability, subset, reachable, fate, n, sum_h, sum_d, histogram, removed_as_target, "
      "model_id, predicted, score, joints) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  for (std::size_t i = 0; i < t.candidates.size(); ++i) {
    const CandidateRecord& c = t.candidates[i];
    cand.Bind(1, id).Bind(2, static_cast<int64_t>(i)).Bind(3, c.object).Bind(4, c.grasp);
    BindPose(cand, 5, c.grasp_W.X_WG);
    cand.Bind(12, c.grasp_W.preshape_opening)
        .Bind(13, c.grasp_W.grasp_opening)
        .Bind(14, c.stability);
    cand.Bind(15, c.subset).Bind(16, c.reachable ? 1 : 0).Bind(17, core::CandidateFateName(c.fate));
    BindFeatures(cand, 18, c.features);
    cand.Bind(23, c.model_id);
    if (c.prediction) {
      cand.Bind(24, c.prediction->success ? 1 : 0).Bind(25, c.prediction->score);
    } else {
      cand.BindNull(24).BindNull(25);
    }
    if (c.joints.empty()) {
      cand.BindNull(26);
    } else {
      std::vector<uint8_t> bytes(c.joints.size() * sizeof(double));
      std::memcpy(bytes.data(), c.joints.data(), bytes.size());
      cand.Bind(26, std::span<const uint8_t>(bytes));
    }
    cand.Run();
  }
  auto contact = Prepare(
      "INSERT INTO contacts (trial_id, idx, finger, part_idx, phase, time) VALUES (?, ?, ?, ?, ?, "
      "?)");
  for (std::size_t i = 0; i < t.contacts.size(); ++i) {
    const ContactRecord& c = t.contacts[i];
    contact.Bind(1, id)
        .Bind(2, static_cast<int64_t>(i))
        .Bind(3, c.finger)
        .Bind(4, c.part_index)
        .Bind(5, c.phase)
        .Bind(6, c.time);
    contact.Run();
  }
  // the ingest label is version 0 of the history
  auto hist = Prepare(
      "INSERT INTO label_changes (trial_id, version, old_label, new_label, changed_by, changed_at, "
      "reason) "
      "VALUES (?, 0, NULL, ?, 'ingest', ?, 'label at ingest')");
  hist.Bind(1, id).Bind(2, LabelName(t.label)).Bind(3, NowUtc());
  hist.Run();
  return id;
}

std::optional<TrialRecord> Store::LoadTrial(int64_t id, bool sensor_data) const {
  auto s = impl_->Prepare(
      "SELECT created_at, source, source_detail, seed, part_id, gripper_id, outcome, label, "
      "label_version, "
      "chosen_candidate, grasp_px, grasp_py, grasp_pz, grasp_qw, grasp_qx, grasp_qy, grasp_qz, "
      "grasp_preshape, "
      "grasp_opening, n, sum_h, sum_d, histogram, removed_as_target, mode, model_id, status, "
      "pile_seed, pile_pick, timings_json FROM trials WHERE id = ?");
  s.Bind(1, id);
  if (!s.Step()) return std::nullopt;
  TrialRecord t;
  t.id = id;
  t.created_at = s.Text(0);
  t.source = ParseSource(s.Text(1)).value_or(TrialSource::kImported);
  t.source_detail = s.Text(2);
  if (!s.IsNull(3)) t.seed = static_cast<uint64_t>(s.Int(3));
  t.part_id = s.OptInt(4);
  t.gripper_id = s.OptInt(5);
  t.outcome = ParseOutcome(s.Text(6)).value_or(Outcome::kUnknown);
  t.label = LabelColumn(s, 7);
  t.label_version = static_cast<int>(s.Int(8));
  if (!s.IsNull(9)) t.chosen_candidate = static_cast<int>(s.Int(9));
  if (!s.IsNull(10)) t.executed_grasp = core::Grasp{ReadPose(s, 10), s.Double(17), s.Double(18)};
  t.features = ReadFeatures(s, 19);
  if (!s.IsNull(24)) t.mode = ParseTrialMode(s.Text(24));
  t.model_id = s.OptInt(25);
  t.status = ParseTrialStatus(s.Text(26)).value_or(TrialStatus::kExecuted);
  if (!s.IsNull(27)) t.pile_seed = static_cast<uint64_t>(s.Int(27));
  if (!s.IsNull(28)) t.pile_pick = static_cast<int>(s.Int(28));
  if (!s.IsNull(29)) {
    const auto j = nlohmann::ordered_json::parse(s.Text(29), nullptr, false);
    if (j.is_object()) {
      for (const auto& [stage, seconds] : j.items()) {
        if (seconds.is_number()) t.timings.emplace_back(stage, seconds.get<double>());
      }
    }
  }

  if (sensor_data) {
    if (auto data = impl_->ReadSensorData(id)) {
      if (!data->ok()) throw std::runtime_error(data->error());
      Impl::SensorData decoded = std::move(*data).value();
      t.depth = std::move(decoded.depth);
      t.cloud = std::move(decoded.cloud);
    }
  }
  auto segment = impl_->Prepare(
      "SELECT cx, cy, cz, ex, ey, ez, part_sized, indices FROM segments WHERE trial_id = ? "
      "ORDER BY idx");
  segment.Bind(1, id);
  while (segment.Step()) {
    SegmentRecord g;
    for (int k = 0; k < 3; ++k) {
      g.centroid[k] = segment.Double(k);
      g.extents[k] = segment.Double(3 + k);
    }
    g.part_sized = segment.Int(6) != 0;
    auto indices = DecodeIndices(segment.Blob(7));
    if (!indices) {
      throw std::runtime_error("trial " + std::to_string(id) + ": " + indices.error());
    }
    g.indices = std::move(indices).value();
    t.segments.push_back(std::move(g));
  }
  auto pose = impl_->Prepare(
      "SELECT part_id, px, py, pz, qw, qx, qy, qz, error, true_px, true_py, true_pz, true_qw, "
      "true_qx, true_qy, true_qz, segment_idx, accepted, inlier_fraction "
      "FROM part_poses WHERE trial_id = ? ORDER BY idx");
  pose.Bind(1, id);
  while (pose.Step()) {
    PartPoseRecord p;
    p.part_id = pose.OptInt(0);
    p.X_WO = ReadPose(pose, 1);
    p.error = pose.Double(8);
    if (!pose.IsNull(9)) p.X_WO_true = ReadPose(pose, 9);
    if (!pose.IsNull(16)) p.segment = static_cast<int>(pose.Int(16));
    p.accepted = pose.Int(17) != 0;
    if (!pose.IsNull(18)) p.inlier_fraction = pose.Double(18);
    t.poses.push_back(p);
  }
  auto cand = impl_->Prepare(
      "SELECT object_idx, grasp_idx, px, py, pz, qw, qx, qy, qz, preshape, opening, stability, "
      "subset, reachable, fate, "
      "n, sum_h, sum_d, histogram, removed_as_target, model_id, predicted, score, joints FROM "
      "candidates "
      "WHERE trial_id = ? "
      "ORDER BY idx");
  cand.Bind(1, id);
  while (cand.Step()) {
    CandidateRecord c;
    c.object = static_cast<int>(cand.Int(0));
    c.grasp = static_cast<int>(cand.Int(1));
    c.grasp_W = core::Grasp{ReadPose(cand, 2), cand.Double(9), cand.Double(10)};
    c.stability = cand.Double(11);
    c.subset = static_cast<int>(cand.Int(12));
    c.reachable = cand.Int(13) != 0;
    c.fate = ParseFate(cand.Text(14)).value_or(core::CandidateFate::kLaterSubset);
    c.features = ReadFeatures(cand, 15);
    c.model_id = cand.OptInt(20);
    if (!cand.IsNull(21)) c.prediction = core::Prediction{cand.Int(21) != 0, cand.Double(22)};
    if (!cand.IsNull(23)) {
      const std::vector<uint8_t> bytes = cand.Blob(23);
      c.joints.resize(bytes.size() / sizeof(double));
      std::memcpy(c.joints.data(), bytes.data(), c.joints.size() * sizeof(double));
    }
    t.candidates.push_back(std::move(c));
  }
  auto contact = impl_->Prepare(
      "SELECT finger, part_idx, phase, time FROM contacts WHERE trial_id = ? ORDER BY idx");
  contact.Bind(1, id);
  while (contact.Step()) {
    t.contacts.push_back({static_cast<int>(contact.Int(0)), static_cast<int>(contact.Int(1)),
                          contact.Text(2), contact.Double(3)});
  }
  auto pred = impl_->Prepare(
      "SELECT model_id, success, score FROM predictions WHERE trial_id = ? ORDER BY model_id");
  pred.Bind(1, id);
  while (pred.Step())
    t.predictions.push_back({pred.Int(0), core::Prediction{pred.Int(1) != 0, pred.Double(2)}});
  return t;
}

Result<std::vector<Eigen::Vector3f>> Store::LoadCloud(int64_t id) const {
  using R = Result<std::vector<Eigen::Vector3f>>;
  auto data = impl_->ReadSensorData(id);
  if (!data) {
    auto exists = impl_->Prepare("SELECT 1 FROM trials WHERE id = ?");
    exists.Bind(1, id);
    return R::Error(exists.Step() ? "trial " + std::to_string(id) + " has no sensor data"
                                  : "no trial with id " + std::to_string(id));
  }
  if (!data->ok()) return R::Error(data->error());
  Impl::SensorData decoded = std::move(*data).value();
  if (decoded.depth) return R::Ok(core::DepthImageToCloud(*decoded.depth));
  return R::Ok(std::move(decoded.cloud));
}

int64_t Store::TrialCount() const {
  auto s = impl_->Prepare("SELECT count(*) FROM trials");
  s.Step();
  return s.Int(0);
}

Result<core::Unit> Store::CheckIntegrity() const {
  std::string problems;
  auto check = impl_->Prepare("PRAGMA integrity_check");
  while (check.Step()) {
    if (check.Text(0) != "ok") problems += check.Text(0) + "; ";
  }
  auto fk = impl_->Prepare("PRAGMA foreign_key_check");
  while (fk.Step()) problems += "foreign key violation in " + fk.Text(0) + "; ";
  auto counts = impl_->Prepare(
      "SELECT t.id FROM trials t WHERE "
      "t.pose_count != (SELECT count(*) FROM part_poses p WHERE p.trial_id = t.id) OR "
      "t.candidate_count != (SELECT count(*) FROM candidates c WHERE c.trial_id = t.id) OR "
      "t.contact_count != (SELECT count(*) FROM contacts k WHERE k.trial_id = t.id) OR "
      "NOT EXISTS (SELECT 1 FROM label_changes l WHERE l.trial_id = t.id AND l.version = 0)");
  while (counts.Step()) problems += "trial " + std::to_string(counts.Int(0)) + " is incomplete; ";
  if (!problems.empty()) return Result<core::Unit>::Error(problems);
  return Result<core::Unit>::Ok({});
}

std::vector<std::pair<int64_t, core::Prediction>> Store::Predictions(int64_t model_id) const {
  auto p = impl_->Prepare(
      "SELECT trial_id, success, score FROM predictions WHERE model_id = ? ORDER BY trial_id");
  p.Bind(1, model_id);
  std::vector<std::pair<int64_t, core::Prediction>> out;
  while (p.Step()) out.emplace_back(p.Int(0), core::Prediction{p.Int(1) != 0, p.Double(2)});
  return out;
}

std::vector<TrialSummary> Store::ListTrials(const TrialFilter& filter) const {
  // the model whose predictions are reported: the filter's, or the newest
  std::optional<int64_t> model = filter.model_id;
  BINPICK_THROW_UNLESS(filter.with_predictions || !filter.predicted_success,
                       "filtering by prediction needs the predictions (with_predictions)");
  if (!model && (filter.with_predictions || filter.predicted_success)) {
    auto m = impl_->Prepare("SELECT max(id) FROM models");
    m.Step();
    model = m.OptInt(0);
  }
  BINPICK_THROW_UNLESS(!filter.predicted_success || model,
                       "filtering by prediction needs a model; the store has none");
  auto s = impl_->Prepare(
      "SELECT id, source, part_id, outcome, label, n IS NOT NULL, created_at, model_id FROM trials "
      "INDEXED BY "
      "trials_listing "
      "WHERE (?1 IS NULL OR label = ?1) AND (?2 IS NULL OR outcome = ?2) AND (?3 IS NULL OR source "
      "= ?3) ORDER BY id");
  if (filter.label) {
    s.Bind(1, LabelName(*filter.label));
  } else {
    s.BindNull(1);
  }
  if (filter.outcome) {
    s.Bind(2, OutcomeName(*filter.outcome));
  } else {
    s.BindNull(2);
  }
  if (filter.source) {
    s.Bind(3, SourceName(*filter.source));
  } else {
    s.BindNull(3);
  }
  std::vector<TrialSummary> rows;
  rows.reserve(static_cast<std::size_t>(TrialCount()));
  while (s.Step()) {
    TrialSummary r;
    r.id = s.Int(0);
    r.source = ParseSource(s.TextView(1)).value_or(TrialSource::kImported);
    r.part_id = s.OptInt(2);
    r.outcome = ParseOutcome(s.TextView(3)).value_or(Outcome::kUnknown);
    r.label = ParseLabel(s.TextView(4)).value_or(Label::kUnlabelled);
    r.has_features = s.Int(5) != 0;
    r.created_at = s.Text(6);
    r.chosen_by = s.OptInt(7);
    rows.push_back(r);
  }
  if (model && filter.with_predictions) {
    // both sides are in trial order: merge instead of a lookup per row
    std::size_t i = 0;
    for (const auto& [trial, prediction] : Predictions(*model)) {
      while (i < rows.size() && rows[i].id < trial) ++i;
      if (i == rows.size()) break;
      if (rows[i].id == trial) rows[i].prediction = prediction;
    }
  }
  if (filter.predicted_success) {
    std::erase_if(rows, [&](const TrialSummary& r) {
      return !r.prediction || r.prediction->success != *filter.predicted_success;
    });
  }
  return rows;
}

// --- labels ----------------------------------------------------------------------------------

Result<LabelChange> Store::Relabel(int64_t trial_id, Label label, const std::string& by,
                                   const std::string& reason) {
  Transaction tx(impl_->raw());
  int version = 0;
  const std::optional<Label> current = impl_->CurrentLabel(trial_id, &version);
  if (!current) return Result<LabelChange>::Error("no trial with id " + std::to_string(trial_id));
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
  const int64_t id = sqlite3_last_insert_rowid(impl_->raw());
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

std::vector<ModelRecord> Store::ListModels(bool with_bytes) const {
  auto s = impl_->Prepare(with_bytes ? "SELECT id, kind, created_at, params_json, training_digest, "
                                       "training_size, cv_json, notes, bytes "
                                       "FROM models ORDER BY id"
                                     : "SELECT id, kind, created_at, params_json, training_digest, "
                                       "training_size, cv_json, notes "
                                       "FROM models ORDER BY id");
  std::vector<ModelRecord> out;
  while (s.Step()) {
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
    out.push_back(std::move(m));
  }
  return out;
}

std::optional<ModelRecord> Store::LoadModel(int64_t id) const {
  for (ModelRecord& m : ListModels(true)) {
    if (m.id == id) return std::move(m);
  }
  return std::nullopt;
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
  auto s = impl_->Prepare(
      "INSERT OR REPLACE INTO predictions (model_id, trial_id, success, score, created_at) VALUES "
      "(?, ?, ?, ?, ?)");
  const std::string now = NowUtc();
  for (const auto& [trial, p] : predictions) {
    s.Bind(1, model_id).Bind(2, trial).Bind(3, p.success ? 1 : 0).Bind(4, p.score).Bind(5, now);
    s.Run();
  }
  tx.Commit();
}

}  // namespace binpick::storage
