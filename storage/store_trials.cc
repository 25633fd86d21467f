#include <algorithm>
#include <cmath>
#include <cstring>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "storage/store_impl.h"

namespace binpick::storage {

using core::Result;
using internal::BindFeatures;
using internal::BindNullPose;
using internal::BindPose;
using internal::DbError;
using internal::LabelColumn;
using internal::NowUtc;
using internal::ParseFate;
using internal::ReadFeatures;
using internal::ReadPose;
using internal::Statement;
using internal::Transaction;

namespace {

// a pose's failed gates as one column: their names joined by commas ("" when it passed)
std::string JoinGates(const std::vector<std::string>& gates) {
  std::string out;
  for (const std::string& g : gates) out += (out.empty() ? "" : ",") + g;
  return out;
}
std::vector<std::string> SplitGates(const std::string& text) {
  std::vector<std::string> out;
  for (size_t from = 0; from < text.size();) {
    const size_t comma = std::min(text.find(',', from), text.size());
    out.push_back(text.substr(from, comma - from));
    from = comma + 1;
  }
  return out;
}

}  // namespace

// --- trials ----------------------------------------------------------------------------------

int64_t Store::AddTrial(const TrialRecord& t) { return AddTrials({t}).at(0); }

std::vector<int64_t> Store::AddTrials(const std::vector<TrialRecord>& trials) {
  // check everything before writing anything
  for (const TrialRecord& t : trials) impl_->CheckTrial(t);
  impl_->pending_grasps.clear();
  Transaction tx(impl_->raw());
  std::vector<int64_t> ids;
  ids.reserve(trials.size());
  for (const TrialRecord& t : trials) ids.push_back(impl_->WriteTrial(t));
  tx.Commit();
  impl_->GraspsCommitted();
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
    for (const std::string& gate : t.poses[i].rejected_by.value_or(std::vector<std::string>{})) {
      BINPICK_THROW_UNLESS(!gate.empty() && gate.find(',') == std::string::npos,
                           "pose " << i << " names a failed gate '" << gate
                                   << "': a gate's name is a word without commas");
    }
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
    BINPICK_THROW_UNLESS(c.part_index >= -1,
                         "contact part index " << c.part_index << " must be a pose index or -1");
  }
  const PickRecord& p = t.pick;
  BINPICK_THROW_UNLESS(!p.held_part || *p.held_part >= -1,
                       "held part " << *p.held_part << " must be a pose index or -1");
  BINPICK_THROW_UNLESS(
      !p.result || t.status == TrialStatus::kExecuted,
      "a pick result for a trial that was not executed (" << TrialStatusName(t.status) << ")");
  // the result is the cell's account of what happened: the simulator's truth where it judged
  const Outcome judged = t.true_outcome.value_or(t.outcome);
  BINPICK_THROW_UNLESS(
      !p.result || (*p.result == core::PickResult::kSuccess) == (judged == Outcome::kSuccess),
      "pick result " << core::PickResultName(*p.result) << " contradicts the "
                     << (t.true_outcome ? "true outcome " : "outcome ") << OutcomeName(judged));
  BINPICK_THROW_UNLESS(
      !t.true_outcome || t.status == TrialStatus::kExecuted,
      "a true outcome for a trial that was not executed (" << TrialStatusName(t.status) << ")");
  for (const std::optional<double>& v :
       {t.sensed.readings.opening_after_lift, t.sensed.readings.held_mass, t.sensed.margin}) {
    BINPICK_THROW_UNLESS(!v || std::isfinite(*v), "sensor reading " << *v << " is not finite");
  }
  BINPICK_THROW_UNLESS(!p.stop_phase || p.result == core::PickResult::kBlocked,
                       "a collision stop in the "
                           << (p.stop_phase ? core::PickPhaseName(*p.stop_phase) : "")
                           << " phase for a pick whose result is not blocked");
  BINPICK_THROW_UNLESS(!p.hand_force || (std::isfinite(*p.hand_force) && *p.hand_force >= 0),
                       "hand force " << *p.hand_force << " N must be finite and >= 0");
}

