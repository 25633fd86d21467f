// A trial's candidates in the store (docs/storage.md#candidates): the few that reached the
// discriminator, or that the part's grasps do not rebuild, as rows of `candidates`; the rest,
// thousands a trial, as one pack in `candidate_packs` (storage/candidate_pack.h).
#include <algorithm>
#include <cstring>
#include <map>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "storage/candidate_pack.h"
#include "storage/store_impl.h"

namespace binpick::storage {

using internal::BindFeatures;
using internal::BindPose;
using internal::CandidatePack;
using internal::PackedCandidate;
using internal::ParseFate;
using internal::ReadFeatures;
using internal::ReadPose;
using internal::Statement;

namespace {

// how far a packed candidate's rebuilt wrist pose may lie from the pose it was written with:
// each entry of its rotation, and its position [m] (the grasps table's X_OG is its file's to
// about 1e-16)
constexpr double kRebuildTolerance = 1e-12;

// the pose as the store reads it back (ReadPose of BindPose's columns)
core::Pose StoredPose(const core::Pose& X) {
  const Eigen::Quaterniond q(X.linear());
  core::Pose out = core::Pose::Identity();
  out.linear() = Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()).normalized().toRotationMatrix();
  out.translation() = X.translation();
  return out;
}

// the candidate's 26 columns from parameter `first` on
void BindCandidate(Statement& s, int first, int64_t trial_id, std::size_t i,
                   const CandidateRecord& c) {
  const int o = first - 1;
  s.Bind(o + 1, trial_id).Bind(o + 2, static_cast<int64_t>(i)).Bind(o + 3, c.object);
  s.Bind(o + 4, c.grasp);
  BindPose(s, o + 5, c.grasp_W.X_WG);
  s.Bind(o + 12, c.grasp_W.preshape_opening)
      .Bind(o + 13, c.grasp_W.grasp_opening)
      .Bind(o + 14, c.stability);
  s.Bind(o + 15, c.subset).Bind(o + 16, c.reachable ? 1 : 0);
  s.Bind(o + 17, core::CandidateFateName(c.fate));
  BindFeatures(s, o + 18, c.features);
  s.Bind(o + 23, c.model_id);
  if (c.prediction) {
    s.Bind(o + 24, c.prediction->success ? 1 : 0).Bind(o + 25, c.prediction->score);
  } else {
    s.BindNull(o + 24).BindNull(o + 25);
  }
  if (c.joints.empty()) {
    s.BindNull(o + 26);
  } else {
    std::vector<uint8_t> bytes(c.joints.size() * sizeof(double));
    std::memcpy(bytes.data(), c.joints.data(), bytes.size());
    s.Bind(o + 26, std::span<const uint8_t>(bytes));
  }
}

// INSERT INTO candidates of `rows` rows in one statement
std::string CandidateInsert(int rows) {
  std::string sql =
      "INSERT INTO candidates (trial_id, idx, object_idx, grasp_idx, px, py, pz, qw, qx, qy, qz, "
      "preshape, opening, stability, subset, reachable, fate, n, sum_h, sum_d, histogram, "
      "removed_as_target, model_id, predicted, score, joints) VALUES ";
  for (int r = 0; r < rows; ++r) {
    sql += r == 0 ? "(" : ", (";
    for (int k = 0; k < 26; ++k) sql += k == 0 ? "?" : ", ?";
    sql += ")";
  }
  return sql;
}

// Packs the candidates that carry nothing of their own beyond object, grasp, subset,
// reachability and fate, and whose wrist pose and stability the part's grasps rebuild;
// returns the indices of the others, which stay rows.
std::vector<std::size_t> Pack(const TrialRecord& t, const internal::PackGrasps& grasps,
                              CandidatePack& pack) {
  std::vector<std::size_t> rows;
  std::vector<core::Pose>& X_WO = pack.objects;
  for (const PartPoseRecord& p : t.poses) X_WO.push_back(p.X_WO);
  std::map<int, double> openings;
  bool have_preshape = false;
  for (std::size_t i = 0; i < t.candidates.size(); ++i) {
    const CandidateRecord& c = t.candidates[i];
    const auto packable = [&] {
      if (!grasps || c.features || c.prediction || c.model_id || !c.joints.empty() ||
          c.fate == core::CandidateFate::kChosen)
        return false;
      if (c.object < 0 || c.object >= static_cast<int>(X_WO.size()) || c.grasp < 0 ||
          c.grasp >= static_cast<int>(grasps->size()))
        return false;
      const std::optional<int64_t>& part = t.poses[static_cast<std::size_t>(c.object)].part_id;
      if (part && part != t.part_id) return false;
      const internal::PackGrasp& g = (*grasps)[static_cast<std::size_t>(c.grasp)];
      if (c.stability != g.stability) return false;
      if (have_preshape && c.grasp_W.preshape_opening != pack.preshape_opening) return false;
      if (auto o = openings.find(c.grasp);
          o != openings.end() && o->second != c.grasp_W.grasp_opening)
        return false;
      const core::Pose rebuilt = X_WO[static_cast<std::size_t>(c.object)] * g.X_OG;
      return (rebuilt.matrix() - c.grasp_W.X_WG.matrix()).cwiseAbs().maxCoeff() <=
             kRebuildTolerance;
    };
    if (!packable()) {
      rows.push_back(i);
      continue;
    }
    pack.preshape_opening = c.grasp_W.preshape_opening;
    have_preshape = true;
    openings.emplace(c.grasp, c.grasp_W.grasp_opening);
    pack.candidates.push_back(
        {static_cast<int>(i), c.object, c.grasp, c.subset, c.reachable, c.fate});
  }
  pack.openings.assign(openings.begin(), openings.end());
  return rows;
}

// the pack's candidates by fate, in the fates' order: {"unreachable": 12, ...}
nlohmann::ordered_json FateCounts(const CandidatePack& pack) {
  std::map<core::CandidateFate, int64_t> n;
  for (const PackedCandidate& c : pack.candidates) ++n[c.fate];
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  for (const auto& [fate, count] : n) j[std::string(core::CandidateFateName(fate))] = count;
  return j;
}

}  // namespace

