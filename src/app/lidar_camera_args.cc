#include "app/lidar_camera_args.h"

namespace crackscan::app {

void addLidarCameraOptions(CLI::App* lc, LidarCameraArgs* a) {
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
  lc->add_option("--candidates", a->map.candidates,
                 "map mode: images considered; the --frames best covered by the map at the guess are used (0: evenly spread)")
      ->capture_default_str();
  lc->add_option("--window", a->map.window_s, "map mode: scans within +-S seconds of each image [s]")->capture_default_str();
  lc->add_option("--voxel", a->map.voxel_m, "map mode: map voxel size [m]")->capture_default_str();
  lc->add_option("--out", a->out, "output calibration YAML")->required();
  lc->add_option("--report", a->report, "report folder (default: <out>_report)");
  lc->add_option("--working-width", a->working_width, "[px] images wider than this are scaled down to it first (blur and points are sized for it)")
      ->check(CLI::Range(64, 100000))->capture_default_str();
  lc->add_option("--image-scale", a->image_scale, "resize images (and intrinsics) by this factor instead of --working-width")
      ->check(CLI::Range(0.05, 1.0));
  auto& o = a->o;
  lc->add_option("--blur", o.blur_sigmas_px, "coarse-to-fine Gaussian blur sigmas [px of the working image]")
      ->delimiter(',')->capture_default_str();
  lc->add_option("--occlusion", a->occlusion,
                 "z-buffer test: reference-and-every-pose (also once at the guess with all points) | every-pose | none")
      ->check(CLI::IsMember({"reference-and-every-pose", "every-pose", "none"}))
      ->capture_default_str();
  lc->add_option("--bins", o.nid.bins, "NID histogram bins")->capture_default_str();
  lc->add_option("--max-points", a->max_points,
                 "random subset of points kept per frame (0: 120000 shared by the frames, at least 15000 each)")
      ->capture_default_str();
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
  lc->add_option("--min-overlap", o.min_overlap,
                 "poses that see less than this share of the guess's points cost the shortfall on top")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  lc->add_option("--tolerance-deg", o.observability.tolerance_rotation_deg,
                 "an axis is observed when the refined starts agree within this [deg]")->capture_default_str();
  lc->add_option("--tolerance-m", o.observability.tolerance_translation_m,
                 "an axis is observed when the refined starts agree within this [m]")->capture_default_str();
  lc->add_flag("--no-hold", a->no_hold, "move axes that are not observed too (default: they keep the guess's value)");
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
}

}  // namespace crackscan::app
