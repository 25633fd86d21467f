#include "storage/formats.h"

#include <charconv>
#include <cmath>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/error.h"

namespace binpick::storage {

namespace {
constexpr const char* kGraspsFormat = "binpick-grasps";

Eigen::Vector3d ReadVec3(const nlohmann::json& j, const std::string& where) {
  BINPICK_THROW_UNLESS(j.is_array() && j.size() == 3, where << " must be an array of 3 numbers");
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    BINPICK_THROW_UNLESS(j[i].is_number(), where << "[" << i << "] is not a number");
    v[i] = j[i].get<double>();
  }
  return v;
}

// "position" [x, y, z] and "quaternion" [w, x, y, z] of a JSON object, as a pose
core::Pose ReadPose(const nlohmann::json& g, const std::string& where) {
  BINPICK_THROW_UNLESS(g.contains("position") && g.contains("quaternion"),
                       where << " needs \"position\" and \"quaternion\"");
  const Eigen::Vector3d p = ReadVec3(g["position"], where + ".position");
  const nlohmann::json& q = g["quaternion"];
  BINPICK_THROW_UNLESS(q.is_array() && q.size() == 4 && q[0].is_number() && q[1].is_number() &&
                           q[2].is_number() && q[3].is_number(),
                       where << ".quaternion must be [w, x, y, z]");
  try {
    return core::PoseFromPositionQuaternion(
        p, Eigen::Quaterniond(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(),
                              q[3].get<double>()));
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(where + ": " + e.what());
  }
}

// writes X as "position" and "quaternion" into `e`
void WritePose(nlohmann::ordered_json& e, const core::Pose& X) {
  const Eigen::Quaterniond q(X.linear());
  const Eigen::Vector3d p = X.translation();
  e["position"] = {p.x(), p.y(), p.z()};
  e["quaternion"] = {q.w(), q.x(), q.y(), q.z()};
}
}  // namespace

std::vector<core::Grasp> ParseGraspsJson(std::string_view text, const core::GripperModel& gripper) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(std::string("grasps file is not valid JSON: ") + e.what());
  }
  BINPICK_THROW_UNLESS(
      j.is_object() && j.value("format", "") == kGraspsFormat,
      "grasps file must be an object with \"format\": \"" << kGraspsFormat << "\"");
  BINPICK_THROW_UNLESS(j.value("version", 0) == 1, "grasps file version "
                                                       << j.value("version", 0)
                                                       << " is not supported (1 is)");
  BINPICK_THROW_UNLESS(j.contains("grasps") && j["grasps"].is_array(),
                       "grasps file has no \"grasps\" array");
  std::vector<core::Grasp> out;
  for (std::size_t i = 0; i < j["grasps"].size(); ++i) {
    const nlohmann::json& g = j["grasps"][i];
    const std::string where = "grasps[" + std::to_string(i) + "]";
    BINPICK_THROW_UNLESS(g.is_object(), where << " is not an object");
    core::Grasp grasp;
    grasp.X_WG = ReadPose(g, where);
    grasp.preshape_opening = gripper.preshape_opening;
    if (g.contains("preshape_opening")) {
      BINPICK_THROW_UNLESS(g["preshape_opening"].is_number(),
                           where << ".preshape_opening is not a number");
      grasp.preshape_opening = g["preshape_opening"].get<double>();
    }
    if (g.contains("grasp_opening")) {
      BINPICK_THROW_UNLESS(g["grasp_opening"].is_number(),
                           where << ".grasp_opening is not a number");
      grasp.grasp_opening = g["grasp_opening"].get<double>();
    } else if (g.contains("finger_joint_angles")) {
      BINPICK_THROW_UNLESS(g["finger_joint_angles"].is_array(),
                           where << ".finger_joint_angles is not an array");
      std::vector<double> theta;
      for (const auto& a : g["finger_joint_angles"]) {
        BINPICK_THROW_UNLESS(a.is_number(), where << ".finger_joint_angles has a non-number");
        theta.push_back(a.get<double>());
      }
      try {
        grasp.grasp_opening = gripper.OpeningFromJointAngles(theta);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(where + ": " + e.what());
      }
    } else {
      throw std::invalid_argument(where + " needs \"grasp_opening\" or \"finger_joint_angles\"");
    }
    BINPICK_THROW_UNLESS(std::isfinite(grasp.grasp_opening) && grasp.grasp_opening >= 0 &&
                             grasp.grasp_opening <= grasp.preshape_opening,
                         where << ": grasp_opening " << grasp.grasp_opening
                               << " m must be in [0, preshape_opening = " << grasp.preshape_opening
                               << " m]");
    out.push_back(grasp);
  }
  return out;
}