void Store::Impl::WriteSensorData(int64_t id, const TrialRecord& t) {
  if (!t.depth && t.cloud.empty()) return;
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
    sd.Bind(2, "cloud").Bind(3, EncodeCloud(t.cloud)).Bind(4, static_cast<int64_t>(t.cloud.size()));
    for (int i = 5; i <= 18; ++i) sd.BindNull(i);
  }
  sd.Run();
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
  } catch (const DbError& e) {
    if (e.constraint()) {
      throw std::invalid_argument(std::string("trial refers to an unknown part or gripper: ") +
                                  e.what());
    }
    throw;
  }
  const int64_t id = raw()->LastInsertId();

  WriteSensorData(id, t);
  auto segment = Prepare(
      "INSERT INTO segments (trial_id, idx, points, cx, cy, cz, ex, ey, ez, part_sized, indices) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  for (std::size_t i = 0; i < t.segments.size(); ++i) {
    const core::Segment& g = t.segments[i];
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
      "true_qw, true_qx, true_qy, true_qz, segment_idx, accepted, inlier_fraction, violations, "
      "outside, rejected_by) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, "
      "?, ?, ?, ?)");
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
    pose.Bind(22, p.violations).Bind(23, p.outside);
    if (p.rejected_by) {
      pose.Bind(24, JoinGates(*p.rejected_by));
    } else {
      pose.BindNull(24);
    }
    pose.Run();
  }
  WriteCandidates(id, t);
  auto contact = Prepare(
      "INSERT INTO contacts (trial_id, idx, finger, part_idx, phase, time, peak_force, "
      "part_moved, cell_part) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)");
  for (std::size_t i = 0; i < t.contacts.size(); ++i) {
    const ContactRecord& c = t.contacts[i];
    contact.Bind(1, id)
        .Bind(2, static_cast<int64_t>(i))
        .Bind(3, c.finger)
        .Bind(4, c.part_index)
        .Bind(5, c.phase)
        .Bind(6, c.time);
    contact.Bind(7, c.peak_force).Bind(8, c.part_moved).Bind(9, c.cell_part);
    contact.Run();
  }
  if (t.status == TrialStatus::kExecuted) WritePick(id, t);
  if (t.cell_id) {
    // checked here rather than by a foreign key, which SQLite could not add to trials
    auto known = Prepare("SELECT 1 FROM cells WHERE id = ?");
    known.Bind(1, *t.cell_id);
    if (!known.Step())
      throw std::invalid_argument("trial refers to an unknown cell " + std::to_string(*t.cell_id));
    auto cell = Prepare("UPDATE trials SET cell_id = ? WHERE id = ?");
    cell.Bind(1, *t.cell_id).Bind(2, id);
    cell.Run();
  }
  if (t.bin_id) {
    auto known = Prepare("SELECT 1 FROM bins WHERE id = ?");
    known.Bind(1, *t.bin_id);
    if (!known.Step())
      throw std::invalid_argument("trial refers to an unknown bin " + std::to_string(*t.bin_id));
    auto bin = Prepare("UPDATE trials SET bin_id = ? WHERE id = ?");
    bin.Bind(1, *t.bin_id).Bind(2, id);
    bin.Run();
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

void Store::Impl::WritePick(int64_t id, const TrialRecord& t) {
  PickRecord p = t.pick;
  if (!p.result && t.outcome == Outcome::kSuccess) {
    p.result = core::PickResult::kSuccess;  // a cell that says only "success" still says that
    p.cause = core::PickCause::kNone;
  }
  if (!p.result) p.cause = core::PickCause::kUnknown;
  if (p.cause_text.empty()) {
    p.cause_text = p.cause == core::PickCause::kNone ? "success" : "the cell reported no result";
  }
  auto s = Prepare(
      "UPDATE trials SET result = ?, cause = ?, cause_text = ?, target_push = ?, slip = ?, "
      "slip_angle = ?, lost_phase = ?, lost_slip = ?, held_part = ?, target_part = ?, "
      "cell_digest = ?, grasp_exact = ?, hand_force = ?, stop_phase = ?, approach_shortfall = ? "
      "WHERE id = ?");
  s.Bind(1, p.result ? core::PickResultName(*p.result) : std::string_view("unknown"))
      .Bind(2, core::PickCauseName(p.cause))
      .Bind(3, p.cause_text)
      .Bind(4, p.target_push)
      .Bind(5, p.slip)
      .Bind(6, p.slip_angle);
  if (p.lost_phase) {
    s.Bind(7, core::PickPhaseName(*p.lost_phase));
  } else {
    s.BindNull(7);
  }
  s.Bind(8, p.lost_slip).Bind(9, p.held_part).Bind(10, p.target_part);
  if (p.cell_digest.empty()) {
    s.BindNull(11);
  } else {
    s.Bind(11, p.cell_digest);
  }
  if (t.executed_grasp) {
    const core::Grasp& g = *t.executed_grasp;
    double v[14];
    const Eigen::Matrix3d R = g.X_WG.linear();
    std::memcpy(v, R.data(), 9 * sizeof(double));
    for (int k = 0; k < 3; ++k) v[9 + k] = g.X_WG.translation()[k];
    v[12] = g.preshape_opening;
    v[13] = g.grasp_opening;
    std::vector<uint8_t> bytes(sizeof v);
    std::memcpy(bytes.data(), v, sizeof v);
    s.Bind(12, std::span<const uint8_t>(bytes));
  } else {
    s.BindNull(12);
  }
  s.Bind(13, p.hand_force);
  if (p.stop_phase) {
    s.Bind(14, core::PickPhaseName(*p.stop_phase));
  } else {
    s.BindNull(14);
  }
  s.Bind(15, p.approach_shortfall);
  s.Bind(16, id);
  s.Run();
  auto sensed = Prepare(
      "UPDATE trials SET true_outcome = ?, outcome_sensor = ?, sensed_opening = ?, "
      "sensed_mass = ?, sensor_margin = ? WHERE id = ?");
  if (t.true_outcome) {
    sensed.Bind(1, OutcomeName(*t.true_outcome));
  } else {
    sensed.BindNull(1);
  }
  if (t.sensed.sensor) {
    sensed.Bind(2, core::kOutcomeSensorNames.Name(*t.sensed.sensor));
  } else {
    sensed.BindNull(2);
  }
  sensed.Bind(3, t.sensed.readings.opening_after_lift)
      .Bind(4, t.sensed.readings.held_mass)
      .Bind(5, t.sensed.margin)
      .Bind(6, id);
  sensed.Run();
}

void Store::Impl::ReadPick(int64_t id, TrialRecord& t) const {
  auto s = Prepare(
      "SELECT result, cause, cause_text, target_push, slip, slip_angle, lost_phase, lost_slip, "
      "held_part, target_part, cell_digest, grasp_exact, hand_force, stop_phase, "
      "approach_shortfall FROM trials "
      "WHERE id = ?");
  s.Bind(1, id);
  if (!s.Step()) return;
  PickRecord& p = t.pick;
  if (!s.IsNull(0)) p.result = core::ParsePickResult(s.TextView(0));
  if (!s.IsNull(1))
    p.cause = core::ParsePickCause(s.TextView(1)).value_or(core::PickCause::kUnknown);
  if (!s.IsNull(2)) p.cause_text = s.Text(2);
  p.target_push = s.OptDouble(3);
  p.slip = s.OptDouble(4);
  p.slip_angle = s.OptDouble(5);
  if (!s.IsNull(6)) p.lost_phase = core::ParsePickPhase(s.TextView(6));
  p.lost_slip = s.OptDouble(7);
  if (!s.IsNull(8)) p.held_part = static_cast<int>(s.Int(8));
  if (!s.IsNull(9)) p.target_part = static_cast<int>(s.Int(9));
  if (!s.IsNull(10)) p.cell_digest = s.Text(10);
  p.hand_force = s.OptDouble(12);
  if (!s.IsNull(13)) p.stop_phase = core::ParsePickPhase(s.TextView(13));
  p.approach_shortfall = s.OptDouble(14);
  auto sensed = Prepare(
      "SELECT true_outcome, outcome_sensor, sensed_opening, sensed_mass, sensor_margin FROM "
      "trials WHERE id = ?");
  sensed.Bind(1, id);
  if (sensed.Step()) {
    if (!sensed.IsNull(0)) t.true_outcome = ParseOutcome(sensed.TextView(0));
    if (!sensed.IsNull(1)) t.sensed.sensor = core::kOutcomeSensorNames.Parse(sensed.TextView(1));
    t.sensed.readings.opening_after_lift = sensed.OptDouble(2);
    t.sensed.readings.held_mass = sensed.OptDouble(3);
    t.sensed.margin = sensed.OptDouble(4);
  }
  if (!s.IsNull(11) && t.executed_grasp) {
    const std::vector<uint8_t> bytes = s.Blob(11);
    double v[14];
    if (bytes.size() == sizeof v) {
      std::memcpy(v, bytes.data(), sizeof v);
      Eigen::Matrix3d R;
      std::memcpy(R.data(), v, 9 * sizeof(double));
      t.executed_grasp->X_WG.linear() = R;
      t.executed_grasp->X_WG.translation() = Eigen::Vector3d(v[9], v[10], v[11]);
      t.executed_grasp->preshape_opening = v[12];
      t.executed_grasp->grasp_opening = v[13];
    }
  }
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
      auto&& decoded = std::move(*data).value();  // binds the value: no copy
      t.depth = std::move(decoded.depth);
      t.cloud = std::move(decoded.cloud);
    }
  }
  auto segment = impl_->Prepare(
      "SELECT cx, cy, cz, ex, ey, ez, part_sized, indices FROM segments WHERE trial_id = ? "
      "ORDER BY idx");
  segment.Bind(1, id);
  while (segment.Step()) {
    core::Segment g;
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
      "true_qx, true_qy, true_qz, segment_idx, accepted, inlier_fraction, violations, outside, "
      "rejected_by FROM part_poses WHERE trial_id = ? ORDER BY idx");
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
    if (!pose.IsNull(19)) p.violations = pose.Double(19);
    if (!pose.IsNull(20)) p.outside = pose.Double(20);
    if (!pose.IsNull(21)) p.rejected_by = SplitGates(pose.Text(21));
    t.poses.push_back(p);
  }
  impl_->ReadCandidates(id, t);
  auto contact = impl_->Prepare(
      "SELECT finger, part_idx, phase, time, peak_force, part_moved, cell_part FROM contacts "
      "WHERE trial_id = ? ORDER BY idx");
  contact.Bind(1, id);
  while (contact.Step()) {
    ContactRecord c;
    c.finger = static_cast<int>(contact.Int(0));
    c.part_index = static_cast<int>(contact.Int(1));
    c.phase = contact.Text(2);
    c.time = contact.Double(3);
    c.peak_force = contact.OptDouble(4);
    c.part_moved = contact.OptDouble(5);
    if (!contact.IsNull(6)) c.cell_part = static_cast<int>(contact.Int(6));
    t.contacts.push_back(std::move(c));
  }
  impl_->ReadPick(id, t);
  {
    auto cell = impl_->Prepare("SELECT cell_id, bin_id FROM trials WHERE id = ?");
    cell.Bind(1, id);
    if (cell.Step()) {
      t.cell_id = cell.OptInt(0);
      t.bin_id = cell.OptInt(1);
    }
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
  auto&& decoded = std::move(*data).value();  // binds the value: no copy
  if (decoded.depth) return R::Ok(core::DepthImageToCloud(*decoded.depth));
  return R::Ok(std::move(decoded.cloud));
}

