#include "app/report/bop_export.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "app/workflows/assets.h"
#include "app/workflows/parallel.h"
#include "app/workflows/replay.h"
#include "core/depth_sensor.h"
#include "core/file_io.h"
#include "storage/codecs.h"

namespace binpick::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::ordered_json;

// A pixel rectangle [x, y, width, height]; (-1, -1, 0, 0) when empty, as BOP writes it.
struct Rect {
  int x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1;
  void Add(int x, int y) {
    x0 = std::min(x0, x);
    y0 = std::min(y0, y);
    x1 = std::max(x1, x);
    y1 = std::max(y1, y);
  }
  ordered_json Json() const {
    if (x1 < 0) return {-1, -1, 0, 0};
    return {x0, y0, x1 - x0 + 1, y1 - y0 + 1};
  }
};

// One part of a rebuilt frame, as scene_gt_info describes it.
struct Seen {
  core::Pose X_WO;
  int all = 0, valid = 0, visible = 0;
  Rect bbox_obj, bbox_visib;
};

// A trial's frame rebuilt in the simulator to its capture.
struct Rebuilt {
  int64_t id = 0;
  int64_t part = 0;
  core::DepthImage depth;
  std::vector<Seen> parts;                         // those in the bin
  std::string skipped;                             // why not, when it was not rebuilt
  std::vector<storage::PartPoseRecord> estimates;  // the trial's, as stored
  double pose_seconds = -1;                        // its pose stage's time [s]; -1: unknown
};

// The pile of a loaded capture rebuilt to it: on any thread (the store is not read here).
Rebuilt Rebuild(ReplaySetup& s) {
  Rebuilt r;
  const int64_t id = s.trial.id;
  r.id = id;
  if (auto started = StartReplay(s); !started) {
    r.skipped = started.error();
    return r;
  }
  // the sensor's noise follows the pile's captures: one before each earlier pick
  for (size_t k = 0; k < s.earlier.size(); ++k) (void)s.cell->Capture();
  const auto frame = s.cell->Capture();
  if (!frame || frame.value().depth != s.trial.depth->depth) {
    r.skipped =
        "trial " + std::to_string(id) + ": the rebuilt pile's frame differs from the stored one";
    return r;
  }
  r.part = *s.trial.part_id;
  r.depth = *s.trial.depth;
  r.estimates = s.trial.poses;
  for (const auto& [stage, t] : s.trial.timings) {
    if (stage == "pose") r.pose_seconds = t;
  }
  const auto& config = s.cell->config();
  const auto& object = s.cell->last_frame().object;
  const std::vector<core::Pose> poses = s.cell->PartPoses();
  const std::vector<bool> in_bin = s.cell->PartsInBin();
  const int w = r.depth.camera.width;
  for (size_t i = 0; i < poses.size(); ++i) {
    if (!in_bin[i]) continue;
    Seen p;
    p.X_WO = poses[i];
    // the part alone, noiseless, through the same camera: its whole footprint
    const core::PlacedMesh alone{&config.part.mesh, poses[i], 0};
    const core::DepthFrame f = core::RenderDepth(config.sensor, config.X_WC, {&alone, 1}, nullptr);
    for (size_t px = 0; px < f.object.size(); ++px) {
      const int x = static_cast<int>(px) % w, y = static_cast<int>(px) / w;
      if (f.object[px] == 0) {
        ++p.all;
        p.bbox_obj.Add(x, y);
        p.valid += r.depth.depth[px] > 0;
      }
      if (object[px] == static_cast<int32_t>(i)) {
        ++p.visible;
        p.bbox_visib.Add(x, y);
      }
    }
    r.parts.push_back(p);
  }
  return r;
}

ordered_json Flat(const Eigen::Matrix3d& R) {
  ordered_json a = ordered_json::array();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) a.push_back(R(i, j));
  return a;
}
ordered_json Millimetres(const Eigen::Vector3d& t) {
  return {t.x() * 1e3, t.y() * 1e3, t.z() * 1e3};
}

void Write(const fs::path& path, const std::string& text) {
  if (auto w = core::WriteTextFileAtomic(path, text); !w) throw std::runtime_error(w.error());
}

