// `crackscan calib lidar-camera`: targetless NID refinement of T_lidar_camera. Parse, call src/calib.
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

#include "app/commands.h"
#include "app/json_util.h"
#include "calib/lidar_camera.h"
#include "calib/lidar_map.h"
#include "calib/refine_trials.h"
#include "calib/report_io.h"
#include "core/atomic_file.h"
#include "core/calibration.h"

namespace crackscan::app {
namespace {

struct LidarCameraArgs {
  calib::LidarCameraInputs in;
  std::string out, report, trajectory_frame = "imu", tum_order = "xyzw", truth, occlusion = "reference-and-every-pose";
  int trials = 0, overlay_width = 1280, overlay_frames = 3, max_points = 60000;
  double trial_deg = 1.0, trial_m = 0.05, image_scale = 1.0;
  bool json = false, no_landscape = false;
  calib::MapFrameOptions map;
  calib::LidarCameraOptions o;  // blur sigmas at full resolution, scaled with image_scale
};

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
  const CameraModel cam = calib::scaleFrames(frames, calib.camera, a.image_scale);
  for (double& s : a.o.blur_sigmas_px) s *= a.image_scale;
  a.o.max_points_per_frame = static_cast<std::size_t>(a.max_points);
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
    r = calibrator.refine(T_guess);
  }
  spdlog::info("NID {:.5f} at the guess -> {:.5f} refined ({} points in {} frames, {} evaluations); change {:.3f} deg, {:.1f} mm",
               r.nid_initial, r.nid_final, r.final_evaluation.points, r.final_evaluation.frames_used, r.evaluations,
               r.rotation_change_deg, 1000 * r.translation_change_m);
  j.update({{"nid_initial", r.nid_initial}, {"nid_final", r.nid_final}, {"points", r.final_evaluation.points},
            {"frames_used", r.final_evaluation.frames_used}, {"evaluations", r.evaluations},
            {"rotation_change_deg", r.rotation_change_deg}, {"translation_change_m", r.translation_change_m},
            {"T_lidar_camera", poseMatrixJson(r.T_lidar_camera)},
            {"T_camera_lidar", poseMatrixJson(r.T_lidar_camera.inverse())}});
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
  spdlog::info("wrote {} and the report in {}", a.out, report);
  if (a.json) std::cout << j.dump(2) << "\n";
}

}  // namespace

