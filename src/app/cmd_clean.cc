// `crackscan clean`: cloud::cleanCloud, as the pipeline's cleaning stage, with its defaults.
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <iostream>
#include <memory>
#include <sstream>

#include "app/commands.h"
#include "cloud/clean.h"
#include "core/calibration.h"
#include "io/ply.h"
#include "io/tum.h"

namespace crackscan::app {
namespace {

struct CleanArgs {
  std::string in, out, crop_box, trajectory, calib;
  bool json = false;
  cloud::CleanOptions options;  // the pipeline's cleaning defaults
};

std::vector<double> parseBox(const std::string& s) {
  std::stringstream ss(s);
  std::vector<double> v;
  for (std::string cell; std::getline(ss, cell, ',');) {
    try {
      v.push_back(std::stod(cell));
    } catch (const std::exception&) {
      throw std::runtime_error("--crop-box: bad number '" + cell + "'");
    }
  }
  if (v.size() != 6) throw std::runtime_error("--crop-box needs xmin,ymin,zmin,xmax,ymax,zmax (6 numbers), got " + std::to_string(v.size()));
  return v;
}

void runClean(CleanArgs a) {
  cloud::CleanOptions& o = a.options;
  if (!a.crop_box.empty()) o.crop = "box", o.crop_box = parseBox(a.crop_box);
  // The view crop needs the camera (--calib) and where it went (--trajectory); the path crop the trajectory.
  if (o.needsTrajectory() && (a.trajectory.empty() || (o.crop == "view" && a.calib.empty()))) {
    spdlog::warn("crop {} needs --trajectory{}: not cropped (crop none)", o.crop, o.crop == "view" ? " and --calib" : "");
    o.crop = "none";
  }
  cloud::CameraTrack track;
  if (o.needsTrajectory()) {
    track.T_world_imu = io::readTum(a.trajectory);
    if (!a.calib.empty()) track.calibration = loadCalibration(a.calib);
  }
  spdlog::info("reading {}", a.in);
  const io::PointCloud input = io::readCloud(a.in);
  const auto r = cloud::cleanCloud(input, o, o.needsTrajectory() ? &track : nullptr);
  io::writeCloud(a.out, r.cloud);
  const nlohmann::json j = {{"input", a.in}, {"output", a.out}, {"crop", o.crop}, {"input_points", r.input_points},
                            {"after_view_crop", r.after_view_crop}, {"after_pre_voxel", r.after_pre_voxel},
                            {"after_crop", r.after_crop}, {"after_sor", r.after_sor}, {"after_mls", r.after_mls},
                            {"after_voxel", r.after_voxel}, {"seconds", r.crop_voxel_s + r.seconds}};
  if (a.json) std::cout << j.dump(2) << "\n";
  else
    std::cout << fmt::format("{} points -> view crop {} -> pre-voxel {} -> path/box crop {} -> SOR {} -> MLS {} -> voxel {} "
                             "(crop {}); wrote {} ({:.1f} s)\n",
                             r.input_points, r.after_view_crop, r.after_pre_voxel, r.after_crop, r.after_sor,
                             r.after_mls, r.after_voxel, o.crop, a.out, r.crop_voxel_s + r.seconds);
}

}  // namespace

void addCleanCommand(CLI::App& app) {
  auto a = std::make_shared<CleanArgs>();
  cloud::CleanOptions& o = a->options;
  auto* cmd = app.add_subcommand("clean", "Clean a map as `crackscan run` does: view crop, pre-voxel, Statistical Outlier Removal, MLS smoothing, voxel thinning, normals");
  cmd->add_option("--in", a->in, "input cloud (.pcd or .ply)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", a->out, "output cloud (.pcd or .ply)")->required();
  cmd->add_option("--crop", o.crop, "view (needs --trajectory, --calib) | path (needs --trajectory) | box | none")
      ->check(CLI::IsMember({"view", "path", "box", "none"}))->capture_default_str();
  cmd->add_option("--trajectory", a->trajectory, "TUM T_world_imu of the map (crop view / path)")->check(CLI::ExistingFile);
  cmd->add_option("--calib", a->calib, "calibration YAML: the camera for crop view, T_imu_camera for the camera path")->check(CLI::ExistingFile);
  cmd->add_option("--view-depth", o.view_max_depth_m, "[m] crop view: seen within this depth")->capture_default_str();
  cmd->add_option("--crop-radius", o.crop_path_radius_m, "[m] crop path: within this of the camera path")->capture_default_str();
  cmd->add_option("--crop-box", a->crop_box, "keep points in xmin,ymin,zmin,xmax,ymax,zmax [m] (sets --crop box)");
  cmd->add_option("--pre-voxel", o.pre_voxel_m, "[m] voxel-centroid thinning before SOR/MLS (0 = off)")->capture_default_str();
  cmd->add_option("--sor-k", o.sor_k, "SOR neighbours (paper K = 60; 0 = off)")->capture_default_str();
  cmd->add_option("--sor-std", o.sor_std_ratio, "SOR N (paper N = 1)")->capture_default_str();
  cmd->add_option("--mls-radius", o.mls_radius_m, "[m] MLS search radius")->capture_default_str();
  cmd->add_option("--threads", o.threads, "threads of the crop, SOR and MLS (0 = all cores)")->capture_default_str();
  cmd->add_option("--mls-order", o.mls_order, "MLS polynomial order")->capture_default_str();
  cmd->add_flag("!--no-mls", o.mls, "skip MLS smoothing");
  cmd->add_option("--voxel", o.voxel_m, "[m] voxel thinning after MLS (0 = off)")->capture_default_str();
  cmd->add_flag("--json", a->json, "JSON output");
  cmd->callback([a] { runClean(*a); });
}

}  // namespace crackscan::app
