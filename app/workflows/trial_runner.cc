#include "app/workflows/trial_runner.h"

#include <algorithm>
#include <chrono>
#include <map>
#include <stdexcept>

#include "core/random.h"
#include "core/sim/cell_settings.h"

namespace binpick::app {

core::PipelineConfig SimPipelineConfig(const sim::SimulatedCell& cell,
                                       const std::vector<core::GraspRecord>& grasps,
                                       bool frame_perception) {
  return PipelineConfigFor(cell.Describe(), cell.config().part, grasps, frame_perception);
}

core::PipelineConfig PipelineConfigFor(const core::CellInfo& cell, const core::PartModel& part,
                                       const std::vector<core::GraspRecord>& grasps,
                                       bool frame_perception) {
  core::PipelineConfig p;
  p.part_mesh = part.mesh;
  p.grasps = grasps;
  p.gripper = cell.gripper;
  p.bin_mesh = cell.bin.Mesh();
  p.segmentation.box_inside = {{-cell.bin.inner_x / 2, -cell.bin.inner_y / 2, 0},
                               {cell.bin.inner_x / 2, cell.bin.inner_y / 2, 1}};
  Eigen::Vector3d e = part.mesh.Bounds().Size();
  std::sort(e.data(), e.data() + 3, std::greater<>());
  p.segmentation.part_extents = e;
  // the bin's inside up to its walls' top: no part can be through its floor or walls
  p.pose.container_W = p.segmentation.box_inside;
  p.pose.container_W->hi.z() = cell.bin.wall_height;
  p.pose.symmetry = part.Symmetry();
  p.pose.frame_ranking = frame_perception;
  return p;
}

PickTrialRunner::PickTrialRunner(core::RobotCell* cell, const core::PickingPipeline* pipeline,
                                 std::optional<int64_t> part_id, std::optional<int64_t> gripper_id,
                                 uint64_t seed, std::optional<int64_t> cell_id,
                                 const core::OutcomeSensorModel& sensor_model)
    : cell_(cell),
      pipeline_(pipeline),
      sensor_model_(sensor_model),
      part_id_(part_id),
      gripper_id_(gripper_id),
      cell_id_(cell_id),
      seed_(seed) {
  if (cell_ == nullptr || pipeline_ == nullptr) {
    throw std::invalid_argument("PickTrialRunner: no cell or no pipeline");
  }
  info_ = DescribeWithDigest(*cell_);
}

std::string CellDigest(const sim::CellConfig& config) {
  return storage::Sha256Hex(sim::CellDescription(config));
}

core::CellInfo DescribeWithDigest(const core::RobotCell& cell) {
  core::CellInfo info = cell.Describe();
  if (const auto* sim = dynamic_cast<const sim::SimulatedCell*>(&cell)) {
    if (info.digest.empty()) info.digest = CellDigest(sim->config());
    if (info.settings_json.empty()) info.settings_json = sim::CellSettingsJson(sim->config());
  }
  return info;
}

namespace {
bool BinEmpty(const core::RobotCell& cell) {
  const auto in_bin = cell.KnownPartsInBin();
  return in_bin && std::none_of(in_bin->begin(), in_bin->end(), [](bool b) { return b; });
}
}  // namespace

storage::PickRecord PickRecordOf(const core::PickOutcome& outcome, const storage::TrialRecord& r,
                                 const std::vector<int>& part_of_pose, int target,
                                 const core::PartSymmetry& symmetry) {
  auto pose_of = [&](int part) {
    for (size_t o = 0; o < part_of_pose.size(); ++o) {
      if (part >= 0 && part_of_pose[o] == part) return static_cast<int>(o);
    }
    return -1;
  };
  storage::PickRecord p;
  p.result = outcome.result;
  p.target_push = outcome.target_push;
  p.slip = outcome.slip;
  p.slip_angle = outcome.slip_angle;
  p.lost_phase = outcome.lost_phase;
  p.lost_slip = outcome.lost_slip;
  p.hand_force = outcome.peak_hand_force;
  p.stop_phase = outcome.stop_phase;
  p.approach_shortfall = outcome.approach_shortfall;
  if (outcome.held_part >= 0) p.held_part = pose_of(outcome.held_part);
  p.target_part = target;
  core::PickFacts facts;
  facts.result = outcome.result;
  if (r.chosen_candidate) {
    const storage::PartPoseRecord& pose = r.poses.at(
        static_cast<size_t>(r.candidates.at(static_cast<size_t>(*r.chosen_candidate)).object));
    if (pose.X_WO_true) facts.pose_error = core::ComparePoses(pose.X_WO, *pose.X_WO_true, symmetry);
  }
  for (core::FingerContact c : outcome.contacts) {
    c.part = pose_of(c.part);
    facts.contacts.push_back(c);
  }
  facts.target_push = outcome.target_push;
  facts.lost_phase = outcome.lost_phase;
  facts.lost_slip = outcome.lost_slip;
  facts.stop_phase = outcome.stop_phase;
  facts.peak_hand_force = outcome.peak_hand_force;
  facts.held_part = p.held_part.value_or(-1);
  const core::FirstCause cause = core::NameFirstCause(facts);
  p.cause = cause.cause;
  p.cause_text = cause.text;
  return p;
}

PickTrial PickTrialRunner::Next(const PickMode& mode) {
  using Clock = std::chrono::steady_clock;
  const auto started = Clock::now();
  std::optional<double> new_pile_seconds;
  if (!pile_seed_ || mode.fresh_pile || BinEmpty(*cell_)) {
    pile_seed_ = core::SplitMix64(seed_ + static_cast<uint64_t>(piles_++));
    pile_pick_ = 0;
    if (auto pile = cell_->NewPile(*pile_seed_); !pile) throw std::runtime_error(pile.error());
    new_pile_seconds = std::chrono::duration<double>(Clock::now() - started).count();
    failed_.reset();
    excluded_.clear();
    exclusions_ = 0;
    parts_at_drop_ = PartsInBin();
    perceived_.reset();
  }
  const auto capture_started = Clock::now();
  auto frame = cell_->Capture();
  if (!frame) throw std::runtime_error(frame.error());
  const double capture_seconds =
      std::chrono::duration<double>(Clock::now() - capture_started).count();
  // the simulator's ground truth (none from a real cell): every part's pose, each pixel's part
  const std::optional<core::CaptureTruth> truth = cell_->LastCaptureTruth();

  // on the same pile (clear, and collect's piles picked until empty), a grasp that failed on
  // a region the pick left as it was is not chosen again there
  const bool same_pile = mode.clear || !mode.fresh_pile;
  if (same_pile) UpdateExclusions(mode, frame.value());
  std::vector<core::Grasp> excluded;
  for (const FailedGrasp& f : excluded_) excluded.push_back(f.grasp_W);
  std::optional<core::PriorPerception> prior;
  if (mode.incremental && perceived_) {
    prior.emplace();
    prior->frame = &perceived_->frame;
    prior->segments = perceived_->segments;
    prior->estimates = perceived_->estimates;
  }
  const core::Decision d =
      pipeline_->Decide(frame.value(), mode.training, mode.training ? nullptr : mode.discriminator,
                        mode.rule, excluded, mode.near, prior ? &*prior : nullptr);
  if (mode.incremental) perceived_ = Perceived{frame.value(), d.segments, d.estimates};

  PickTrial trial;
  storage::TrialRecord& r = trial.record;
  r.source = info_.simulated ? storage::TrialSource::kSimulated : storage::TrialSource::kReal;
  r.source_detail =
      info_.name + ", " +
      (mode.training ? std::string("training mode")
       : mode.rule == core::ChoiceRule::kScore
           ? std::string("discriminator mode, choosing by score")
           : std::string("discriminator mode")) +
      (pipeline_->config().pose.frame_ranking
           ? "; frame perception: SegmentFrame, poses judged by the frame"
           : "; cloud perception: SegmentCloud, poses judged by their segment") +
      (mode.incremental ? "; incremental: poses kept or tracked from the pile's last frame" : "") +
      "; CVFH/CRH + ICP estimates, gated (docs/perception.md)";
  r.seed = *pile_seed_;
  r.pile_seed = *pile_seed_;
  r.pile_pick = pile_pick_++;
  r.part_id = part_id_;
  r.gripper_id = gripper_id_;
  r.cell_id = cell_id_;
  r.mode = mode.training ? storage::TrialMode::kTraining : storage::TrialMode::kDiscriminator;
  if (!mode.training) r.model_id = mode.model_id;
  r.depth = frame.value();
  r.timings = d.timings;
  // the cell's own stages, after the pipeline's
  r.timings.emplace_back("capture", capture_seconds);
  if (new_pile_seconds) r.timings.emplace_back("new pile", *new_pile_seconds);

  // ground truth of each segment: the part most of its points belong to (cloud order = the
  // frame's valid pixels in row order)
  const std::vector<int> pixel_of_point = core::CloudPixels(frame.value());
  std::vector<int> segment_part(d.segments.size(), -1);
  const bool labelled = truth && truth->pixel_part.size() == frame.value().depth.size();
  for (size_t s = 0; s < d.segments.size(); ++s) {
    core::Segment g = d.segments[s];
    std::sort(g.indices.begin(), g.indices.end());
    if (labelled) {
      segment_part[s] =
          core::MajorityLabel(g.indices, [&](int i) {
            return truth->pixel_part[static_cast<size_t>(pixel_of_point[static_cast<size_t>(i)])];
          }).value_or(-1);
    }
    r.segments.push_back(std::move(g));
  }
  std::vector<int> pose_part;  // the cell's part index of each pose (−1: none)
  for (const auto& [segment, estimate] : d.poses) {
    storage::PartPoseRecord p;
    p.part_id = part_id_;
    p.X_WO = estimate.X_WO;
    p.error = estimate.error;
    p.segment = segment;
    p.accepted = estimate.accepted;
    p.inlier_fraction = estimate.inlier_fraction;
    p.violations = estimate.violations;
    p.outside = estimate.outside;
    p.rejected_by.emplace();
    for (const std::string_view gate : core::FailedPoseGates(estimate, pipeline_->config().pose))
      p.rejected_by->emplace_back(gate);
    const int part = segment_part[static_cast<size_t>(segment)];
    if (part >= 0 && static_cast<size_t>(part) < truth->X_WO.size())
      p.X_WO_true = truth->X_WO[static_cast<size_t>(part)];
    pose_part.push_back(part >= 0 ? part : -1);
    r.poses.push_back(p);
  }
  r.candidates = CandidateRecords(d.candidates, d.selection.candidates, d.joints, mode.model_id);
  const auto decided = std::find_if(d.timings.begin(), d.timings.end(),
                                    [](const auto& st) { return st.first == "decide"; });
  const double decide_seconds = decided != d.timings.end() ? decided->second : 0.0;
  if (!d.chosen) {
    // the cell waits for the decision and captures once more
    r.timings.emplace_back("cycle", decide_seconds + kArmClass.capture);
    r.status = storage::TrialStatus::kNothingToPick;
    pile_seed_.reset();  // the pile is stuck for the pipeline: start a new one next time
    return trial;
  }
  const core::GraspCandidate& pick = d.candidates[static_cast<size_t>(*d.chosen)];
  r.chosen_candidate = *d.chosen;
  r.features = d.selection.candidates[static_cast<size_t>(*d.chosen)].features;
  if (const auto& p = d.selection.candidates[static_cast<size_t>(*d.chosen)].prediction;
      p && mode.model_id) {
    r.predictions.push_back({*mode.model_id, *p});
  }
  if (d.chosen_predicted_failure && mode.stop_on_predicted_failure) {
    r.timings.emplace_back("cycle", decide_seconds + kArmClass.capture);
    r.status = storage::TrialStatus::kSkipped;
    pile_seed_.reset();
    return trial;
  }
  r.executed_grasp = pick.grasp_W;
  const auto t = Clock::now();
  core::PickRequest request{pick.grasp_W, pose_part[static_cast<size_t>(pick.object)], {}};
  if (!d.joints.empty()) request.joints = d.joints[static_cast<size_t>(*d.chosen)];
  auto outcome = cell_->Execute(request);
  if (!outcome) throw std::runtime_error(outcome.error());
  r.timings.emplace_back("execute", std::chrono::duration<double>(Clock::now() - t).count());
  trial.executed = true;
  const core::PickOutcome& o = outcome.value();
  trial.success = o.success;
  const auto outcome_of = [](bool success) {
    return success ? storage::Outcome::kSuccess : storage::Outcome::kFailure;
  };
  if (info_.simulated) {
    // the simulator's judgement is kept apart; the label is what the sensor would report. Its
    // noise is drawn from the pile and the pick, so that a pick is labelled alike whoever runs it
    const uint64_t sensor_seed = core::SplitMix64(core::SplitMix64(*r.pile_seed) + *r.pile_pick);
    const core::SensedOutcome sensed =
        core::SenseOutcome(mode.outcome_sensor, o.readings, o.result == core::PickResult::kBlocked,
                           o.success, sensor_model_, sensor_seed);
    r.true_outcome = outcome_of(o.success);
    r.sensed = {sensed.sensor, sensed.readings, sensed.margin};
    trial.sensed_success = sensed.success;
  } else {
    // a real cell's verdict is its own, from readings it may send along
    trial.sensed_success = o.success;
    r.sensed.readings = o.readings;
    const core::OutcomeSensor kind =
        o.readings.held_mass ? core::OutcomeSensor::kWidthWeight : core::OutcomeSensor::kWidth;
    if (const auto judged = core::JudgeReadings(kind, o.readings, sensor_model_))
      r.sensed.margin = judged->margin;
  }
  r.outcome = outcome_of(trial.sensed_success);
  r.label = storage::LabelOf(r.outcome);
  if (o.path) {  // what a real arm would take: the cell acts on what its sensor read
    core::PickPath path = *o.path;
    path.empty_after_lift = !path.stopped && !trial.sensed_success;
    const core::CycleTime c = core::PickCycleTime(kArmClass, path);
    r.timings.emplace_back("arm approach", c.approach);
    r.timings.emplace_back("arm close", c.close);
    r.timings.emplace_back("arm lift", c.lift);
    r.timings.emplace_back("arm transfer", c.transfer);
    r.timings.emplace_back("arm back", c.back);
    r.timings.emplace_back("cycle", decide_seconds + c.total());
  }
  if (same_pile && !trial.sensed_success) failed_ = FailedGrasp{pick.grasp_W, frame.value()};
  r.contacts = ContactRecords(outcome.value().contacts, pose_part);
  r.pick = PickRecordOf(outcome.value(), r, pose_part, pose_part[static_cast<size_t>(pick.object)],
                        pipeline_->config().pose.symmetry);
  r.pick.cell_digest = info_.digest;
  return trial;
}

std::optional<int> PickTrialRunner::PartsInBin() const {
  const auto in_bin = cell_->KnownPartsInBin();
  if (!in_bin) return std::nullopt;
  return static_cast<int>(std::count(in_bin->begin(), in_bin->end(), true));
}

std::optional<int> PickTrialRunner::VisibleParts() const {
  const auto in_bin = cell_->KnownPartsInBin();
  const auto truth = cell_->LastCaptureTruth();
  if (!in_bin || !truth) return std::nullopt;
  std::map<int, int> pixels;
  for (const int part : truth->pixel_part) {
    if (part >= 0) ++pixels[part];
  }
  int visible = 0;
  for (const auto& [part, n] : pixels) {
    visible += static_cast<size_t>(part) < in_bin->size() && (*in_bin)[static_cast<size_t>(part)] &&
               n >= BinSummary::kVisiblePixels;
  }
  return visible;
}

// A failed pick is judged at the next capture: if the region around its grasp is as it was,
// the grasp is excluded; an exclusion whose region has changed since is lifted.
void PickTrialRunner::UpdateExclusions(const PickMode& mode, const core::DepthImage& frame) {
  const auto unchanged = [&](const FailedGrasp& f) {
    return core::RegionChange(f.frame, frame, f.grasp_W.X_WG.translation(), mode.pile_change)
               .fraction() <= mode.pile_change.max_changed_fraction;
  };
  std::erase_if(excluded_, [&](const FailedGrasp& f) { return !unchanged(f); });
  if (failed_ && unchanged(*failed_)) {
    excluded_.push_back(std::move(*failed_));
    ++exclusions_;
  }
  failed_.reset();
}

BinSummary PickTrialRunner::PickPile(int index, const PickMode& mode,
                                     const std::function<bool(PickTrial)>& sink) {
  BINPICK_DEMAND(index >= 0);
  BINPICK_DEMAND(!(mode.clear && mode.fresh_pile));
  piles_ = index;
  pile_seed_.reset();
  // a cell that does not say how many parts its piles hold: the paper's 9
  const int limit = kPicksPerPartLimit * (info_.num_parts > 0 ? info_.num_parts : 9);
  BinSummary bin;
  const auto finish = [&](core::BinEnd end, bool executed_last) {
    bin.end = end;
    bin.parts = parts_at_drop_;
    bin.parts_left = PartsInBin();
    bin.exclusions = exclusions_;
    // what is left as the camera sees it now
    if (mode.clear && executed_last && end != core::BinEnd::kEmpty && bin.parts_left) {
      if (auto again = cell_->Capture(); !again) throw std::runtime_error(again.error());
    }
    bin.parts_visible = end == core::BinEnd::kEmpty ? std::optional<int>(0) : VisibleParts();
    return bin;
  };
  for (int made = 1;; ++made) {
    PickTrial trial = Next(mode);
    const storage::TrialStatus status = trial.record.status;
    const bool executed = trial.executed;
    const bool excluded_all = std::any_of(
        trial.record.candidates.begin(), trial.record.candidates.end(),
        [](const storage::CandidateRecord& c) { return c.fate == core::CandidateFate::kExcluded; });
    if (!sink(std::move(trial))) return finish(core::BinEnd::kInterrupted, executed);
    if (mode.fresh_pile) return finish(core::BinEnd::kPickLimit, executed);
    if (BinEmpty(*cell_)) return finish(core::BinEnd::kEmpty, executed);
    // Next drops the pile (nothing to pick, skipped) by forgetting its seed
    if (status == storage::TrialStatus::kNothingToPick) {
      return finish(excluded_all ? core::BinEnd::kNeedsPerson : core::BinEnd::kNothingPickable,
                    false);
    }
    if (status == storage::TrialStatus::kSkipped) {
      return finish(core::BinEnd::kNothingPickable, false);
    }
    if (made >= limit) return finish(core::BinEnd::kPickLimit, executed);
  }
}

std::vector<storage::CandidateRecord> CandidateRecords(
    const std::vector<core::GraspCandidate>& candidates,
    const std::vector<core::CandidateEvaluation>& evaluations,
    const std::vector<std::vector<double>>& joints, std::optional<int64_t> model_id) {
  BINPICK_DEMAND(evaluations.size() == candidates.size());
  BINPICK_DEMAND(joints.empty() || joints.size() == candidates.size());
  std::vector<storage::CandidateRecord> out;
  out.reserve(candidates.size());
  for (size_t k = 0; k < candidates.size(); ++k) {
    const core::GraspCandidate& c = candidates[k];
    const core::CandidateEvaluation& e = evaluations[k];
    storage::CandidateRecord cr;
    cr.object = c.object;
    cr.grasp = c.grasp;
    cr.grasp_W = c.grasp_W;
    cr.stability = c.stability;
    cr.subset = e.subset;
    cr.fate = e.fate;
    cr.reachable = e.fate != core::CandidateFate::kUnreachable &&
                   e.fate != core::CandidateFate::kCollidesWithBox &&
                   e.fate != core::CandidateFate::kLaterSubset;
    cr.features = e.features;
    cr.prediction = e.prediction;
    if (e.prediction) cr.model_id = model_id;
    if (!joints.empty()) cr.joints = joints[k];
    out.push_back(std::move(cr));
  }
  return out;
}

std::vector<storage::ContactRecord> ContactRecords(const std::vector<core::FingerContact>& contacts,
                                                   const std::vector<int>& part_of_pose) {
  std::vector<storage::ContactRecord> out;
  for (const core::FingerContact& c : contacts) {
    int object = -1;  // a part not among the poses (hidden, or not estimated)
    for (size_t o = 0; o < part_of_pose.size(); ++o) {
      if (part_of_pose[o] == c.part) object = static_cast<int>(o);
    }
    storage::ContactRecord r;
    r.finger = c.finger;
    r.part_index = object;
    r.phase = std::string(core::PickPhaseName(c.phase));
    r.time = c.time;
    r.peak_force = c.peak_force;
    r.part_moved = c.part_moved;
    if (c.part >= 0) r.cell_part = c.part;
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace binpick::app
