// `crackscan eval semantic`: crack-point precision / recall / IoU of a fused cloud against the
// simulator's ground truth (src/fusion/semantic_eval.h), colour error against the scene albedo.
#include <nlohmann/json.hpp>

#include <filesystem>
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "fusion/semantic_eval.h"
#include "io/pcd.h"
#include "io/ply.h"
#include "lio/gt_frame.h"
#include "sim/raycast_view.h"

namespace crackscan::app {
namespace {

namespace fs = std::filesystem;

struct SemanticArgs {
  std::string sem_cloud, gt_dir, scene_arg, sem_est, sem_align = "first";
  bool sem_json = false, sem_observed_only = false;
  double tol_mm = 0.0, ntol_mm = 10.0, class_radius_mm = 20.0, tolerant_mm = -1.0, resolvable_factor = 2.0;
  std::vector<double> edges{0.2, 0.5, 1.0};
};

}  // namespace

CLI::App* evalCommand(CLI::App& app) {
  try {
    return app.get_subcommand("eval");
  } catch (const CLI::OptionNotFound&) {
    auto* e = app.add_subcommand("eval", "Evaluate stage outputs against ground truth");
    e->require_subcommand(1);
    return e;
  }
}

void addEvalSemanticCommand(CLI::App& app) {
  auto* eval = evalCommand(app);
  auto* sem = eval->add_subcommand("semantic", "Crack-point precision/recall/IoU of a fused cloud against the simulator's GT");
  auto a = std::make_shared<SemanticArgs>();
  sem->add_option("--cloud", a->sem_cloud, "fused cloud (.ply/.pcd with crack_label, view_count)")->required()->check(CLI::ExistingFile);
  sem->add_option("--gt-dir", a->gt_dir, "simulator output folder (cracks.json)")->required()->check(CLI::ExistingDirectory);
  sem->add_option("--tolerance-mm", a->tol_mm, "[mm] widen the true footprint by this")->capture_default_str();
  sem->add_option("--tolerant-mm", a->tolerant_mm, "[mm] also report metrics at this tolerance (default: the median point spacing)");
  sem->add_option("--normal-tolerance-mm", a->ntol_mm, "[mm] max offset along the surface normal")->capture_default_str();
  sem->add_option("--class-radius-mm", a->class_radius_mm, "[mm] assign predicted points to the nearest crack within this")
      ->capture_default_str();
  sem->add_option("--width-edges", a->edges, "[mm] width class edges")->capture_default_str();
  sem->add_option("--resolvable-factor", a->resolvable_factor,
                  "'resolvable' crack points: width >= this x the local point spacing")
      ->capture_default_str();
  sem->add_option("--scene", a->scene_arg, "scene preset or YAML: colour error against the true albedo");
  sem->add_option("--align", a->sem_align, "frame relation for --est-trajectory: first (first pose) or se3 (Umeyama fit)")
      ->check(CLI::IsMember({"first", "se3"}))
      ->capture_default_str();
  sem->add_option("--est-trajectory", a->sem_est, "trajectory of an odometry-frame cloud: moves it into the GT frame")
      ->check(CLI::ExistingFile);
  sem->add_flag("--observed-only", a->sem_observed_only,
                "leave unobserved points out of every figure (recordings that see part of the object)");
  sem->add_flag("--json", a->sem_json, "JSON on stdout");
  sem->callback([a] {
    io::PointCloud cloud = io::readCloud(a->sem_cloud);
    if (!a->sem_est.empty()) {
      const Pose T_gt_est = lio::gtFromEstFrame(a->sem_est, a->gt_dir, a->sem_align);
      for (auto& p : cloud.xyz) p = (T_gt_est * p.cast<double>()).cast<float>();
    }
    const auto cracks = fusion::readGtCracks((fs::path(a->gt_dir) / "cracks.json").string());
    fusion::SemanticEvalOptions o;
    o.normal_tolerance_m = a->ntol_mm * 1e-3;
    o.class_radius_m = a->class_radius_mm * 1e-3;
    o.width_edges_mm = a->edges;
    o.resolvable_factor = a->resolvable_factor;
    o.observed_only = a->sem_observed_only;
    const fusion::SemanticEvalPair ev = fusion::evaluateSemanticAtTwoTolerances(
        cloud, cracks, o, a->tol_mm * 1e-3, a->tolerant_mm >= 0 ? a->tolerant_mm * 1e-3 : -1.0);
    const double spacing = ev.median_spacing_m;
    const auto &strict = ev.strict, &tolerant = ev.tolerant;
    const double tol2 = ev.tolerant_tolerance_m;
    nlohmann::json j{{"cloud", a->sem_cloud}, {"gt_dir", a->gt_dir}, {"cracks", cracks.size()},
                     {"median_point_spacing_mm", spacing * 1e3}, {"observed_only", a->sem_observed_only},
                     {"strict", fusion::toJson(strict, a->tol_mm * 1e-3, a->resolvable_factor)},
                     {"tolerant", fusion::toJson(tolerant, tol2, a->resolvable_factor)}};
    if (!a->scene_arg.empty()) {
      std::vector<std::uint8_t> pred;
      std::vector<std::uint16_t> vc;
      fusion::labelsFromCloud(cloud, &pred, &vc);
      const sim::Scene scene(std::make_shared<sim::SceneSpec>(sim::sceneSpecFromArg(a->scene_arg)));
      j["colour"] = fusion::toJson(fusion::colourError(fusion::rgbFromCloud(cloud), sim::albedoAtPoints(scene, cloud), vc));
    }
    if (a->sem_json) {
      std::cout << j.dump(2) << "\n";
      return;
    }
    auto print = [a](const char* label, const fusion::SemanticMetrics& m, double tol) {
      std::cout << label << " (tolerance " << tol * 1e3 << " mm): crack IoU " << m.all.iou << ", precision "
                << m.all.precision << ", recall " << m.all.recall << " (GT " << m.gt_crack_points << ", predicted "
                << m.predicted_crack_points << " of " << m.points << " points; observed " << m.observed_fraction * 100
                << " %)\n";
      for (const auto& c : m.by_width)
        std::cout << "  " << c.name << ": GT " << c.gt_points << ", IoU " << c.m.iou << ", P " << c.m.precision
                  << ", R " << c.m.recall << ", local spacing " << c.median_spacing_mm << " mm, resolvable GT "
                  << c.resolvable_gt_points << "\n";
      std::cout << "  resolvable (width >= " << a->resolvable_factor << " x local spacing): GT " << m.resolvable_gt_points
                << ", IoU " << m.resolvable.iou << ", P " << m.resolvable.precision << ", R " << m.resolvable.recall
                << " (spacing near cracks " << m.median_spacing_near_cracks_mm << " mm)\n";
    };
    std::cout << "median point spacing " << spacing * 1e3 << " mm\n";
    print("strict", strict, a->tol_mm * 1e-3);
    print("tolerant", tolerant, tol2);
    if (j.contains("colour"))
      std::cout << "colour MAE " << j["colour"]["mae_255"].get<double>() << " (after gain "
                << j["colour"]["mae_after_gain_255"].get<double>() << ") over " << j["colour"]["points"].get<std::size_t>()
                << " points\n";
  });
}

}  // namespace crackscan::app