std::vector<int64_t> Store::PileTrials(uint64_t pile_seed) const {
  auto s = impl_->Prepare("SELECT id FROM trials WHERE pile_seed = ? ORDER BY id");
  s.Bind(1, static_cast<int64_t>(pile_seed));
  std::vector<int64_t> out;
  while (s.Step()) out.push_back(s.Int(0));
  return out;
}

std::vector<int64_t> Store::TrialsWithStatus(TrialStatus status) const {
  auto s = impl_->Prepare("SELECT id FROM trials WHERE status = ? ORDER BY id");
  s.Bind(1, TrialStatusName(status));
  std::vector<int64_t> out;
  while (s.Step()) out.push_back(s.Int(0));
  return out;
}

std::vector<PickSummary> Store::ListPicks() const {
  auto s = impl_->Prepare(
      "SELECT t.id, t.source, t.source_detail, t.part_id, COALESCE(t.true_outcome, t.outcome), "
      "t.mode, t.result, t.cause, "
      "t.cause_text, p.px, p.py, p.pz, p.qw, p.qx, p.qy, p.qz, p.true_px, p.true_py, p.true_pz, "
      "p.true_qw, p.true_qx, p.true_qy, p.true_qz, t.outcome FROM trials t "
      "LEFT JOIN candidates c ON c.trial_id = t.id AND c.idx = t.chosen_candidate "
      "LEFT JOIN part_poses p ON p.trial_id = t.id AND p.idx = c.object_idx "
      "WHERE t.status = 'executed' ORDER BY t.id");
  std::vector<PickSummary> out;
  while (s.Step()) {
    PickSummary r;
    r.id = s.Int(0);
    r.source = ParseSource(s.TextView(1)).value_or(TrialSource::kImported);
    r.source_detail = s.Text(2);
    r.part_id = s.OptInt(3);
    r.outcome = ParseOutcome(s.TextView(4)).value_or(Outcome::kUnknown);
    if (!s.IsNull(5)) r.mode = ParseTrialMode(s.TextView(5));
    if (!s.IsNull(6)) r.result = core::ParsePickResult(s.TextView(6));
    if (!s.IsNull(7))
      r.cause = core::ParsePickCause(s.TextView(7)).value_or(core::PickCause::kUnknown);
    if (!s.IsNull(8)) r.cause_text = s.Text(8);
    if (!s.IsNull(9)) r.X_WO = ReadPose(s, 9);
    if (!s.IsNull(16)) r.X_WO_true = ReadPose(s, 16);
    r.reported = ParseOutcome(s.TextView(23)).value_or(Outcome::kUnknown);
    out.push_back(std::move(r));
  }
  return out;
}