Store::Impl::PackGrasps Store::Impl::PartGrasps(int64_t part_id, bool writing) const {
  if (auto it = grasp_cache.find(part_id); it != grasp_cache.end()) return it->second;
  if (auto it = pending_grasps.find(part_id); it != pending_grasps.end()) return it->second;
  auto s = Prepare(
      "SELECT px, py, pz, qw, qx, qy, qz, stability FROM grasps WHERE part_id = ? ORDER BY idx");
  s.Bind(1, part_id);
  auto grasps = std::make_shared<std::vector<internal::PackGrasp>>();
  while (s.Step()) grasps->push_back({ReadPose(s, 0), s.Double(7)});
  if (grasps->empty()) return nullptr;
  // a trial being read is committed, and so its part's grasps are for good; a trial being
  // written makes them so when its transaction commits
  (writing ? pending_grasps : grasp_cache).emplace(part_id, grasps);
  return grasps;
}

void Store::Impl::WriteCandidates(int64_t id, const TrialRecord& t) {
  CandidatePack pack;
  const std::vector<std::size_t> rows =
      Pack(t, t.part_id && pack_candidates ? PartGrasps(*t.part_id, true) : nullptr, pack);
  // the rows 32 a statement (a round trip each on PostgreSQL), the remainder one by one
  constexpr int kRows = 32;
  static const std::string kBatch = CandidateInsert(kRows);
  static const std::string kOne = CandidateInsert(1);
  std::size_t k = 0;
  if (rows.size() >= kRows) {
    auto batch = Prepare(kBatch);
    for (; k + kRows <= rows.size(); k += kRows) {
      for (int r = 0; r < kRows; ++r) {
        const std::size_t i = rows[k + static_cast<std::size_t>(r)];
        BindCandidate(batch, 1 + 26 * r, id, i, t.candidates[i]);
      }
      batch.Run();
    }
  }
  auto one = Prepare(kOne);
  for (; k < rows.size(); ++k) {
    BindCandidate(one, 1, id, rows[k], t.candidates[rows[k]]);
    one.Run();
  }
  if (pack.candidates.empty()) return;
  auto ins =
      Prepare("INSERT INTO candidate_packs (trial_id, packed, fates, data) VALUES (?, ?, ?, ?)");
  ins.Bind(1, id).Bind(2, static_cast<int64_t>(pack.candidates.size()));
  ins.Bind(3, FateCounts(pack).dump()).Bind(4, internal::EncodeCandidatePack(pack));
  ins.Run();
}

