#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <iostream>
#include <sstream>

#include "app/commands.h"
#include "cloud/clean.h"
#include "io/ply.h"
#include "io/tum.h"

namespace crackscan::app {
namespace {

struct CleanArgs {
  std::string in, out, crop_box, crop_path;
  bool json = false;
  cloud::CleanOptions options;
};

cloud::CropBox parseBox(const std::string& s) {
  std::stringstream ss(s);
  std::vector<double> v;
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    try {
      v.push_back(std::stod(cell));
    } catch (const std::exception&) {
      throw std::runtime_error("--crop-box: bad number '" + cell + "'");
    }
  }
  if (v.size() != 6) throw std::runtime_error("--crop-box needs xmin,ymin,zmin,xmax,ymax,zmax (6 numbers), got " + std::to_string(v.size()));
  return {Eigen::Vector3d(v[0], v[1], v[2]), Eigen::Vector3d(v[3], v[4], v[5])};
}

void runClean(CleanArgs a) {
  if (!a.crop_box.empty()) a.options.crop_box = parseBox(a.crop_box);
  if (!a.crop_path.empty()) {
    for (const auto& p : io::readTum(a.crop_path).poses()) a.options.crop_path.push_back(p.T.translation());
  }
  spdlog::info("reading {}", a.in);
  const io::PointCloud input = io::readCloud(a.in);
  spdlog::info("cleaning {} points (SOR K={}, N={}; MLS radius {} m, order {})", input.size(),
               a.options.sor_k, a.options.sor_std_ratio, a.options.mls_radius, a.options.mls_order);
  const auto r = cloud::cleanCloud(input, a.options);
  io::writeCloud(a.out, r.cloud);
  const nlohmann::json j = {{"input", a.in}, {"output", a.out}, {"input_points", r.input_points},
                            {"after_crop", r.after_crop}, {"after_sor", r.after_sor},
                            {"after_mls", r.after_mls}, {"after_voxel", r.after_voxel},
                            {"seconds", r.seconds}};
  if (a.json) {
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << fmt::format("{} points -> crop {} -> SOR {} -> MLS {} -> voxel {}; wrote {} ({:.1f} s)\n",
                             r.input_points, r.after_crop, r.after_sor, r.after_mls, r.after_voxel,
                             a.out, r.seconds);
  }
}

}  // namespace

void addCleanCommand(CLI::App& app) {
  static CleanArgs a;
  auto* cmd = app.add_subcommand("clean", "Clean a map: crop, Statistical Outlier Removal, MLS smoothing, voxel thinning, normals");
  cmd->add_option("--in", a.in, "input cloud (.pcd or .ply)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", a.out, "output cloud (.pcd or .ply)")->required();
  cmd->add_option("--crop-box", a.crop_box, "keep points in xmin,ymin,zmin,xmax,ymax,zmax [m]");
  cmd->add_option("--crop-path", a.crop_path, "TUM trajectory: keep points within --crop-radius of it")->check(CLI::ExistingFile);
  cmd->add_option("--crop-radius", a.options.crop_path_radius, "[m]")->capture_default_str();
  cmd->add_option("--sor-k", a.options.sor_k, "SOR neighbours (paper K = 60; 0 = off)")->capture_default_str();
  cmd->add_option("--sor-std", a.options.sor_std_ratio, "SOR N (paper N = 1)")->capture_default_str();
  cmd->add_option("--mls-radius", a.options.mls_radius, "[m] MLS search radius")->capture_default_str();
  cmd->add_option("--mls-order", a.options.mls_order, "MLS polynomial order")->capture_default_str();
  cmd->add_flag("!--no-mls", a.options.mls, "skip MLS smoothing");
  cmd->add_option("--voxel", a.options.voxel_size, "[m] voxel thinning (0 = off)")->capture_default_str();
  cmd->add_flag("--json", a.json, "JSON output");
  cmd->callback([] { runClean(a); });
}

}  // namespace crackscan::app