// models/obj_NNNNNN.ply (ASCII, mm) and its entry of models_info.json.
ordered_json WriteModel(const core::PartModel& part, const fs::path& file) {
  const auto& m = part.mesh;
  std::ostringstream ply;
  ply << "ply\nformat ascii 1.0\ncomment binpick part " << part.name
      << ", millimetres\nelement vertex " << m.vertices.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nelement face " << m.faces.size()
      << "\nproperty list uchar int vertex_indices\nend_header\n";
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const auto& v : m.vertices) {
    ply << v.x() * 1e3 << " " << v.y() * 1e3 << " " << v.z() * 1e3 << "\n";
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  for (const auto& f : m.faces) ply << "3 " << f[0] << " " << f[1] << " " << f[2] << "\n";
  Write(file, ply.str());
  double diameter = 0;  // the largest distance between two vertices
  for (size_t i = 0; i < m.vertices.size(); ++i)
    for (size_t j = i + 1; j < m.vertices.size(); ++j)
      diameter = std::max(diameter, (m.vertices[i] - m.vertices[j]).squaredNorm());
  ordered_json info = {{"diameter", std::sqrt(diameter) * 1e3},
                       {"min_x", lo.x() * 1e3},
                       {"min_y", lo.y() * 1e3},
                       {"min_z", lo.z() * 1e3},
                       {"size_x", (hi - lo).x() * 1e3},
                       {"size_y", (hi - lo).y() * 1e3},
                       {"size_z", (hi - lo).z() * 1e3}};
  if (part.symmetry_axis) {
    const Eigen::Vector3d a = part.symmetry_axis->normalized();
    info["symmetries_continuous"] = {{{"axis", {a.x(), a.y(), a.z()}}, {"offset", {0, 0, 0}}}};
    if (part.symmetry_flip) {
      // a half turn about an axis through O perpendicular to the symmetry axis
      const Eigen::Vector3d n = a.unitOrthogonal();
      const Eigen::Matrix3d R = Eigen::AngleAxisd(M_PI, n).toRotationMatrix();
      ordered_json T = ordered_json::array();
      for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
          T.push_back(i < 3 && j < 3 ? R(i, j) : (i == 3 && j == 3 ? 1.0 : 0.0));
      info["symmetries_discrete"] = {T};
    }
  }
  return info;
}

}  // namespace