std::string GraspsToJson(const std::vector<core::Grasp>& grasps) {
  nlohmann::ordered_json j;
  j["format"] = kGraspsFormat;
  j["version"] = 1;
  j["grasps"] = nlohmann::json::array();
  for (const core::Grasp& g : grasps) {
    nlohmann::ordered_json e;
    WritePose(e, g.X_WG);
    e["preshape_opening"] = g.preshape_opening;
    e["grasp_opening"] = g.grasp_opening;
    j["grasps"].push_back(e);
  }
  return j.dump(2) + "\n";
}

std::string FeatureTableToCsv(const FeatureTable& t) {
  std::ostringstream out;
  out.precision(17);
  out << "# binpick-features v1 bins_y=" << t.layout.bins_y << " bins_z=" << t.layout.bins_z
      << " bin_width_y=" << t.layout.bin_width_y << " bin_width_z=" << t.layout.bin_width_z << "\n";
  const bool ids = !t.trial_ids.empty();
  const bool predictions = !t.predictions.empty();
  if (ids) out << "trial,";
  out << "n,sum_h,sum_d";
  for (int jz = 0; jz < t.layout.bins_z; ++jz) {
    for (int jy = 0; jy < t.layout.bins_y; ++jy) out << ",hist_h" << jz << "_d" << jy;
  }
  out << ",label" << (predictions ? ",predicted,score" : "") << "\n";
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    const core::SweptVolumeFeatures& f = t.rows[i];
    if (ids) out << t.trial_ids[i] << ",";
    out << f.n << "," << f.sum_h << "," << f.sum_d;
    for (int c : f.histogram) out << "," << c;
    out << "," << (t.labels[i] > 0 ? "success" : "failure");
    if (predictions) {
      const auto& p = t.predictions[i];
      if (p) {
        out << "," << (p->success ? "success" : "failure") << "," << p->score;
      } else {
        out << ",,";
      }
    }
    out << "\n";
  }
  return out.str();
}

namespace {

std::vector<std::string_view> SplitCsv(std::string_view line) {
  std::vector<std::string_view> cells;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    cells.push_back(line.substr(
        start, comma == std::string_view::npos ? std::string_view::npos : comma - start));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  for (auto& c : cells) {
    while (!c.empty() && (c.front() == ' ' || c.front() == '\r')) c.remove_prefix(1);
    while (!c.empty() && (c.back() == ' ' || c.back() == '\r')) c.remove_suffix(1);
  }
  return cells;
}

double ParseNumber(std::string_view cell, std::size_t line, std::string_view column) {
  std::string s(cell);
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  BINPICK_THROW_UNLESS(
      !s.empty() && end == s.c_str() + s.size() && std::isfinite(v),
      "line " << line << ", column " << column << ": '" << s << "' is not a finite number");
  return v;
}

}  // namespace

