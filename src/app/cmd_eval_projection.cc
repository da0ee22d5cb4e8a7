// `crackscan eval projection`: reference stations projected with the fused keyframes' poses
// against the true crack centre line (src/fusion/projection_check.h).
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "core/calibration.h"
#include "fusion/projection_check.h"
#include "fusion/semantic_eval.h"
#include "io/tum.h"
#include "lio/gt_frame.h"
#include "sim/raycast_view.h"

namespace crackscan::app {
namespace {

struct ProjectionArgs {
  std::string pj_images, pj_gt, pj_calib, pj_est, pj_scene, pj_align = "first";
  bool pj_json = false;
  double pj_half_mm = 20.0;
};

}  // namespace

void addEvalProjectionCommand(CLI::App& app) {
  namespace fs = std::filesystem;
  auto* eval = evalCommand(app);
  auto* proj = eval->add_subcommand(
      "projection", "Projection consistency: reference stations projected with the fused keyframes' poses vs the true crack centre line");
  auto a = std::make_shared<ProjectionArgs>();
  proj->add_option("--images-json", a->pj_images, "images.json of `crackscan fuse` (keyframe poses)")->required()->check(CLI::ExistingFile);
  proj->add_option("--gt-dir", a->pj_gt, "simulator output (stations.csv, cracks.json, gt_camera.tum, calibration.yaml)")
      ->required()->check(CLI::ExistingDirectory);
  proj->add_option("--calib", a->pj_calib, "calibration of the fused images (default: GT_DIR/calibration.yaml)")->check(CLI::ExistingFile);
  proj->add_option("--align", a->pj_align, "frame relation for --est-trajectory: first (first pose) or se3 (Umeyama fit)")
      ->check(CLI::IsMember({"first", "se3"}))
      ->capture_default_str();
  proj->add_option("--est-trajectory", a->pj_est, "the trajectory fusion used, if in the odometry frame (moves poses into the GT frame)")
      ->check(CLI::ExistingFile);
  proj->add_option("--scene", a->pj_scene, "scene preset or YAML: stations hidden behind other surfaces are not counted");
  proj->add_option("--line-half-length-mm", a->pj_half_mm, "[mm] centre-line piece around the station")->capture_default_str();
  proj->add_flag("--json", a->pj_json, "JSON on stdout");
  proj->callback([a] {
    const fs::path gt(a->pj_gt);
    const Calibration calib = loadCalibration(a->pj_calib.empty() ? (gt / "calibration.yaml").string() : a->pj_calib);
    const auto stations = fusion::readStations((gt / "stations.csv").string());
    const auto cracks = fusion::readGtCracks((gt / "cracks.json").string());
    const Trajectory truth = io::readTum((gt / "gt_camera.tum").string());
    const Pose T_gt_est = a->pj_est.empty() ? Pose::Identity() : lio::gtFromEstFrame(a->pj_est, a->pj_gt, a->pj_align);
    const fusion::FusedKeyframes kf = fusion::readFusedKeyframes(a->pj_images, truth, T_gt_est);
    const auto& views = kf.views;
    fusion::StationVisibility visible;
    std::shared_ptr<sim::Scene> scene;
    if (!a->pj_scene.empty()) {
      scene = std::make_shared<sim::Scene>(std::make_shared<sim::SceneSpec>(sim::sceneSpecFromArg(a->pj_scene)));
      visible = [scene](const fusion::Station& st, const Pose& T) {
        return sim::firstSurfaceIsPoint(*scene, T.translation(), st.p_world);
      };
    }
    fusion::ProjectionCheckOptions po;
    po.line_half_length_m = a->pj_half_mm * 1e-3;
    const auto obs = fusion::checkProjections(stations, cracks, views, calib.camera, po, visible);
    const fusion::ProjectionSummary sum = fusion::summarizeProjections(obs);
    const nlohmann::json j{{"images_json", a->pj_images},
                           {"keyframes", views.size()},
                           {"keyframes_without_truth", kf.without_truth},
                           {"stations", stations.size()},
                           {"stations_seen", sum.stations_seen},
                           {"observations", obs.size()},
                           {"occlusion_test", !a->pj_scene.empty()},
                           {"line_px", fusion::toJson(sum.line_px)},
                           {"point_px", fusion::toJson(sum.point_px)},
                           {"within_1px_fraction", sum.within_1px_fraction}};
    if (a->pj_json) {
      std::cout << j.dump(2) << "\n";
      return;
    }
    std::cout << fmt::format("{} keyframes, {} of {} stations seen, {} station-keyframe pairs\n", views.size(),
                             sum.stations_seen, stations.size(), obs.size());
    if (!obs.empty())
      std::cout << fmt::format("distance to the true centre line [px]: median {:.3f}, 95 % {:.3f}, max {:.3f}; "
                               "{:.1f} % within 1 px\n",
                               sum.line_px.median, sum.line_px.p95, sum.line_px.max, 100.0 * sum.within_1px_fraction);
  });
}

}  // namespace crackscan::app