std::map<int64_t, std::pair<SensorRecord, std::optional<double>>> Store::SensorRecords() const {
  auto s = impl_->Prepare(
      "SELECT id, outcome_sensor, sensed_opening, sensed_mass, sensor_margin, grasp_opening "
      "FROM trials WHERE status = 'executed' ORDER BY id");
  std::map<int64_t, std::pair<SensorRecord, std::optional<double>>> out;
  while (s.Step()) {
    SensorRecord r;
    if (!s.IsNull(1)) r.sensor = core::kOutcomeSensorNames.Parse(s.TextView(1));
    r.readings.opening_after_lift = s.OptDouble(2);
    r.readings.held_mass = s.OptDouble(3);
    r.margin = s.OptDouble(4);
    out.emplace_hint(out.end(), s.Int(0), std::pair{r, s.OptDouble(5)});
  }
  return out;
}

std::map<int64_t, Outcome> Store::TrueOutcomes() const {
  auto s = impl_->Prepare(
      "SELECT id, true_outcome FROM trials WHERE true_outcome IS NOT NULL ORDER BY id");
  std::map<int64_t, Outcome> out;
  while (s.Step())
    out.emplace_hint(out.end(), s.Int(0), ParseOutcome(s.TextView(1)).value_or(Outcome::kUnknown));
  return out;
}