FeatureTable ParseFeatureCsv(std::string_view text) {
  FeatureTable t;
  std::size_t line_no = 0;
  std::vector<std::string> header;
  std::size_t pos = 0;
  int n_col = -1, h_col = -1, d_col = -1, label_col = -1;
  std::vector<int> hist_cols;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    std::string_view line =
        text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
    pos = nl == std::string_view::npos ? text.size() : nl + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.empty()) continue;
    if (line.front() == '#') {
      // layout comment: key=value pairs
      std::istringstream in{std::string(line.substr(1))};
      std::string token;
      while (in >> token) {
        const auto eq = token.find('=');
        if (eq == std::string::npos) continue;
        const std::string key = token.substr(0, eq);
        const std::string value = token.substr(eq + 1);
        // a bin count as an int only once it is known to fit (fuzzing found 6.7e91)
        const auto count = [&] {
          const double n = ParseNumber(value, line_no, key);
          if (!(n >= 1 && n <= 1000) || n != std::floor(n)) {
            throw std::invalid_argument("line " + std::to_string(line_no) + ": " + key + "=" +
                                        value + " must be a whole number of bins, 1 to 1000");
          }
          return static_cast<int>(n);
        };
        if (key == "bins_y") t.layout.bins_y = count();
        if (key == "bins_z") t.layout.bins_z = count();
        if (key == "bin_width_y") t.layout.bin_width_y = ParseNumber(value, line_no, key);
        if (key == "bin_width_z") t.layout.bin_width_z = ParseNumber(value, line_no, key);
      }
      continue;
    }
    const std::vector<std::string_view> cells = SplitCsv(line);
    if (header.empty()) {
      for (auto c : cells) header.emplace_back(c);
      const int bins = t.layout.bins_y * t.layout.bins_z;
      hist_cols.assign(bins, -1);
      for (int i = 0; i < static_cast<int>(header.size()); ++i) {
        const std::string& h = header[i];
        if (h == "n") n_col = i;
        if (h == "sum_h") h_col = i;
        if (h == "sum_d") d_col = i;
        if (h == "label") label_col = i;
        int jz = 0, jy = 0;
        if (std::sscanf(h.c_str(), "hist_h%d_d%d", &jz, &jy) == 2) {
          BINPICK_THROW_UNLESS(jz >= 0 && jz < t.layout.bins_z && jy >= 0 && jy < t.layout.bins_y,
                               "line " << line_no << ": column " << h << " is outside the "
                                       << t.layout.bins_y << "x" << t.layout.bins_z << " layout");
          hist_cols[jz * t.layout.bins_y + jy] = i;
        }
      }
      BINPICK_THROW_UNLESS(
          n_col >= 0 && h_col >= 0 && d_col >= 0 && label_col >= 0,
          "line " << line_no << ": the header needs columns n, sum_h, sum_d and label");
      for (int b = 0; b < bins; ++b) {
        BINPICK_THROW_UNLESS(hist_cols[b] >= 0, "line " << line_no << ": the header lacks hist_h"
                                                        << b / t.layout.bins_y << "_d"
                                                        << b % t.layout.bins_y);
      }
      continue;
    }
    BINPICK_THROW_UNLESS(cells.size() == header.size(),
                         "line " << line_no << " has " << cells.size() << " cells; the header has "
                                 << header.size());
    // counts are whole and not negative, sums of distances not negative
    auto count = [&](int col) {
      const double v = ParseNumber(cells[col], line_no, header[col]);
      BINPICK_THROW_UNLESS(v >= 0 && v == std::floor(v) && v <= 1e9,
                           "line " << line_no << ": " << header[col] << " is " << cells[col]
                                   << "; a count is a whole number >= 0");
      return static_cast<int>(v);
    };
    auto sum = [&](int col) {
      const double v = ParseNumber(cells[col], line_no, header[col]);
      BINPICK_THROW_UNLESS(v >= 0, "line " << line_no << ": " << header[col] << " is " << cells[col]
                                           << "; a sum of distances is >= 0");
      return v;
    };
    core::SweptVolumeFeatures f;
    f.n = count(n_col);
    f.sum_h = sum(h_col);
    f.sum_d = sum(d_col);
    for (int col : hist_cols) f.histogram.push_back(count(col));
    const std::string_view label = cells[label_col];
    int y = 0;
    if (label == "success" || label == "1" || label == "+1") y = 1;
    if (label == "failure" || label == "-1" || label == "0") y = -1;
    BINPICK_THROW_UNLESS(y != 0, "line " << line_no << ": label '" << label
                                         << "' is not success/failure, 1/-1 or 1/0");
    t.rows.push_back(std::move(f));
    t.labels.push_back(y);
  }
  BINPICK_THROW_UNLESS(!header.empty(), "feature CSV has no header line");
  return t;
}

std::string GraspDatabaseToJson(const GraspDatabaseFile& db) {
  nlohmann::ordered_json j;
  j["format"] = "binpick-grasp-database";
  j["version"] = 1;
  j["part"] = db.part;
  j["gripper"] = db.gripper;
  j["seed"] = db.seed;
  j["stability_index"] = "gravity safety factor (docs/robot-cell.md)";
  nlohmann::ordered_json grasps = nlohmann::ordered_json::array();
  for (size_t i = 0; i < db.grasps.size(); ++i) {
    const core::GraspRecord& g = db.grasps[i];
    nlohmann::ordered_json e;
    WritePose(e, g.X_OG);
    e["finger_joint_angles"] = g.finger_joint_angles;
    e["stability"] = g.stability;
    if (i < db.widths.size()) e["width"] = db.widths[i];
    grasps.push_back(e);
  }
  j["grasps"] = grasps;
  return j.dump(1) + "\n";
}

GraspDatabaseFile ParseGraspDatabaseJson(std::string_view text) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(std::string("grasp database is not valid JSON: ") + e.what());
  }
  BINPICK_THROW_UNLESS(j.is_object() && j.value("format", "") == "binpick-grasp-database",
                       "grasp database must be an object with \"format\": "
                       "\"binpick-grasp-database\"");
  BINPICK_THROW_UNLESS(j.value("version", 0) == 1, "grasp database version "
                                                       << j.value("version", 0)
                                                       << " is not supported (1 is)");
  GraspDatabaseFile db;
  db.part = j.value("part", "");
  db.gripper = j.value("gripper", "");
  db.seed = j.value("seed", uint64_t{0});
  BINPICK_THROW_UNLESS(j.contains("grasps") && j["grasps"].is_array(),
                       "grasp database has no \"grasps\" array");
  for (std::size_t i = 0; i < j["grasps"].size(); ++i) {
    const nlohmann::json& g = j["grasps"][i];
    const std::string where = "grasps[" + std::to_string(i) + "]";
    BINPICK_THROW_UNLESS(g.is_object() && g.contains("position") && g.contains("quaternion") &&
                             g.contains("finger_joint_angles") && g.contains("stability"),
                         where << " needs position, quaternion, finger_joint_angles, stability");
    core::GraspRecord r;
    r.X_OG = ReadPose(g, where);
    try {
      r.finger_joint_angles = g["finger_joint_angles"].get<std::vector<double>>();
      r.stability = g["stability"].get<double>();
      db.widths.push_back(g.value("width", 0.0));
    } catch (const nlohmann::json::exception& e) {
      throw std::invalid_argument(where + ": " + e.what());
    }
    BINPICK_THROW_UNLESS(std::isfinite(r.stability), where << ".stability is not finite");
    db.grasps.push_back(std::move(r));
  }
  return db;
}