void addCalibLidarCameraCommand(CLI::App& calib) {
  auto* lc = calib.add_subcommand("lidar-camera",
                                  "Targetless refinement of T_lidar_camera: NID of LiDAR intensity vs image, Nelder-Mead");
  auto a = std::make_shared<LidarCameraArgs>();
  lc->add_option("--calib", a->in.calib, "calibration YAML with the initial T_lidar_camera (and camera)")->check(CLI::ExistingFile);
  lc->add_option("--pjlab-dir", a->in.pjlab_dir, "PJLab SensorsCalibration sample folder (JSON intrinsics/extrinsic, .pcd, .png)")
      ->check(CLI::ExistingDirectory);
  auto* scan = lc->add_option("--scan", a->in.scan, "single-scan mode: LiDAR scan (.pcd with intensity)")->check(CLI::ExistingFile);
  auto* image = lc->add_option("--image", a->in.image, "single-scan mode: image of the same moment")->check(CLI::ExistingFile);
  lc->add_option("--mask", a->in.mask, "optional mask image (white = usable pixels)")->check(CLI::ExistingFile);
  auto* rec = lc->add_option("--recording", a->in.recording, "map mode: recording (.bag or folder)")->check(CLI::ExistingPath);
  auto* traj = lc->add_option("--trajectory", a->in.trajectory, "map mode: TUM trajectory (T_world_imu unless --trajectory-frame lidar)")
                   ->check(CLI::ExistingFile);
  rec->needs(traj)->excludes(scan)->excludes(image);
  traj->needs(rec);
  scan->needs(image);
  lc->add_option("--trajectory-frame", a->trajectory_frame, "body frame of the trajectory")
      ->check(CLI::IsMember({"imu", "lidar"}))->capture_default_str();
  lc->add_option("--tum-order", a->tum_order, "quaternion order in the TUM file")->check(CLI::IsMember({"xyzw", "wxyz"}))->capture_default_str();
  lc->add_option("--frames", a->map.frames, "map mode: images used")->capture_default_str();
  lc->add_option("--window", a->map.window_s, "map mode: scans within +-S seconds of each image [s]")->capture_default_str();
  lc->add_option("--voxel", a->map.voxel_m, "map mode: map voxel size [m]")->capture_default_str();
  lc->add_option("--out", a->out, "output calibration YAML")->required();
  lc->add_option("--report", a->report, "report folder (default: <out>_report)");
  lc->add_option("--image-scale", a->image_scale, "resize images (and intrinsics) by this factor first")->check(CLI::Range(0.05, 1.0))->capture_default_str();
  auto& o = a->o;
  lc->add_option("--blur", o.blur_sigmas_px, "coarse-to-fine Gaussian blur sigmas [px at full resolution], e.g. 6,3,1")
      ->delimiter(',')->capture_default_str();
  lc->add_option("--occlusion", a->occlusion,
                 "z-buffer test: reference-and-every-pose (also once at the guess with all points) | every-pose | none")
      ->check(CLI::IsMember({"reference-and-every-pose", "every-pose", "none"}))
      ->capture_default_str();
  lc->add_option("--bins", o.nid.bins, "NID histogram bins")->capture_default_str();
  lc->add_option("--max-points", a->max_points, "random subset of points kept per frame")->capture_default_str();
  lc->add_option("--min-points", o.min_points, "frames with fewer projected points are skipped")->capture_default_str();
  lc->add_option("--starts", o.starts, "multi-start: the guess plus N-1 perturbed starts")->capture_default_str();
  lc->add_option("--carry", o.carry, "the best N coarse results are each refined through the finer levels")
      ->capture_default_str();
  lc->add_option("--start-deg", o.start_rotation_deg, "perturbation of the extra starts [deg]")->capture_default_str();
  lc->add_option("--start-m", o.start_translation_m, "perturbation of the extra starts [m]")->capture_default_str();
  lc->add_option("--max-deg", o.max_rotation_deg, "trust region: the result stays within this rotation of the guess [deg]")
      ->capture_default_str();
  lc->add_option("--max-m", o.max_translation_m, "trust region: the result stays within this translation of the guess [m]")
      ->capture_default_str();
  lc->add_option("--seed", o.seed, "seed of the perturbations")->capture_default_str();
  lc->add_option("--trials", a->trials, "self-check: refine from N random perturbations of the guess; result = medoid")->capture_default_str();
  lc->add_option("--trial-deg", a->trial_deg, "trial perturbation angle [deg]")->capture_default_str();
  lc->add_option("--trial-m", a->trial_m, "trial perturbation distance [m]")->capture_default_str();
  lc->add_option("--truth", a->truth, "calibration YAML with the true T_lidar_camera (simulations): errors are reported")
      ->check(CLI::ExistingFile);
  lc->add_option("--overlay-width", a->overlay_width, "overlay PNG width [px] (0 = image size)")->capture_default_str();
  lc->add_option("--overlay-frames", a->overlay_frames, "frames with overlay PNGs")->capture_default_str();
  lc->add_flag("--no-landscape", a->no_landscape, "skip the cost landscape (6 x 21 evaluations)");
  lc->add_flag("--json", a->json, "print the report as JSON");
  lc->callback([a] {
    if (a->in.calib.empty() && a->in.pjlab_dir.empty()) throw CLI::ValidationError("lidar-camera", "give --calib FILE or --pjlab-dir DIR");
    if (a->in.recording.empty() && a->in.pjlab_dir.empty() && (a->in.scan.empty() || a->in.image.empty()))
      throw CLI::ValidationError("lidar-camera", "give --recording + --trajectory (map mode) or --scan + --image");
    runLidarCamera(*a);
  });
}

}  // namespace crackscan::app
