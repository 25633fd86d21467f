// binpick features: swept-volume features of grasps on a cloud.
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "app/cli/commands.h"
#include "core/features.h"
#include "core/file_io.h"
#include "core/numbers.h"
#include "core/target_surface.h"
#include "storage/cloud_io.h"
#include "storage/formats.h"

namespace binpick::app {

namespace {

struct FeaturesOptions {
  std::string cloud;
  std::string grasps;
  std::string gripper;
  std::string target_mesh;
  std::string target_pose;
  bool json = false;
  core::FeatureConfig config;
};

core::Pose ParsePose(const std::string& text) {
  std::vector<double> v;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto x = core::ParseNumber(item);
    if (!x)
      throw std::invalid_argument("--target-pose '" + text + "': '" + item + "' is not a number");
    v.push_back(*x);
  }
  if (v.size() != 7) {
    throw std::invalid_argument("--target-pose needs 7 numbers x,y,z,qw,qx,qy,qz; got " +
                                std::to_string(v.size()));
  }
  return core::PoseFromPositionQuaternion({v[0], v[1], v[2]},
                                          Eigen::Quaterniond(v[3], v[4], v[5], v[6]));
}

void Run(const FeaturesOptions& o) {
  const core::GripperModel gripper = LoadGripper(o.gripper);
  auto cloud = storage::ReadCloud(o.cloud);
  if (!cloud) throw std::runtime_error(cloud.error());
  auto grasps_text = core::ReadTextFile(o.grasps);
  if (!grasps_text) throw std::runtime_error(grasps_text.error());
  const std::vector<core::Grasp> grasps = storage::ParseGraspsJson(grasps_text.value(), gripper);

  std::unique_ptr<core::TargetSurface> surface;
  core::TargetInstance target;
  if (!o.target_mesh.empty()) {
    auto mesh = storage::ReadMesh(o.target_mesh);
    if (!mesh) throw std::runtime_error(mesh.error());
    surface = std::make_unique<core::TargetSurface>(mesh.value());
    target.surface = surface.get();
    target.X_WO = ParsePose(o.target_pose);
  }
  const core::FeatureExtractor extractor(gripper, o.config);
  const core::CloudIndex index(cloud.value());

  nlohmann::ordered_json out = nlohmann::json::array();
  if (!o.json) {
    std::cout << "cloud " << o.cloud << ": " << index.size() << " points (" << index.indexed_size()
              << " finite); " << grasps.size() << " grasps\n";
    std::cout << std::setw(6) << "grasp" << std::setw(8) << "n" << std::setw(12) << "sum_h [m]"
              << std::setw(12) << "sum_d [m]" << std::setw(10) << "target"
              << "  histogram (rows h, cols d)\n";
  }
  for (std::size_t i = 0; i < grasps.size(); ++i) {
    const core::SweptVolumeFeatures f =
        extractor.Compute(index, grasps[i], surface ? &target : nullptr);
    if (o.json) {
      nlohmann::ordered_json g;
      g["grasp"] = i;
      g["n"] = f.n;
      g["sum_h"] = f.sum_h;
      g["sum_d"] = f.sum_d;
      g["removed_as_target"] = f.removed_as_target;
      nlohmann::json rows = nlohmann::json::array();
      for (int jz = 0; jz < o.config.bins_z; ++jz) {
        nlohmann::json row = nlohmann::json::array();
        for (int jy = 0; jy < o.config.bins_y; ++jy)
          row.push_back(f.histogram[jz * o.config.bins_y + jy]);
        rows.push_back(row);
      }
      g["histogram"] = rows;
      out.push_back(g);
    } else {
      std::cout << std::setw(6) << i << std::setw(8) << f.n << std::setw(12) << std::setprecision(4)
                << f.sum_h << std::setw(12) << f.sum_d << std::setw(10) << f.removed_as_target
                << "  ";
      for (int jz = 0; jz < o.config.bins_z; ++jz) {
        std::cout << (jz ? " | " : "");
        for (int jy = 0; jy < o.config.bins_y; ++jy)
          std::cout << (jy ? " " : "") << f.histogram[jz * o.config.bins_y + jy];
      }
      std::cout << "\n";
    }
  }
  if (o.json) {
    nlohmann::ordered_json doc;
    doc["cloud"] = o.cloud;
    doc["points"] = index.size();
    doc["bins_y"] = o.config.bins_y;
    doc["bins_z"] = o.config.bins_z;
    doc["bin_width_y"] = o.config.bin_width_y;
    doc["bin_width_z"] = o.config.bin_width_z;
    doc["histogram_layout"] = "histogram[j_z][j_y]: rows are h bins, columns d bins";
    doc["grasps"] = out;
    std::cout << doc.dump(2) << "\n";
  }
}

}  // namespace

void RegisterFeaturesCommand(CLI::App& app) {
  auto o = std::make_shared<FeaturesOptions>();
  CLI::App* cmd = app.add_subcommand(
      "features", "Swept-volume features (n, sum h, sum d, histogram) of grasps on a cloud");
  cmd->add_option("--cloud", o->cloud, "Point cloud (.pcd or .ply), world frame, metres")
      ->required();
  cmd->add_option("--grasps", o->grasps, "Grasps JSON (docs/formats.md)")->required();
  cmd->add_option("--gripper", o->gripper, "Gripper JSON (default assets/grippers/hironx.json)");
  auto* mesh = cmd->add_option("--target-mesh", o->target_mesh,
                               "Target part mesh (.stl or .ply), part frame");
  auto* pose = cmd->add_option("--target-pose", o->target_pose,
                               "Target pose in the world: x,y,z,qw,qx,qy,qz");
  mesh->needs(pose);
  pose->needs(mesh);
  cmd->add_option("--bins-y", o->config.bins_y, "Histogram bins of d (b_y)")->capture_default_str();
  cmd->add_option("--bins-z", o->config.bins_z, "Histogram bins of h (b_z)")->capture_default_str();
  cmd->add_option("--bin-width-y", o->config.bin_width_y, "Bin width of d [m] (w_y)")
      ->capture_default_str();
  cmd->add_option("--bin-width-z", o->config.bin_width_z, "Bin width of h [m] (w_z)")
      ->capture_default_str();
  cmd->add_option("--target-distance", o->config.target_distance,
                  "Points nearer the target surface than this are removed [m]")
      ->capture_default_str();
  cmd->add_flag("--json", o->json, "Print JSON instead of a table");
  cmd->callback([o] { Run(*o); });
}

}  // namespace binpick::app
