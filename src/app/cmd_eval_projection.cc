// `crackscan eval projection`: reference stations projected with the fused keyframes' poses
// against the true crack centre line (src/fusion/projection_check.h).
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <set>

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
    nlohmann::json ij;
    {
      std::ifstream f(a->pj_images);
      try {
        f >> ij;
      } catch (const std::exception& e) {
        throw std::runtime_error(a->pj_images + ": not JSON (" + e.what() + ")");
      }
    }
    std::vector<fusion::CheckView> views;
    std::size_t no_truth = 0;
    for (const auto& e : ij.at("images")) {
      if (e.value("status", "") != "fused" || !e.contains("T_world_camera")) continue;
      const std::string stamp = e.at("stamp").get<std::string>();
      // "<s>.<6 decimals>": whole microseconds (a double round trip can land 1 ns before the pose).
      const auto dot = stamp.find('.');
      const TimeNs t = std::stoll(stamp.substr(0, dot)) * kNsPerSecond +
                       (dot == std::string::npos ? 0 : std::stoll((stamp.substr(dot + 1) + "000000").substr(0, 6)) * 1000);
      const auto T_true = truth.tryAt(t);
      if (!T_true) {
        ++no_truth;
        continue;
      }
      const auto& jt = e["T_world_camera"]["t"];
      const auto& jq = e["T_world_camera"]["q_xyzw"];
      const Pose T_est = makePose(Quat(jq[3].get<double>(), jq[0].get<double>(), jq[1].get<double>(), jq[2].get<double>()),
                                  Vec3(jt[0].get<double>(), jt[1].get<double>(), jt[2].get<double>()));
      views.push_back({stamp, T_gt_est * T_est, *T_true});
    }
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
    std::vector<double> line, point;
    std::size_t within1 = 0;
    for (const auto& o : obs) {
      line.push_back(o.line_px);
      point.push_back(o.point_px);
      within1 += o.line_px <= 1.0;
    }
    auto dist = [](std::vector<double> v) {
      nlohmann::json j{{"n", v.size()}};
      if (v.empty()) return j;
      std::sort(v.begin(), v.end());
      j["median"] = v[v.size() / 2];
      j["p95"] = v[std::min(v.size() - 1, static_cast<std::size_t>(0.95 * v.size()))];
      j["max"] = v.back();
      return j;
    };
    std::set<int> seen;
    for (const auto& o : obs) seen.insert(o.station);
    const nlohmann::json j{{"images_json", a->pj_images},
                           {"keyframes", views.size()},
                           {"keyframes_without_truth", no_truth},
                           {"stations", stations.size()},
                           {"stations_seen", seen.size()},
                           {"observations", obs.size()},
                           {"occlusion_test", !a->pj_scene.empty()},
                           {"line_px", dist(line)},
                           {"point_px", dist(point)},
                           {"within_1px_fraction", obs.empty() ? 0.0 : static_cast<double>(within1) / obs.size()}};
    if (a->pj_json) {
      std::cout << j.dump(2) << "\n";
      return;
    }
    std::cout << fmt::format("{} keyframes, {} of {} stations seen, {} station-keyframe pairs\n", views.size(),
                             seen.size(), stations.size(), obs.size());
    if (!obs.empty())
      std::cout << fmt::format("distance to the true centre line [px]: median {:.3f}, 95 % {:.3f}, max {:.3f}; "
                               "{:.1f} % within 1 px\n",
                               j["line_px"]["median"].get<double>(), j["line_px"]["p95"].get<double>(),
                               j["line_px"]["max"].get<double>(), 100.0 * j["within_1px_fraction"].get<double>());
  });
}

}  // namespace crackscan::app