int64_t Store::TrialCount() const {
  auto s = impl_->Prepare("SELECT count(*) FROM trials");
  s.Step();
  return s.Int(0);
}

Result<core::Unit> Store::CheckIntegrity() const {
  std::string problems;
  // PostgreSQL checks its pages and foreign keys itself; SQLite is asked
  if (impl_->dialect() == internal::Dialect::kSqlite) {
    auto check = impl_->Prepare("PRAGMA integrity_check");
    while (check.Step()) {
      if (check.Text(0) != "ok") problems += check.Text(0) + "; ";
    }
    auto fk = impl_->Prepare("PRAGMA foreign_key_check");
    while (fk.Step()) problems += "foreign key violation in " + fk.Text(0) + "; ";
  }
  auto counts = impl_->Prepare(
      "SELECT t.id FROM trials t WHERE "
      "t.pose_count != (SELECT count(*) FROM part_poses p WHERE p.trial_id = t.id) OR "
      "t.candidate_count != (SELECT count(*) FROM candidates c WHERE c.trial_id = t.id) + "
      "coalesce((SELECT packed FROM candidate_packs k WHERE k.trial_id = t.id), 0) OR "
      "t.contact_count != (SELECT count(*) FROM contacts k WHERE k.trial_id = t.id) OR "
      "NOT EXISTS (SELECT 1 FROM label_changes l WHERE l.trial_id = t.id AND l.version = 0)");
  while (counts.Step()) problems += "trial " + std::to_string(counts.Int(0)) + " is incomplete; ";
  problems += impl_->CheckPacks();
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
      "SELECT id, source, part_id, outcome, label, n IS NOT NULL, created_at, model_id, result, "
      "cause FROM trials INDEXED BY trials_listing "
      "WHERE (CAST(?1 AS TEXT) IS NULL OR label = ?1) AND (CAST(?2 AS TEXT) IS NULL OR outcome = "
      "?2) AND (CAST(?3 AS TEXT) IS NULL OR source = ?3) AND (CAST(?4 AS TEXT) IS NULL OR result = "
      "?4) AND (CAST(?5 AS TEXT) IS NULL OR cause = ?5) ORDER BY id");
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
  if (filter.result) {
    s.Bind(4, core::PickResultName(*filter.result));
  } else {
    s.BindNull(4);
  }
  if (filter.cause) {
    s.Bind(5, core::PickCauseName(*filter.cause));
  } else {
    s.BindNull(5);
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
    if (!s.IsNull(8)) r.result = core::ParsePickResult(s.TextView(8));
    if (!s.IsNull(9))
      r.cause = core::ParsePickCause(s.TextView(9)).value_or(core::PickCause::kUnknown);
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

}  // namespace binpick::storage
