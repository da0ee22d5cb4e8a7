// `crackscan eval cloud`: density, roughness, distance to the true surfaces, object dimensions
// (cloud::evaluateCloud).
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "cloud/cloud_eval.h"
#include "io/ply.h"
#include "lio/gt_frame.h"

namespace crackscan::app {
namespace {

struct EvalCloudArgs {
  std::string cloud, gt_dir, est_trajectory, align = "first";
  double density_mm = 10, roughness_mm = 10;
  bool json = false;
  cloud::CloudEvalOptions options;
};

nlohmann::json distJson(const cloud::Distribution& d, double scale) {
  return {{"n", d.n}, {"mean", d.mean * scale}, {"median", d.median * scale}, {"p95", d.p95 * scale},
          {"max", d.max * scale}, {"rms", d.rms * scale}};
}

void runEvalCloud(EvalCloudArgs a) {
  namespace fs = std::filesystem;
  a.options.density_radius_m = a.density_mm * 1e-3;
  a.options.roughness_radius_m = a.roughness_mm * 1e-3;
  io::PointCloud c = io::readCloud(a.cloud);
  std::vector<cloud::GtPrimitive> gt;
  if (!a.gt_dir.empty()) gt = cloud::readGtPrimitives((fs::path(a.gt_dir) / "object.json").string());
  // An odometry map lives in the first IMU frame; the ground truth in the scene frame.
  Pose T_gt_est = Pose::Identity();
  if (!a.est_trajectory.empty()) {
    if (a.gt_dir.empty()) throw std::runtime_error("--est-trajectory needs --gt-dir (gt_body.tum)");
    T_gt_est = lio::gtFromEstFrame(a.est_trajectory, a.gt_dir, a.align);
    for (auto& p : c.xyz) p = (T_gt_est * p.cast<double>()).cast<float>();
  }
  const cloud::CloudMetrics m = cloud::evaluateCloud(c.xyz, gt, a.options);
  nlohmann::json j{{"cloud", a.cloud}, {"gt_dir", a.gt_dir}, {"points", m.points}, {"object_points", m.object_points},
                   {"density_radius_mm", a.density_mm}, {"roughness_radius_mm", a.roughness_mm},
                   {"density_pts_per_m2", distJson(m.density_per_m2, 1.0)}, {"roughness_mm", distJson(m.roughness_m, 1e3)},
                   {"paper", {{"density_pts_per_m2", 3.17e6}, {"roughness_mm", 0.494}}}};
  const Vec3 t = T_gt_est.translation();
  if (!a.est_trajectory.empty()) j["T_gt_est_translation_m"] = {t.x(), t.y(), t.z()};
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
  std::cout << fmt::format("{} points ({} on the object)\ndensity within {} mm: median {:.3g} pts/m^2 (paper 3.17e6)\n"
                           "roughness ({} mm): mean {:.3f} mm, median {:.3f} mm (paper 0.494 mm)\n",
                           m.points, m.object_points, a.density_mm, m.density_per_m2.median, a.roughness_mm,
                           1e3 * m.roughness_m.mean, 1e3 * m.roughness_m.median);
  if (m.gt_distance_m)
    std::cout << fmt::format("distance to the true surfaces: mean {:.3f} mm, 95 % {:.3f} mm\n",
                             1e3 * m.gt_distance_m->mean, 1e3 * m.gt_distance_m->p95);
  if (m.gt_distance_object_m)
    std::cout << fmt::format("  object points: mean {:.3f} mm, 95 % {:.3f} mm\n", 1e3 * m.gt_distance_object_m->mean,
                             1e3 * m.gt_distance_object_m->p95);
  for (const auto& d : m.dimensions)
    std::cout << (d.measured ? fmt::format("{} {}: {:.2f} mm (true {:.2f}, error {:+.3f} mm, faces {}/{} points, {:.3f} deg apart)\n",
                                           d.primitive, d.axis, d.measured_m * 1e3, d.true_m * 1e3, d.error_m * 1e3,
                                           d.points_a, d.points_b, d.normal_angle_deg)
                             : fmt::format("{} {}: not measured (face points {}/{})\n", d.primitive, d.axis, d.points_a,
                                           d.points_b));
}

}  // namespace

void addEvalCloudCommand(CLI::App& app) {
  auto e = std::make_shared<EvalCloudArgs>();
  auto* ec = evalCommand(app)->add_subcommand("cloud", "Cloud density, roughness, distance to the true surfaces, object dimensions");
  ec->add_option("--cloud", e->cloud, "cloud (.pcd or .ply)")->required()->check(CLI::ExistingFile);
  ec->add_option("--gt-dir", e->gt_dir, "simulator output folder (object.json; gt_body.tum for --est-trajectory)")
      ->check(CLI::ExistingDirectory);
  ec->add_option("--align", e->align, "frame relation for --est-trajectory: first (first pose) or se3 (Umeyama fit)")
      ->check(CLI::IsMember({"first", "se3"}))
      ->capture_default_str();
  ec->add_option("--est-trajectory", e->est_trajectory,
                 "odometry trajectory (TUM): moves the cloud from the first IMU frame into the GT frame")
      ->check(CLI::ExistingFile);
  ec->add_option("--density-radius-mm", e->density_mm, "[mm] density neighbourhood (paper 10)")->capture_default_str();
  ec->add_option("--roughness-radius-mm", e->roughness_mm, "[mm] local plane neighbourhood")->capture_default_str();
  ec->add_option("--max-queries", e->options.max_queries, "density/roughness at this many points (0 = all)")
      ->capture_default_str();
  ec->add_flag("--json", e->json, "JSON output");
  ec->callback([e] { runEvalCloud(*e); });
}

}  // namespace crackscan::app
