// The simulated cell's benchmark (figures in docs/performance.md): complete trials (a new pile
// dropped and settled, a depth frame captured and turned into a cloud, one grasp executed to its
// outcome) with the time of each stage; then every near-vertical grasp of the database on an
// isolated part, to show what the physics does with clean grasps.
//   build/bench/binpick_sim_bench [TRIALS] [PART]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/grasp_planner.h"
#include "core/part_model.h"
#include "core/perception/segmentation.h"
#include "core/sim/simulated_cell.h"

namespace {

using namespace binpick;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

struct Stats {
  std::vector<double> v;
  void Add(double x) { v.push_back(x); }
  double Median() const {
    std::vector<double> s = v;
    std::sort(s.begin(), s.end());
    return s[s.size() / 2];
  }
  double Mean() const {
    double sum = 0;
    for (double x : v) sum += x;
    return sum / v.size();
  }
  double Max() const { return *std::max_element(v.begin(), v.end()); }
};

// the most stable database grasp on the highest part in the bin whose approach is within 45°
// of straight down
core::PickRequest ChooseGrasp(const sim::SimulatedCell& cell,
                              const std::vector<core::PlannedGrasp>& db) {
  const auto poses = cell.PartPoses();
  const auto in_bin = cell.PartsInBin();
  int top = -1;
  for (size_t i = 0; i < poses.size(); ++i) {
    if (in_bin[i] && (top < 0 || poses[i].translation().z() > poses[top].translation().z())) {
      top = static_cast<int>(i);
    }
  }
  core::PickRequest r;
  r.target = top;
  for (const core::PlannedGrasp& g : db) {  // sorted most stable first
    const core::Pose X_WG = poses[top] * g.record.X_OG;
    if (X_WG.linear().col(2).dot(-Eigen::Vector3d::UnitZ()) < std::cos(M_PI / 4)) continue;
    r.grasp.X_WG = X_WG;
    r.grasp.preshape_opening = cell.gripper().preshape_opening;
    r.grasp.grasp_opening = g.width;
    return r;
  }
  r.target = -1;
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  const int trials = argc > 1 ? std::atoi(argv[1]) : 20;
  const std::string part_name = argc > 2 ? argv[2] : "l_bracket";
  sim::CellConfig config;
  config.part = core::MakeBuiltInPart(part_name);
  core::Rng planner_rng(1);
  const auto db =
      core::PlanGrasps(config.part, config.gripper, core::GraspPlannerConfig{}, planner_rng);

  const auto t0 = Clock::now();
  auto made = sim::SimulatedCell::Create(config);
  if (!made) {
    std::fprintf(stderr, "%s\n", made.error().c_str());
    return 1;
  }
  auto cell = std::move(made).value();
  std::printf("cell model built in %.3f s (once per process)\n", Seconds(t0));

  Stats settle, capture, cloud, segment, part_sized, execute, total, settle_steps, execute_steps;
  core::SegmentationConfig seg_config;
  seg_config.box_inside = {{-config.bin.inner_x / 2, -config.bin.inner_y / 2, 0},
                           {config.bin.inner_x / 2, config.bin.inner_y / 2, 1}};
  {
    const core::Box b = config.part.mesh.Bounds();
    Eigen::Vector3d e = b.Size();
    std::sort(e.data(), e.data() + 3, std::greater<>());
    seg_config.part_extents = e;
  }
  int successes = 0, executed = 0;
  for (int i = 0; i < trials; ++i) {
    const auto start = Clock::now();
    if (auto pile = cell->NewPile(1000 + i); !pile) {
      std::fprintf(stderr, "pile %d: %s\n", i, pile.error().c_str());
      return 1;
    }
    const auto frame = cell->Capture();
    const auto c0 = Clock::now();
    const std::vector<Eigen::Vector3f> points = core::DepthImageToCloud(frame.value());
    const double cloud_s = Seconds(c0);
    const auto s0 = Clock::now();
    const std::vector<core::Segment> segments = core::SegmentCloud(points, seg_config);
    segment.Add(Seconds(s0));
    int sized = 0;
    for (const core::Segment& s : segments) sized += s.part_sized;
    part_sized.Add(sized);
    const core::PickRequest request = ChooseGrasp(*cell, db);
    if (request.target < 0) continue;
    const auto outcome = cell->Execute(request);
    if (!outcome) {
      std::fprintf(stderr, "pick %d: %s\n", i, outcome.error().c_str());
      return 1;
    }
    total.Add(Seconds(start) - segment.v.back());  // a trial of the cell alone
    ++executed;
    successes += outcome.value().success;
    settle.Add(cell->timings().settle);
    capture.Add(cell->timings().capture);
    cloud.Add(cloud_s);
    execute.Add(cell->timings().execute);
    settle_steps.Add(cell->timings().settle_steps);
    execute_steps.Add(cell->timings().execute_steps);
  }
  std::printf("\n%d complete trials of %s, 9 parts (seeds 1000..%d), one core:\n", executed,
              part_name.c_str(), 1000 + trials - 1);
  std::printf("  %-34s %9s %9s %9s\n", "stage", "median", "mean", "max");
  auto row = [](const char* what, const Stats& s, double scale, const char* unit) {
    std::printf("  %-34s %8.3f%s %8.3f%s %8.3f%s\n", what, s.Median() * scale, unit,
                s.Mean() * scale, unit, s.Max() * scale, unit);
  };
  row("drop and settle the pile", settle, 1, "s");
  row("capture (ray-cast depth frame)", capture, 1, "s");
  row("depth image to cloud", cloud, 1, "s");
  row("segmentation (not part of a trial)", segment, 1, "s");
  row("part-sized segments a pile", part_sized, 1, " ");
  row("execute the grasp (and tidy)", execute, 1, "s");
  row("whole trial", total, 1, "s");
  row("settle steps (1 ms each)", settle_steps, 1, " ");
  row("execute steps (1 ms each)", execute_steps, 1, " ");
  Stats per_step;
  for (size_t k = 0; k < execute.v.size(); ++k) {
    per_step.Add(execute.v[k] / execute_steps.v[k]);
  }
  row("execute time per step", per_step, 1e6, "us");
  std::printf("  picks that succeeded: %d of %d (top part, most stable near-vertical grasp)\n",
              successes, executed);
  std::printf("  peaks: %d contacts, %d constraint rows, %.0f KB of MuJoCo stack\n",
              cell->timings().peak_contacts, cell->timings().peak_constraints,
              cell->timings().peak_stack_bytes / 1024);

  // every near-vertical grasp on one part alone, resting as it falls from two orientations
  sim::CellConfig single = config;
  single.num_parts = 1;
  auto lone = std::move(sim::SimulatedCell::Create(single)).value();
  std::printf(
      "\nisolated %s, every database grasp within 45 deg of vertical whose fingers clear "
      "the floor:\n",
      part_name.c_str());
  const core::Box floor_box = single.bin.Pieces()[0];
  const core::TriangleMesh floor_mesh =
      core::Transformed(core::MakeBoxMesh(floor_box.Size()),
                        core::Pose(Eigen::Translation3d((floor_box.lo + floor_box.hi) / 2)));
  for (int orientation = 0; orientation < 2; ++orientation) {
    core::Pose X = core::Pose::Identity();
    X.translation() = Eigen::Vector3d(0, 0, 0.05);
    if (orientation == 1)
      X.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).matrix();
    if (!lone->SetPile({X}, 1, true)) return 1;
    const core::Pose rest = lone->PartPoses()[0];
    int tried = 0, held = 0;
    double worst_slip = 0;
    Stats slip;
    int floor_hits = 0;
    for (const core::PlannedGrasp& g : db) {
      const core::Pose X_WG = rest * g.record.X_OG;
      if (X_WG.linear().col(2).dot(-Eigen::Vector3d::UnitZ()) < std::cos(M_PI / 4)) continue;
      // a grasp whose fingers would go through the bin floor is not a clean grasp
      if (core::GripperCollidesWithMesh(single.gripper, X_WG, g.width, floor_mesh)) {
        ++floor_hits;
        continue;
      }
      lone->RestorePile();
      core::PickRequest r;
      r.grasp = {X_WG, single.gripper.preshape_opening, g.width};
      r.target = 0;
      const auto o = lone->Execute(r);
      if (!o) continue;
      ++tried;
      held += o.value().success;
      if (o.value().slip) {
        slip.Add(*o.value().slip);
        worst_slip = std::max(worst_slip, *o.value().slip);
      }
    }
    std::printf(
        "  resting pose %d (centre %.1f mm above the floor): %d of %d succeeded (%d more "
        "would hit the floor); slip median %.2f mm, max %.2f mm\n",
        orientation, rest.translation().z() * 1000, held, tried, floor_hits,
        slip.v.empty() ? 0.0 : slip.Median() * 1000, worst_slip * 1000);
  }
  return 0;
}
