#pragma once
/// @file
/// The store's private state and the column helpers its translation units share. Internal to
/// binpick_storage: nothing here is part of the store's interface.

#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "storage/codecs.h"
#include "storage/database.h"
#include "storage/store.h"

namespace binpick::storage {
namespace internal {

std::optional<core::CandidateFate> ParseFate(std::string_view s);
/// Now as ISO 8601 UTC with milliseconds.
std::string NowUtc();
/// Poses bind and read as 7 columns: px py pz qw qx qy qz.
void BindPose(Statement& s, int first, const core::Pose& X);
void BindNullPose(Statement& s, int first);
core::Pose ReadPose(const Statement& s, int first);
/// Features bind and read as 5 columns: n sum_h sum_d histogram removed_as_target.
void BindFeatures(Statement& s, int first, const std::optional<core::SweptVolumeFeatures>& f);
std::optional<core::SweptVolumeFeatures> ReadFeatures(const Statement& s, int first);
Label LabelColumn(const Statement& s, int col);
std::string Hex(const unsigned char* d, unsigned n);
/// Stores or replaces one prediction: model_id, trial_id, success, score, created_at.
inline constexpr const char* kUpsertPrediction =
    "INSERT INTO predictions (model_id, trial_id, success, score, created_at) VALUES "
    "(?, ?, ?, ?, ?) ON CONFLICT (model_id, trial_id) DO UPDATE SET success = excluded.success, "
    "score = excluded.score, created_at = excluded.created_at";

/// A part's grasp as the store reads it back, for packing and unpacking candidates.
struct PackGrasp {
  core::Pose X_OG;
  double stability = 0;
};
using PackGrasps = std::shared_ptr<const std::vector<PackGrasp>>;

}  // namespace internal

struct Store::Impl {
  std::filesystem::path path;  // as shown: a URL's password masked
  std::string location;        // as given to Open
  std::unique_ptr<internal::Connection> db;
  core::FeatureLayout layout;

  internal::Connection* raw() const { return db.get(); }
  internal::Dialect dialect() const { return db->dialect(); }
  // throws std::invalid_argument for an inconsistent trial; writes nothing
  void CheckTrial(const TrialRecord& t) const;
  // writes one checked trial; the caller holds the transaction
  int64_t WriteTrial(const TrialRecord& t);
  // the trial's depth image (as PNG) or imported cloud, when it has one
  void WriteSensorData(int64_t id, const TrialRecord& t);
  // the trial's candidates: those that never reached the discriminator and are rebuilt from
  // the part's grasps as one pack, the rest as rows (store_candidates.cc); the caller holds
  // the transaction
  void WriteCandidates(int64_t id, const TrialRecord& t);
  // the trial's candidates, rows and pack in index order, into t.candidates (t.poses read)
  void ReadCandidates(int64_t id, TrialRecord& t) const;
  // a pack's problems, for CheckIntegrity: "" when every pack decodes to its count and fits
  // its trial
  std::string CheckPacks() const;

  using PackGrasps = internal::PackGrasps;
  // a part's grasps as the store reads them back, for packing and unpacking candidates; read from
  // the grasps table; kept once a committed trial refers to the part, after which they cannot
  // change (SetGraspDatabase refuses)
  PackGrasps PartGrasps(int64_t part_id, bool writing) const;
  // the grasps of parts whose trials the current transaction wrote: kept once it commits
  void GraspsCommitted() const {
    for (auto& [part, grasps] : pending_grasps) grasp_cache.emplace(part, std::move(grasps));
    pending_grasps.clear();
  }
  // false: every candidate a row, as before schema 13 (BINPICK_STORE_CANDIDATE_ROWS=1)
  bool pack_candidates = true;
  mutable std::map<int64_t, PackGrasps> grasp_cache;
  mutable std::map<int64_t, PackGrasps> pending_grasps;
  // the pick columns of an executed trial (schema 4); the caller holds the transaction
  void WritePick(int64_t id, const TrialRecord& t);
  void ReadPick(int64_t id, TrialRecord& t) const;

  struct SensorData {
    std::optional<core::DepthImage> depth;
    std::vector<Eigen::Vector3f> cloud;
  };
  // the trial's sensor data decoded: nullopt when it has none, an error when it does not decode
  std::optional<core::Result<SensorData>> ReadSensorData(int64_t id) const {
    auto sd = Prepare(
        "SELECT kind, data, width, height, fx, fy, cx, cy, depth_unit, cam_px, cam_py, cam_pz, "
        "cam_qw, cam_qx, cam_qy, cam_qz FROM sensor_data WHERE trial_id = ?");
    sd.Bind(1, id);
    if (!sd.Step()) return std::nullopt;
    SensorData out;
    const std::string where = "trial " + std::to_string(id) + ": ";
    if (sd.TextView(0) == "cloud") {
      auto cloud = DecodeCloud(sd.Blob(1));
      if (!cloud) return core::Result<SensorData>::Error(where + cloud.error());
      out.cloud = std::move(cloud).value();
      return core::Result<SensorData>::Ok(std::move(out));
    }
    core::DepthImage d;
    d.camera = {static_cast<int>(sd.Int(2)),
                static_cast<int>(sd.Int(3)),
                sd.Double(4),
                sd.Double(5),
                sd.Double(6),
                sd.Double(7)};
    d.depth_unit = sd.Double(8);
    d.X_WC = internal::ReadPose(sd, 9);
    auto depth = DecodeDepthPng(sd.Blob(1), d.camera);
    if (!depth) return core::Result<SensorData>::Error(where + depth.error());
    d.depth = std::move(depth).value();
    out.depth = std::move(d);
    return core::Result<SensorData>::Ok(std::move(out));
  }
  // prepared statements, kept for reuse (declared after db: destroyed before it)
  mutable std::map<std::string, std::unique_ptr<internal::Statement>, std::less<>> statements;
  // the statement for `sql`, prepared once and reset for this use; valid until the next
  // Prepare of the same text, so no caller keeps two uses of one statement alive at once
  internal::Lease Prepare(std::string_view sql) const {
    auto it = statements.find(sql);
    if (it == statements.end()) {
      it =
          statements.emplace(std::string(sql), std::make_unique<internal::Statement>(db.get(), sql))
              .first;
    }
    return internal::Lease(*it->second);
  }

  // the trial's label and version; inside a write transaction the row stays locked until it
  // ends (SQLite's BEGIN IMMEDIATE locks the whole file; PostgreSQL locks the row), so two
  // writers relabelling one trial take turns and neither change is lost
  std::optional<Label> CurrentLabel(int64_t trial_id, int* version) const {
    auto s = Prepare(dialect() == internal::Dialect::kPostgres
                         ? "SELECT label, label_version FROM trials WHERE id = ? FOR UPDATE"
                         : "SELECT label, label_version FROM trials WHERE id = ?");
    s.Bind(1, trial_id);
    if (!s.Step()) return std::nullopt;
    if (version != nullptr) *version = static_cast<int>(s.Int(1));
    return internal::LabelColumn(s, 0);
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
    c.changed_at = internal::NowUtc();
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
    c.id = raw()->LastInsertId();
    auto upd = Prepare("UPDATE trials SET label = ?, label_version = ? WHERE id = ?");
    upd.Bind(1, LabelName(new_label)).Bind(2, c.version).Bind(3, trial_id);
    upd.Run();
    return c;
  }
};

}  // namespace binpick::storage
