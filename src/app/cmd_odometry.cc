// `crackscan odometry` (LiDAR-inertial odometry) and `crackscan eval trajectory` (ATE / RPE).
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <iostream>

#include "app/commands.h"
#include "core/calibration.h"
#include "core/progress.h"
#include "io/recording.h"
#include "io/tum.h"
#include "lio/odometry.h"
#include "lio/options.h"
#include "lio/outputs.h"
#include "lio/trajectory_eval.h"

namespace crackscan::app {
namespace {

nlohmann::json ateJson(const lio::AteStats& a) {
  return {{"n", a.n},           {"rmse_m", a.rmse_m}, {"mean_m", a.mean_m},
          {"median_m", a.median_m}, {"max_m", a.max_m}, {"rot_rmse_deg", a.rot_rmse_deg}};
}

void addEvalCommand(CLI::App& app) {
  auto* eval = app.add_subcommand("eval", "Evaluate stage outputs against ground truth");
  eval->require_subcommand(1);
  auto* traj = eval->add_subcommand("trajectory", "ATE (raw and SE(3)-aligned) and RPE per metre of a TUM trajectory");
  static std::string est, gt, align = "se3", gt_order = "xyzw";
  static double rpe_delta = 1.0;
  static bool json = false;
  traj->add_option("--est", est, "estimated trajectory (TUM)")->required()->check(CLI::ExistingFile);
  traj->add_option("--gt", gt, "ground-truth trajectory (TUM)")->required()->check(CLI::ExistingFile);
  traj->add_option("--align", align, "se3 or none (which ATE is the headline; JSON has both)")
      ->check(CLI::IsMember({"se3", "none"}))
      ->capture_default_str();
  traj->add_option("--rpe-delta", rpe_delta, "[m] path length of the RPE windows")->capture_default_str();
  traj->add_option("--gt-order", gt_order, "quaternion order of --gt: xyzw (TUM) or wxyz (reference code)")
      ->check(CLI::IsMember({"xyzw", "wxyz"}))
      ->capture_default_str();
  traj->add_flag("--json", json, "JSON output");
  traj->callback([] {
    const Trajectory e = io::readTum(est);
    const Trajectory g = io::readTum(gt, gt_order == "wxyz" ? io::TumOrder::kWxyz : io::TumOrder::kXyzw);
    lio::TrajectoryEvalOptions o;
    o.align_se3 = align == "se3";
    o.rpe_delta_m = rpe_delta;
    const lio::TrajectoryEvalResult r = lio::evaluateTrajectory(e, g, o);
    const lio::AteStats& head = o.align_se3 ? r.ate_aligned : r.ate_raw;
    if (json) {
      nlohmann::json j;
      j["est"] = est;
      j["gt"] = gt;
      j["align"] = align;
      j["matched"] = r.matched;
      j["unmatched"] = r.unmatched;
      j["gt_length_m"] = r.gt_length_m;
      j["ate_rmse_m"] = head.rmse_m;
      j["ate_aligned"] = ateJson(r.ate_aligned);
      j["ate_raw"] = ateJson(r.ate_raw);
      j["rpe"] = {{"delta_m", r.rpe.delta_m},           {"pairs", r.rpe.pairs},
                  {"trans_rmse_m", r.rpe.trans_rmse_m}, {"trans_percent", r.rpe.trans_percent},
                  {"rot_deg_per_m", r.rpe.rot_deg_per_m}};
      std::vector<std::vector<double>> T(4, std::vector<double>(4));
      for (int i = 0; i < 4; ++i)
        for (int k = 0; k < 4; ++k) T[i][k] = r.T_gt_est.matrix()(i, k);
      j["T_gt_est"] = T;
      std::cout << j.dump(2) << "\n";
    } else {
      std::printf("matched %zu poses (%zu outside the ground truth), path %.3f m\n", r.matched, r.unmatched,
                  r.gt_length_m);
      std::printf("ATE (%s) RMSE %.2f mm, max %.2f mm, rotation RMSE %.3f deg\n", align.c_str(), 1e3 * head.rmse_m,
                  1e3 * head.max_m, head.rot_rmse_deg);
      std::printf("ATE raw %.2f mm, SE(3)-aligned %.2f mm\n", 1e3 * r.ate_raw.rmse_m, 1e3 * r.ate_aligned.rmse_m);
      std::printf("RPE over %.2f m: %.3f %% translation, %.4f deg/m rotation (%zu pairs)\n", r.rpe.delta_m,
                  r.rpe.trans_percent, r.rpe.rot_deg_per_m, r.rpe.pairs);
    }
  });
}

}  // namespace

void addOdometryCommand(CLI::App& app) {
  auto* odo = app.add_subcommand("odometry", "LiDAR-inertial odometry (FAST-LIO2 method): trajectories, dense map, per-scan stats");
  static std::string recording, calib_path, out_dir, config, map_format = "pcd";
  static bool json = false, no_dense = false;
  odo->add_option("--recording", recording, "ROS1 bag or extractor folder")->required()->check(CLI::ExistingPath);
  odo->add_option("--calib", calib_path, "calibration YAML (T_imu_lidar, imu_acc_in_g)")->required()->check(CLI::ExistingFile);
  odo->add_option("--out", out_dir, "output folder")->required();
  odo->add_option("--config", config, "odometry options YAML (docs/odometry.md)")->check(CLI::ExistingFile);
  odo->add_option("--map-format", map_format, "dense map format: pcd or ply")
      ->check(CLI::IsMember({"pcd", "ply"}))
      ->capture_default_str();
  odo->add_flag("--no-dense", no_dense, "do not collect / write the dense map");
  odo->add_flag("--json", json, "print the run summary as JSON");
  odo->callback([] {
    const Calibration calib = loadCalibration(calib_path);
    lio::LioOptions options = config.empty() ? lio::LioOptions{} : lio::loadLioOptions(config);
    if (no_dense) options.keep_dense_points = false;
    options.Check();
    io::ReadOptions ro;
    ro.read_images = false;
    ro.imu_acc_in_g = calib.imu_acc_in_g;
    spdlog::info("reading {}", recording);
    const io::Recording rec = io::readRecording(recording, ro);
    for (const auto& w : rec.report.warnings) spdlog::warn("{}", w);
    spdlog::info("{} scans, {} IMU samples", rec.scans.size(), rec.imu.size());
    ProgressBar bar("odometry");
    const lio::OdometryResult res = lio::runOdometry(rec.scans, rec.imu, calib.T_imu_lidar, options, bar.callback());
    bar.finish();
    for (const auto& w : res.report.warnings) spdlog::warn("{}", w);
    const lio::OutputFiles files = lio::writeOdometryOutputs(out_dir, res, map_format);
    const double per_scan_ms = res.scans.empty() ? 0.0 : 1e3 * res.report.total_time_s / res.scans.size();
    const double rt = res.report.total_time_s > 0 ? res.report.data_duration_s / res.report.total_time_s : 0.0;
    if (json) {
      nlohmann::json j = lio::toJson(res.report);
      j["files"] = {{"trajectory_imu", files.trajectory_imu}, {"trajectory_lidar", files.trajectory_lidar},
                    {"scans_csv", files.stats_csv},           {"scans_json", files.stats_json},
                    {"dense_map", files.dense_map}};
      j["dense_points"] = res.dense.p_world.size();
      j["mean_ms_per_scan"] = per_scan_ms;
      j["realtime_factor"] = rt;
      std::cout << j.dump(2) << "\n";
    } else {
      spdlog::info("{} of {} scans updated ({} ill-conditioned, {} IMU-only), {} skipped", res.report.scans_updated,
                   res.report.scans_in, res.report.scans_degenerate, res.report.scans_no_update,
                   res.report.skipped_before_imu + res.report.skipped_after_imu + res.report.skipped_out_of_order +
                       res.report.skipped_empty);
      spdlog::info("{:.1f} ms per scan ({:.1f}x real time), {} dense points", per_scan_ms, rt, res.dense.p_world.size());
      spdlog::info("wrote {} {} {} {} {}", files.trajectory_imu, files.trajectory_lidar, files.stats_csv,
                   files.stats_json, files.dense_map);
    }
  });
  addEvalCommand(app);
}

}  // namespace crackscan::app
