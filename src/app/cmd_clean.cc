#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <iostream>
#include <sstream>

#include "app/commands.h"
#include "cloud/clean.h"
#include "cloud/cloud_eval.h"
#include "app/gt_frame.h"
#include "core/pose.h"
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

struct EvalCloudArgs {
  std::string cloud, gt_dir, est_trajectory, align = "first";
  bool json = false;
  cloud::CloudEvalOptions options;
};

nlohmann::json distJson(const cloud::Distribution& d, double scale) {
  return {{"n", d.n}, {"mean", d.mean * scale}, {"median", d.median * scale}, {"p95", d.p95 * scale},
          {"max", d.max * scale}, {"rms", d.rms * scale}};
}

void runEvalCloud(const EvalCloudArgs& a) {
  namespace fs = std::filesystem;
  io::PointCloud c = io::readCloud(a.cloud);
  std::vector<cloud::GtPrimitive> gt;
  if (!a.gt_dir.empty()) gt = cloud::readGtPrimitives((fs::path(a.gt_dir) / "object.json").string());
  // An odometry map lives in the first IMU frame; the ground truth in the scene frame.
  Pose T_gt_est = Pose::Identity();
  if (!a.est_trajectory.empty()) {
    if (a.gt_dir.empty()) throw std::runtime_error("--est-trajectory needs --gt-dir (gt_body.tum)");
    T_gt_est = gtFromEstFrame(a.est_trajectory, a.gt_dir, a.align);
    for (auto& p : c.xyz) p = (T_gt_est * p.cast<double>()).cast<float>();
  }
  const cloud::CloudMetrics m = cloud::evaluateCloud(c.xyz, gt, a.options);
  nlohmann::json j{{"cloud", a.cloud},
                   {"gt_dir", a.gt_dir},
                   {"points", m.points},
                   {"object_points", m.object_points},
                   {"density_radius_mm", a.options.density_radius_m * 1e3},
                   {"roughness_radius_mm", a.options.roughness_radius_m * 1e3},
                   {"density_pts_per_m2", distJson(m.density_per_m2, 1.0)},
                   {"roughness_mm", distJson(m.roughness_m, 1e3)},
                   {"paper", {{"density_pts_per_m2", 3.17e6}, {"roughness_mm", 0.494}}}};
  if (!a.est_trajectory.empty()) j["T_gt_est_translation_m"] = {T_gt_est.translation().x(), T_gt_est.translation().y(), T_gt_est.translation().z()};
  if (m.gt_distance_m) j["gt_distance_mm"] = distJson(*m.gt_distance_m, 1e3);
  if (m.gt_distance_object_m) j["gt_distance_object_mm"] = distJson(*m.gt_distance_object_m, 1e3);
  nlohmann::json dims = nlohmann::json::array();
  for (const auto& d : m.dimensions)
    dims.push_back({{"primitive", d.primitive}, {"axis", d.axis}, {"measured", d.measured}, {"true_mm", d.true_m * 1e3},
                    {"measured_mm", d.measured_m * 1e3}, {"error_mm", d.error_m * 1e3},
                    {"error_percent", 100.0 * d.error_m / d.true_m}, {"normal_angle_deg", d.normal_angle_deg},
                    {"face_points", {d.points_a, d.points_b}}, {"face_rms_mm", {d.rms_a_m * 1e3, d.rms_b_m * 1e3}}});
  j["dimensions"] = dims;
  if (a.json) {
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << fmt::format("{} points ({} on the object)\n", m.points, m.object_points);
  std::cout << fmt::format("density within {} mm: median {:.3g} pts/m^2 (paper 3.17e6)\n",
                           a.options.density_radius_m * 1e3, m.density_per_m2.median);
  std::cout << fmt::format("roughness ({} mm): mean {:.3f} mm, median {:.3f} mm (paper 0.494 mm)\n",
                           a.options.roughness_radius_m * 1e3, 1e3 * m.roughness_m.mean, 1e3 * m.roughness_m.median);
  if (m.gt_distance_m)
    std::cout << fmt::format("distance to the true surfaces: mean {:.3f} mm, 95 % {:.3f} mm\n",
                             1e3 * m.gt_distance_m->mean, 1e3 * m.gt_distance_m->p95);
  if (m.gt_distance_object_m)
    std::cout << fmt::format("  object points: mean {:.3f} mm, 95 % {:.3f} mm\n", 1e3 * m.gt_distance_object_m->mean,
                             1e3 * m.gt_distance_object_m->p95);
  for (const auto& d : m.dimensions)
    if (!d.measured)
      std::cout << fmt::format("{} {}: not measured (face points {}/{})\n", d.primitive, d.axis, d.points_a, d.points_b);
    else
      std::cout << fmt::format("{} {}: {:.2f} mm (true {:.2f}, error {:+.3f} mm, faces {}/{} points, {:.3f} deg apart)\n",
                             d.primitive, d.axis, d.measured_m * 1e3, d.true_m * 1e3, d.error_m * 1e3, d.points_a,
                             d.points_b, d.normal_angle_deg);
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
  cmd->add_option("--threads", a.options.threads, "MLS threads (0 = all cores)")->capture_default_str();
  cmd->add_option("--mls-order", a.options.mls_order, "MLS polynomial order")->capture_default_str();
  cmd->add_flag("!--no-mls", a.options.mls, "skip MLS smoothing");
  cmd->add_option("--voxel", a.options.voxel_size, "[m] voxel thinning (0 = off)")->capture_default_str();
  cmd->add_flag("--json", a.json, "JSON output");
  cmd->callback([] { runClean(a); });

  // eval cloud: "eval" may already exist (odometry adds "eval trajectory").
  CLI::App* eval = nullptr;
  try {
    eval = app.get_subcommand("eval");
  } catch (const CLI::OptionNotFound&) {
    eval = app.add_subcommand("eval", "Evaluate results against ground truth");
    eval->require_subcommand(1);
  }
  static EvalCloudArgs e;
  auto* ec = eval->add_subcommand("cloud", "Cloud density, roughness, distance to the true surfaces, object dimensions");
  ec->add_option("--cloud", e.cloud, "cloud (.pcd or .ply)")->required()->check(CLI::ExistingFile);
  ec->add_option("--gt-dir", e.gt_dir, "simulator output folder (object.json; gt_body.tum for --est-trajectory)")
      ->check(CLI::ExistingDirectory);
  ec->add_option("--align", e.align, "frame relation for --est-trajectory: first (first pose) or se3 (Umeyama fit)")
      ->check(CLI::IsMember({"first", "se3"}))
      ->capture_default_str();
  ec->add_option("--est-trajectory", e.est_trajectory,
                 "odometry trajectory (TUM): moves the cloud from the first IMU frame into the GT frame")
      ->check(CLI::ExistingFile);
  static double density_mm = 10, rough_mm = 10;
  ec->add_option("--density-radius-mm", density_mm, "[mm] density neighbourhood (paper 10)")->capture_default_str();
  ec->add_option("--roughness-radius-mm", rough_mm, "[mm] local plane neighbourhood")->capture_default_str();
  ec->add_option("--max-queries", e.options.max_queries, "density/roughness at this many points (0 = all)")
      ->capture_default_str();
  ec->add_flag("--json", e.json, "JSON output");
  ec->callback([] {
    e.options.density_radius_m = density_mm * 1e-3;
    e.options.roughness_radius_m = rough_mm * 1e-3;
    runEvalCloud(e);
  });
}

}  // namespace crackscan::app