BopExportReport ExportBop(const storage::Store& store, const std::vector<int64_t>& trial_ids,
                          const fs::path& dir, int workers, const RunControl& control) {
  if (trial_ids.empty()) throw std::invalid_argument("no trials to export to " + dir.string());
  for (int64_t id : trial_ids) {
    if (!store.LoadTrial(id, false))
      throw std::invalid_argument("no trial " + std::to_string(id) + " in " +
                                  store.path().string());
  }
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_empty(dir, ec))
    throw std::invalid_argument(dir.string() + " exists and is not empty; give a new folder");
  // the store is read on this thread; the piles are rebuilt on `workers`
  std::vector<Rebuilt> frames(trial_ids.size());
  std::vector<std::optional<ReplaySetup>> setups(trial_ids.size());
  for (size_t i = 0; i < trial_ids.size(); ++i) {
    frames[i].id = trial_ids[i];
    auto setup = LoadCapture(store, trial_ids[i]);
    if (!setup) {
      frames[i].skipped = setup.error();
    } else if (!setup.value().trial.depth || !setup.value().trial.part_id) {
      frames[i].skipped = "trial " + std::to_string(trial_ids[i]) + " has no depth frame or part";
    } else {
      setups[i] = std::move(setup).value();
    }
  }
  ForEachInParallel(
      trial_ids.size(), workers,
      [&](size_t i) {
        if (control.cancelled()) throw std::runtime_error("export cancelled");
        if (setups[i]) frames[i] = Rebuild(*setups[i]);
        setups[i].reset();
      },
      control.progress);
  BopExportReport report;
  for (const auto& f : frames) {
    if (!f.skipped.empty()) report.skipped.push_back(f.skipped);
  }
  if (report.skipped.size() == frames.size())
    throw std::runtime_error("no trial rebuilt to its frame: " + report.skipped.front());
  struct Cleanup {  // nothing half-written stays
    fs::path dir;
    bool done = false;
    ~Cleanup() {
      std::error_code e;
      if (!done) fs::remove_all(dir, e);
    }
  } cleanup{dir};
  const fs::path scene = dir / "test" / "000000";
  fs::create_directories(scene / "depth");
  fs::create_directories(dir / "models");
  ordered_json camera_json, gt, gt_info, models_info;
  std::string csv = "scene_id,im_id,obj_id,score,R,t,time\n";
  for (const auto& f : frames) {
    if (!f.skipped.empty()) continue;
    if (std::find(report.parts.begin(), report.parts.end(), f.part) == report.parts.end()) {
      report.parts.push_back(f.part);
      char name[32];
      std::snprintf(name, sizeof name, "obj_%06lld.ply", static_cast<long long>(f.part));
      models_info[std::to_string(f.part)] =
          WriteModel(StoredPart(store, f.part), dir / "models" / name);
    }
    const std::string im = std::to_string(f.id);
    char png[32];
    std::snprintf(png, sizeof png, "%06lld.png", static_cast<long long>(f.id));
    const auto bytes = storage::EncodeDepthPng(f.depth);
    if (auto w = core::WriteFileAtomic(scene / "depth" / png, bytes); !w)
      throw std::runtime_error(w.error());
    const auto& c = f.depth.camera;
    const core::Pose X_CW = f.depth.X_WC.inverse();
    camera_json[im] = {{"cam_K", {c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1}},
                       {"depth_scale", f.depth.depth_unit * 1e3},
                       {"cam_R_w2c", Flat(X_CW.linear())},
                       {"cam_t_w2c", Millimetres(X_CW.translation())}};
    gt[im] = ordered_json::array();
    gt_info[im] = ordered_json::array();
    for (const auto& p : f.parts) {
      const core::Pose X_CO = X_CW * p.X_WO;
      gt[im].push_back({{"cam_R_m2c", Flat(X_CO.linear())},
                        {"cam_t_m2c", Millimetres(X_CO.translation())},
                        {"obj_id", f.part}});
      gt_info[im].push_back(
          {{"bbox_obj", p.bbox_obj.Json()},
           {"bbox_visib", p.bbox_visib.Json()},
           {"px_count_all", p.all},
           {"px_count_valid", p.valid},
           {"px_count_visib", p.visible},
           {"visib_fract", p.all > 0 ? std::min(1.0, double(p.visible) / p.all) : 0.0}});
      ++report.objects;
    }
    // binpick's accepted estimates, with the pose stage's time of the trial
    for (const auto& e : f.estimates) {
      if (!e.accepted) continue;
      const core::Pose X_CO = X_CW * e.X_WO;
      std::ostringstream row;
      row.precision(10);
      row << "0," << f.id << "," << f.part << "," << e.inlier_fraction.value_or(1.0) << ",";
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) row << (i || j ? " " : "") << X_CO.linear()(i, j);
      row << ",";
      for (int i = 0; i < 3; ++i) row << (i ? " " : "") << X_CO.translation()(i) * 1e3;
      row << "," << f.pose_seconds << "\n";
      csv += row.str();
      ++report.estimates;
    }
    ++report.images;
  }
  const auto& first = std::find_if(frames.begin(), frames.end(), [](const Rebuilt& f) {
                        return f.skipped.empty();
                      })->depth;
  Write(dir / "camera.json", ordered_json{{"cx", first.camera.cx},
                                          {"cy", first.camera.cy},
                                          {"depth_scale", first.depth_unit * 1e3},
                                          {"fx", first.camera.fx},
                                          {"fy", first.camera.fy},
                                          {"height", first.camera.height},
                                          {"width", first.camera.width}}
                                 .dump(2));
  Write(dir / "models" / "models_info.json", models_info.dump(2));
  Write(scene / "scene_camera.json", camera_json.dump(2));
  Write(scene / "scene_gt.json", gt.dump(2));
  Write(scene / "scene_gt_info.json", gt_info.dump(2));
  Write(dir / "binpick_binpick-test.csv", csv);
  cleanup.done = true;
  return report;
}

}  // namespace binpick::app