namespace {

nlohmann::ordered_json PoseToJson(const core::Pose& X) {
  nlohmann::ordered_json rotation = nlohmann::ordered_json::array();
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) rotation.push_back(X.linear()(r, k));
  return {{"translation", {X.translation().x(), X.translation().y(), X.translation().z()}},
          {"rotation", rotation}};
}

core::Pose PoseFromJson(const nlohmann::json& j, const char* what) {
  const auto& t = j.at("translation");
  const auto& r = j.at("rotation");
  if (!t.is_array() || t.size() != 3 || !r.is_array() || r.size() != 9)
    throw std::invalid_argument(std::string(what) + ": needs 3 translation and 9 rotation values");
  core::Pose X = core::Pose::Identity();
  for (int k = 0; k < 3; ++k) X.translation()[k] = t[static_cast<size_t>(k)].get<double>();
  for (int k = 0; k < 9; ++k) X.linear()(k / 3, k % 3) = r[static_cast<size_t>(k)].get<double>();
  const double off =
      (X.linear() * X.linear().transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (!std::isfinite(off) || off > 1e-4 || X.linear().determinant() < 0)
    throw std::invalid_argument(std::string(what) + ": the rotation is not a rotation matrix");
  return X;
}

}  // namespace

std::string CellInfoToJson(const core::CellInfo& cell) {
  const nlohmann::ordered_json j = {
      {"name", cell.name},
      {"simulated", cell.simulated},
      {"part", cell.part},
      {"part_mesh_sha256", cell.part_mesh_sha256},
      {"num_parts", cell.num_parts},
      {"bin",
       {{"inner_x", cell.bin.inner_x},
        {"inner_y", cell.bin.inner_y},
        {"wall_height", cell.bin.wall_height},
        {"wall_thickness", cell.bin.wall_thickness},
        {"floor_thickness", cell.bin.floor_thickness}}},
      {"gripper", nlohmann::ordered_json::parse(core::GripperModelToJson(cell.gripper))},
      {"camera",
       {{"width", cell.camera.width},
        {"height", cell.camera.height},
        {"fx", cell.camera.fx},
        {"fy", cell.camera.fy},
        {"cx", cell.camera.cx},
        {"cy", cell.camera.cy}}},
      {"X_WC", PoseToJson(cell.X_WC)},
      {"digest", cell.digest}};
  nlohmann::ordered_json out = j;
  if (!cell.settings_json.empty())
    out["settings"] = nlohmann::ordered_json::parse(cell.settings_json);
  return out.dump(2, ' ', false, nlohmann::json::error_handler_t::strict);
}

core::CellInfo ParseCellInfoJson(std::string_view text) {
  core::CellInfo c;
  try {
    const nlohmann::json j = nlohmann::json::parse(text);
    c.name = j.at("name").get<std::string>();
    c.simulated = j.at("simulated").get<bool>();
    c.part = j.at("part").get<std::string>();
    c.part_mesh_sha256 = j.value("part_mesh_sha256", std::string());
    c.num_parts = j.at("num_parts").get<int>();
    const auto& b = j.at("bin");
    c.bin = {b.at("inner_x").get<double>(), b.at("inner_y").get<double>(),
             b.at("wall_height").get<double>(), b.at("wall_thickness").get<double>(),
             b.at("floor_thickness").get<double>()};
    c.gripper = core::ParseGripperModelJson(j.at("gripper").dump());
    const auto& k = j.at("camera");
    c.camera = {k.at("width").get<int>(), k.at("height").get<int>(), k.at("fx").get<double>(),
                k.at("fy").get<double>(), k.at("cx").get<double>(),  k.at("cy").get<double>()};
    c.X_WC = PoseFromJson(j.at("X_WC"), "X_WC");
    c.digest = j.value("digest", std::string());
    if (j.contains("settings")) c.settings_json = j.at("settings").dump();
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(std::string("cell description: ") + e.what());
  }
  if (c.num_parts < 0) throw std::invalid_argument("cell description: num_parts must be >= 0");
  c.bin.Validate();
  c.camera.Validate();
  return c;
}

}  // namespace binpick::storage