void Store::Impl::ReadCandidates(int64_t id, TrialRecord& t) const {
  const std::string where = "trial " + std::to_string(id) + ": ";
  std::vector<std::pair<int, CandidateRecord>> rows;
  auto cand = Prepare(
      "SELECT object_idx, grasp_idx, px, py, pz, qw, qx, qy, qz, preshape, opening, stability, "
      "subset, reachable, fate, n, sum_h, sum_d, histogram, removed_as_target, model_id, "
      "predicted, score, joints, idx FROM candidates WHERE trial_id = ? ORDER BY idx");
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
    rows.emplace_back(static_cast<int>(cand.Int(24)), std::move(c));
  }
  std::vector<PackedCandidate> packed;
  CandidatePack pack;
  {
    auto p = Prepare("SELECT data FROM candidate_packs WHERE trial_id = ?");
    p.Bind(1, id);
    if (p.Step()) {
      auto decoded = internal::DecodeCandidatePack(p.Blob(0));
      if (!decoded) throw std::runtime_error(where + decoded.error());
      pack = std::move(decoded).value();
    }
  }
  PackGrasps grasps;
  if (!pack.candidates.empty()) {
    if (t.part_id) grasps = PartGrasps(*t.part_id, false);
    if (!grasps) throw std::runtime_error(where + "packed candidates, but its part has no grasps");
  }
  t.candidates.clear();
  t.candidates.reserve(rows.size() + pack.candidates.size());
  std::size_t r = 0;
  std::size_t k = 0;
  while (r < rows.size() || k < pack.candidates.size()) {
    const int next = static_cast<int>(t.candidates.size());
    if (r < rows.size() && rows[r].first == next) {
      t.candidates.push_back(std::move(rows[r++].second));
      continue;
    }
    if (k == pack.candidates.size() || pack.candidates[k].index != next)
      throw std::runtime_error(where + "no candidate " + std::to_string(next));
    const PackedCandidate& p = pack.candidates[k++];
    if (p.grasp >= static_cast<int>(grasps->size())) {
      throw std::runtime_error(where + "packed candidate " + std::to_string(p.index) +
                               " names grasp " + std::to_string(p.grasp) + " of " +
                               std::to_string(grasps->size()));
    }
    const auto o =
        std::lower_bound(pack.openings.begin(), pack.openings.end(), p.grasp,
                         [](const std::pair<int, double>& e, int g) { return e.first < g; });
    if (o == pack.openings.end() || o->first != p.grasp) {
      throw std::runtime_error(where + "packed candidate " + std::to_string(p.index) +
                               " has no opening for grasp " + std::to_string(p.grasp));
    }
    const internal::PackGrasp& g = (*grasps)[static_cast<std::size_t>(p.grasp)];
    CandidateRecord c;
    c.object = p.object;
    c.grasp = p.grasp;
    // as a row would read it: the wrist pose through a unit quaternion
    c.grasp_W = core::Grasp{StoredPose(pack.objects[static_cast<std::size_t>(p.object)] * g.X_OG),
                            pack.preshape_opening, o->second};
    c.stability = g.stability;
    c.subset = p.subset;
    c.reachable = p.reachable;
    c.fate = p.fate;
    t.candidates.push_back(std::move(c));
  }
}

std::string Store::Impl::CheckPacks() const {
  std::string problems;
  auto s = Prepare(
      "SELECT k.trial_id, k.packed, k.data, t.candidate_count, k.fates FROM candidate_packs k "
      "JOIN trials t ON t.id = k.trial_id ORDER BY k.trial_id");
  while (s.Step()) {
    const std::string trial = "trial " + std::to_string(s.Int(0));
    auto pack = internal::DecodeCandidatePack(s.Blob(2));
    if (!pack) {
      problems += trial + ": " + pack.error() + "; ";
      continue;
    }
    const auto& c = pack.value().candidates;
    if (static_cast<int64_t>(c.size()) != s.Int(1)) {
      problems += trial + ": its pack holds " + std::to_string(c.size()) + " candidates, not " +
                  std::to_string(s.Int(1)) + "; ";
    } else if (!c.empty() && c.back().index >= s.Int(3)) {
      problems += trial + ": its pack names candidate " + std::to_string(c.back().index) + " of " +
                  std::to_string(s.Int(3)) + "; ";
    } else if (FateCounts(pack.value()).dump() != s.Text(4)) {
      problems += trial + ": its pack's fates are not " + s.Text(4) + "; ";
    }
  }
  return problems;
}

}  // namespace binpick::storage
