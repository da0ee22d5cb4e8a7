// `crackscan calib lidar-camera`: targetless NID refinement of T_lidar_camera. Parse, call src/calib.
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <iostream>
#include <memory>
#include <optional>

#include "app/commands.h"
#include "app/json_util.h"
#include "app/lidar_camera_args.h"
#include "calib/lidar_camera.h"
#include "calib/refine_trials.h"
#include "core/atomic_file.h"
#include "core/calibration.h"

namespace crackscan::app {
namespace {

void runLidarCamera(LidarCameraArgs a) {
  const auto t_begin = std::chrono::steady_clock::now();
  a.in.tum_wxyz = a.tum_order == "wxyz";
  a.map.trajectory_frame = a.trajectory_frame == "lidar" ? calib::MapFrameOptions::TrajectoryFrame::kLidar
                                                         : calib::MapFrameOptions::TrajectoryFrame::kImu;
  calib::LidarCameraFrames in = calib::loadLidarCameraFrames(a.in, a.map);
  for (const auto& w : in.warnings) spdlog::warn("{}", w);
  if (!a.in.pjlab_dir.empty())
    spdlog::info("PJLab sample {}: {} + {} (the JSON 4x4 is T_camera_lidar; inverted to T_lidar_camera)",
                 a.in.pjlab_dir, in.scan, in.image);
  Calibration& calib = in.calib;
  auto& frames = in.frames;
  const bool map_mode = in.map_mode;
  if (map_mode)
    spdlog::info("map mode: {} of {} images usable, {} frames, points per frame: {}", in.map_report.images_usable,
                 in.map_report.images_total, frames.size(), fmt::join(in.map_report.points_per_frame, " "));
  else
    spdlog::info("single-scan mode: {} points, image {}x{}", frames[0].points_lidar.size(), frames[0].image.cols,
                 frames[0].image.rows);
  const double scale = a.image_scale > 0 ? a.image_scale
                                         : std::min(1.0, static_cast<double>(a.working_width) / calib.camera.width);
  const CameraModel cam = calib::scaleFrames(frames, calib.camera, scale);
  if (scale < 1.0) spdlog::info("images scaled by {:.3f} to {}x{} px", scale, cam.width, cam.height);
  a.o.hold_unobserved = !a.no_hold;
  a.o.max_points_per_frame =
      a.max_points > 0 ? static_cast<std::size_t>(a.max_points)
                       : std::max<std::size_t>(a.o.max_points_per_frame, 120000 / std::max<std::size_t>(1, frames.size()));
  using Occlusion = calib::LidarCameraOptions::Occlusion;
  a.o.occlusion = a.occlusion == "none" ? Occlusion::kNone
                  : a.occlusion == "every-pose" ? Occlusion::kEveryPose : Occlusion::kReferenceAndEveryPose;
  const Pose T_guess = calib.T_lidar_camera;
  calib::NidCalibrator calibrator(std::move(frames), cam, T_guess, a.o);

  nlohmann::json j{{"mode", map_mode ? "map" : "single-scan"}, {"frames", calibrator.frames().size()},
                   {"T_lidar_camera_initial", poseMatrixJson(T_guess)}};
  calib::LidarCameraResult r;
  std::optional<Pose> truth;
  if (!a.truth.empty()) truth = loadCalibration(a.truth).T_lidar_camera;
  if (a.trials > 0) {
    spdlog::info("{} trials from perturbations of {} deg / {} m around the guess", a.trials, a.trial_deg, a.trial_m);
    const auto t = calib::refineByTrials(calibrator, T_guess, a.trials, a.trial_deg, a.trial_m, a.o.seed, truth);
    for (std::size_t i = 0; i < t.trials.trials.size(); ++i)
      spdlog::info("trial: NID {:.5f} -> {:.5f}{}", t.trials.trials[i].nid_initial, t.trials.trials[i].nid_final,
                   truth ? fmt::format(", error {:.4f} deg {:.2f} mm", t.rotation_error_deg[i], 1000 * t.translation_error_m[i])
                         : std::string());
    calib::addTrialsJson(t, j);
    spdlog::info("trials agree within {:.4f} deg / {:.2f} mm (max pairwise)", t.trials.max_pairwise_rotation_deg,
                 1000 * t.trials.max_pairwise_translation_m);
    if (truth)
      spdlog::info("error vs truth: rotation median {:.4f} worst {:.4f} deg; translation median {:.2f} worst {:.2f} mm",
                   j["rotation_error_deg"]["median"].get<double>(), j["rotation_error_deg"]["worst"].get<double>(),
                   1000 * j["translation_error_m"]["median"].get<double>(),
                   1000 * j["translation_error_m"]["worst"].get<double>());
    r = t.result;
  } else {
    r = calibrator.refine(T_guess, [](const calib::RefineProgress& p) {
      if (p.step == "done") return;
      spdlog::info("refining: {} (run {} of {}, {} evaluations, {:.0f} s{})", p.step, p.done + 1, p.total, p.evaluations,
                   p.elapsed_s, p.done > 0 ? fmt::format(", about {:.0f} s left", p.remaining_s) : std::string());
    });
  }
  if (r.observability_assessed) {
    for (const auto& ax : r.observability.axes) {
      const bool rot = ax.name[0] == 'r';
      spdlog::info("axis {}: {}; starts agree within {:.3g} {}, split halves within {:.3g}, cost resolution {}", ax.name,
                   ax.observed ? "observed" : ax.passed ? "NOT observed (its own checks pass; other axes fail)" : "NOT observed", rot ? ax.start_spread : 1000 * ax.start_spread,
                   rot ? "deg" : "mm", rot ? ax.subset_spread : 1000 * ax.subset_spread,
                   std::isfinite(ax.resolution) ? fmt::format("{:.3g} {}", rot ? ax.resolution : 1000 * ax.resolution, rot ? "deg" : "mm")
                                                : std::string("none (the cost does not rise inside the box)"));
    }
  }
  for (const auto& w : r.warnings) spdlog::warn("lidar-camera: {}", w);
  spdlog::info("NID {:.5f} at the guess -> {:.5f} refined ({} points in {} frames, {} evaluations); change {:.3f} deg, {:.1f} mm",
               r.nid_initial, r.nid_final, r.final_evaluation.points, r.final_evaluation.frames_used, r.evaluations,
               r.rotation_change_deg, 1000 * r.translation_change_m);
  j.update({{"nid_initial", r.nid_initial}, {"nid_final", r.nid_final}, {"points", r.final_evaluation.points},
            {"frames_used", r.final_evaluation.frames_used}, {"evaluations", r.evaluations},
            {"rotation_change_deg", r.rotation_change_deg}, {"translation_change_m", r.translation_change_m},
            {"T_lidar_camera", poseMatrixJson(r.T_lidar_camera)},
            {"T_camera_lidar", poseMatrixJson(r.T_lidar_camera.inverse())}});
  j["warnings"] = r.warnings;
  j["starts_agreement"] = {{"refined_starts", r.finals.size()},
                           {"max_pairwise_rotation_deg", r.starts_max_rotation_deg},
                           {"max_pairwise_translation_m", r.starts_max_translation_m}};
  if (r.observability_assessed) {
    nlohmann::json axes = nlohmann::json::array();
    for (const auto& ax : r.observability.axes)
      axes.push_back({{"axis", ax.name}, {"observed", ax.observed}, {"passed", ax.passed},
                      {"resolution", std::isfinite(ax.resolution) ? nlohmann::json(ax.resolution) : nlohmann::json(nullptr)},
                      {"start_spread", ax.start_spread}, {"subset_spread", ax.subset_spread},
                      {"unit", ax.name[0] == 'r' ? "deg" : "m"}});
    j["observability"] = {{"axes", axes},
                          {"all_observed", r.observability.allObserved()},
                          {"not_observed", r.observability.unobservedAxes()},
                          {"held_at_guess", a.o.hold_unobserved && !r.observability.allObserved()},
                          {"agreeing_starts", r.observability.agreeing_starts},
                          {"fit_residual", r.observability.fit_residual},
                          {"tolerance_rotation_deg", a.o.observability.tolerance_rotation_deg},
                          {"tolerance_translation_m", a.o.observability.tolerance_translation_m}};
    j["T_lidar_camera_optimum"] = poseMatrixJson(r.T_optimum);
  }
  if (truth) {
    j["result_rotation_error_deg"] = calib::rotationDifferenceDeg(r.T_lidar_camera, *truth);
    j["result_translation_error_m"] = calib::translationDifferenceM(r.T_lidar_camera, *truth);
  }
  const std::string report = calib::reportDir(a.out, a.report);
  ensureDirectory(report);
  const nlohmann::json jl = calib::writeLidarCameraReportFiles(calibrator, T_guess, r.T_lidar_camera, report,
                                                               a.overlay_frames, a.overlay_width, !a.no_landscape);
  if (!a.no_landscape) j["landscape"] = jl;
  j["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_begin).count();
  j["report_dir"] = report;
  writeFileAtomically((std::filesystem::path(report) / "report.json").string(), j.dump(2) + "\n");
  calib.T_lidar_camera = r.T_lidar_camera;
  saveCalibration(calib, a.out);
  {
    // The verdict travels with the file: a comment block at its end (YAML readers skip it).
    std::ifstream in(a.out);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    text += fmt::format("# T_lidar_camera refined by `crackscan calib lidar-camera` (report: {}/report.json)\n", report);
    if (r.observability_assessed)
      text += r.observability.allObserved()
                  ? std::string("# observability: every axis observed (the refined starts agree)\n")
                  : fmt::format("# observability: NOT observed: {}{}\n", r.observability.unobservedAxes(),
                                a.o.hold_unobserved ? " (kept at the guess)" : " (moved anyway: --no-hold)");
    for (const auto& w : r.warnings)
      if (w.rfind("not observed", 0) != 0) text += "# warning: " + w + "\n";  // that one is the line above
    writeFileAtomically(a.out, text);
  }
  spdlog::info("wrote {} and the report in {}", a.out, report);
  if (a.json) std::cout << j.dump(2) << "\n";
}

}  // namespace

void addCalibLidarCameraCommand(CLI::App& calib) {
  auto* lc = calib.add_subcommand("lidar-camera",
                                  "Targetless refinement of T_lidar_camera: NID of LiDAR intensity vs image, Nelder-Mead");
  auto a = std::make_shared<LidarCameraArgs>();
  addLidarCameraOptions(lc, a.get());
  lc->callback([a] {
    if (a->in.calib.empty() && a->in.pjlab_dir.empty()) throw CLI::ValidationError("lidar-camera", "give --calib FILE or --pjlab-dir DIR");
    if (a->in.recording.empty() && a->in.pjlab_dir.empty() && (a->in.scan.empty() || a->in.image.empty()))
      throw CLI::ValidationError("lidar-camera", "give --recording + --trajectory (map mode) or --scan + --image");
    runLidarCamera(*a);
  });
}

}  // namespace crackscan::app
