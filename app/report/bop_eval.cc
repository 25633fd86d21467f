#include "app/report/bop_eval.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "core/file_io.h"
#include "core/numbers.h"

namespace binpick::app {
namespace {

namespace fs = std::filesystem;
using Rigid = std::pair<Eigen::Matrix3d, Eigen::Vector3d>;  // R, t [mm]

nlohmann::json ReadJson(const fs::path& p) {
  const auto text = core::ReadTextFile(p);
  if (!text) throw std::runtime_error(text.error());
  try {
    return nlohmann::json::parse(text.value());
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(p.string() + ": " + e.what());
  }
}

// The vertices of an ASCII PLY [mm] (BOP's models; the faces are not needed).
std::vector<Eigen::Vector3d> PlyVertices(const fs::path& p) {
  std::ifstream in(p);
  if (!in) throw std::runtime_error("cannot read " + p.string());
  std::string line;
  size_t n = 0;
  bool ascii = false;
  while (std::getline(in, line) && line != "end_header") {
    if (line.rfind("element vertex ", 0) == 0) n = std::stoul(line.substr(15));
    if (line.rfind("format ascii", 0) == 0) ascii = true;
  }
  if (!ascii) throw std::runtime_error(p.string() + ": only ASCII PLY models are read");
  std::vector<Eigen::Vector3d> v(n);
  for (auto& x : v) {
    if (!std::getline(in, line)) throw std::runtime_error(p.string() + ": truncated");
    std::istringstream s(line);
    if (!(s >> x.x() >> x.y() >> x.z()))
      throw std::runtime_error(p.string() + ": bad vertex " + line);
  }
  return v;
}

// The part's symmetry transforms, the identity first; a continuous symmetry sampled finely
// enough that no vertex moves more than 1 % of the diameter between samples.
std::vector<Rigid> Symmetries(const nlohmann::json& info) {
  std::vector<Rigid> discrete = {{Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero()}};
  for (const auto& m : info.value("symmetries_discrete", nlohmann::json::array())) {
    Eigen::Matrix4d T;
    for (int i = 0; i < 16; ++i) T(i / 4, i % 4) = m.at(static_cast<size_t>(i)).get<double>();
    discrete.push_back({T.topLeftCorner<3, 3>(), T.topRightCorner<3, 1>()});
  }
  const auto continuous = info.value("symmetries_continuous", nlohmann::json::array());
  if (continuous.empty()) return discrete;
  std::vector<Rigid> out;
  const int steps = static_cast<int>(std::ceil(M_PI / std::asin(0.01)));
  for (const auto& c : continuous) {
    const Eigen::Vector3d axis(c.at("axis")[0].get<double>(), c.at("axis")[1].get<double>(),
                               c.at("axis")[2].get<double>());
    Eigen::Vector3d offset = Eigen::Vector3d::Zero();
    if (c.contains("offset"))
      offset = {c["offset"][0].get<double>(), c["offset"][1].get<double>(),
                c["offset"][2].get<double>()};
    for (int k = 0; k < steps; ++k) {
      const Eigen::Matrix3d R =
          Eigen::AngleAxisd(2 * M_PI * k / steps, axis.normalized()).toRotationMatrix();
      for (const auto& [Rd, td] : discrete) out.push_back({R * Rd, R * td + offset - R * offset});
    }
  }
  return out;
}

Rigid PoseOf(const nlohmann::json& R, const nlohmann::json& t) {
  Rigid p;
  for (int i = 0; i < 9; ++i) p.first(i / 3, i % 3) = R.at(static_cast<size_t>(i)).get<double>();
  for (int i = 0; i < 3; ++i) p.second(i) = t.at(static_cast<size_t>(i)).get<double>();
  return p;
}

struct Estimate {
  double score = 0;
  Rigid pose;
};

std::map<std::pair<std::string, int>, std::vector<Estimate>> ReadResults(const fs::path& p,
                                                                         int& rows) {
  std::ifstream in(p);
  if (!in) throw std::runtime_error("cannot read " + p.string());
  std::string line;
  std::getline(in, line);
  if (line.rfind("scene_id,im_id,obj_id,score,R,t", 0) != 0) {
    std::string shown;  // the first line as it may be printed: 40 characters, printable ones
    for (char c : line.substr(0, 40))
      shown += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
    throw std::runtime_error(p.string() + ": not a BOP results file (its first line is '" + shown +
                             "', not scene_id,im_id,obj_id,score,R,t,time)");
  }
  std::map<std::pair<std::string, int>, std::vector<Estimate>> out;
  int at = 1;
  while (std::getline(in, line)) {
    ++at;
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::stringstream s(line);
    for (std::string x; std::getline(s, x, ',');) f.push_back(x);
    Estimate e;
    std::istringstream R(f.size() > 4 ? f[4] : ""), t(f.size() > 5 ? f[5] : "");
    for (int i = 0; i < 9; ++i) R >> e.pose.first(i / 3, i % 3);
    for (int i = 0; i < 3; ++i) t >> e.pose.second(i);
    if (f.size() < 6 || !R || !t)
      throw std::runtime_error(p.string() + ": line " + std::to_string(at) + " is not an estimate");
    const auto score = core::ParseNumber(f[3]);
    const auto obj = core::ParseWholeNumber(f[2]);
    if (!score || !obj) {
      throw std::runtime_error(p.string() + ": line " + std::to_string(at) + " has score '" + f[3] +
                               "' and obj_id '" + f[2] + "'");
    }
    e.score = *score;
    out[{f[1], static_cast<int>(*obj)}].push_back(e);
    ++rows;
  }
  return out;
}

// The targets recalled at `threshold` by the estimates (rows) of `errors`, in score order.
int Matched(const std::vector<std::vector<double>>& errors, double threshold) {
  std::set<size_t> taken;
  for (const auto& row : errors) {
    double best = std::numeric_limits<double>::infinity();
    size_t at = row.size();
    for (size_t b = 0; b < row.size(); ++b) {
      if (!taken.count(b) && row[b] < best) best = row[b], at = b;
    }
    if (at < row.size() && best < threshold) taken.insert(at);
  }
  return static_cast<int>(taken.size());
}

}  // namespace

BopScores BopEvaluate(const fs::path& dir, const fs::path& results) {
  const fs::path scene = dir / "test" / "000000";
  const auto infos = ReadJson(dir / "models" / "models_info.json");
  const auto gt = ReadJson(scene / "scene_gt.json");
  const auto gt_info = ReadJson(scene / "scene_gt_info.json");
  const auto cams = ReadJson(scene / "scene_camera.json");
  const double width = ReadJson(dir / "camera.json").at("width").get<double>();
  struct Model {
    std::vector<Eigen::Vector3d> vertices;
    double diameter = 0;
    std::vector<Rigid> symmetries;
  };
  std::map<int, Model> models;
  for (const auto& [obj, info] : infos.items()) {
    char name[32];
    std::snprintf(name, sizeof name, "obj_%06d.ply", std::stoi(obj));
    models[std::stoi(obj)] = {PlyVertices(dir / "models" / name), info.at("diameter").get<double>(),
                              Symmetries(info)};
  }
  BopScores s;
  auto estimates = ReadResults(results, s.estimates);
  for (int k = 1; k <= 10; ++k) {
    s.mssd_thresholds.push_back(0.05 * k);
    s.mspd_thresholds.push_back(5.0 * k * width / 640.0);
  }
  s.mssd_hits.assign(10, 0);
  s.mspd_hits.assign(10, 0);
  for (const auto& [im, instances] : gt.items()) {
    Eigen::Matrix3d K;
    for (int i = 0; i < 9; ++i)
      K(i / 3, i % 3) = cams.at(im).at("cam_K").at(static_cast<size_t>(i)).get<double>();
    std::set<int> objects;
    for (const auto& g : instances) objects.insert(g.at("obj_id").get<int>());
    for (int obj : objects) {
      const Model& m = models.at(obj);
      std::vector<Rigid> targets;
      for (size_t i = 0; i < instances.size(); ++i) {
        const auto& g = instances[i];
        if (g.at("obj_id").get<int>() == obj &&
            gt_info.at(im).at(i).at("visib_fract").get<double>() >= 0.1)
          targets.push_back(PoseOf(g.at("cam_R_m2c"), g.at("cam_t_m2c")));
      }
      s.targets += static_cast<int>(targets.size());
      auto ests = estimates[{im, obj}];
      std::stable_sort(ests.begin(), ests.end(),
                       [](const Estimate& a, const Estimate& b) { return a.score > b.score; });
      if (ests.size() > targets.size()) ests.resize(targets.size());
      const auto project = [&](const Eigen::Vector3d& x) {
        return Eigen::Vector2d((K * x).hnormalized());
      };
      std::vector<std::vector<double>> mssd(ests.size()), mspd(ests.size());
      for (size_t a = 0; a < ests.size(); ++a) {
        const auto& [Re, te] = ests[a].pose;
        for (const auto& [Rg, tg] : targets) {
          double best_d = std::numeric_limits<double>::infinity(), best_p = best_d;
          for (const auto& [Rs, ts] : m.symmetries) {
            double d = 0, p = 0;
            for (const auto& v : m.vertices) {
              const Eigen::Vector3d xe = Re * v + te, xg = Rg * (Rs * v + ts) + tg;
              d = std::max(d, (xe - xg).norm());
              p = std::max(p, (project(xe) - project(xg)).norm());
            }
            best_d = std::min(best_d, d);
            best_p = std::min(best_p, p);
          }
          mssd[a].push_back(best_d);
          mspd[a].push_back(best_p);
        }
      }
      for (size_t k = 0; k < 10; ++k) {
        s.mssd_hits[k] += Matched(mssd, s.mssd_thresholds[k] * m.diameter);
        s.mspd_hits[k] += Matched(mspd, s.mspd_thresholds[k]);
      }
    }
  }
  if (s.targets == 0)
    throw std::invalid_argument(dir.string() + " has no target at least 10 % visible");
  for (size_t k = 0; k < 10; ++k) {
    s.ar_mssd += static_cast<double>(s.mssd_hits[k]) / s.targets / 10;
    s.ar_mspd += static_cast<double>(s.mspd_hits[k]) / s.targets / 10;
  }
  return s;
}

}  // namespace binpick::app
