// `crackscan odometry` (LiDAR-inertial odometry) and `crackscan eval trajectory` (ATE / RPE).
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <sys/resource.h>

#include <algorithm>
#include <cstdio>
#include <deque>
#include <memory>
#include <iostream>

#include "app/commands.h"
#include "core/atomic_file.h"
#include "core/calibration.h"
#include "core/progress.h"
#include "io/recording.h"
#include "io/tum.h"
#include "lio/odometry.h"
#include "lio/options.h"
#include "lio/outputs.h"
#include "lio/trajectory_eval.h"
#include "lio/trajectory_map.h"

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

// Peak resident set size of this process [MiB] (Linux: ru_maxrss in KiB).
double peakRssMiB() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

}  // namespace

void addOdometryCommand(CLI::App& app) {
  auto* odo = app.add_subcommand("odometry", "LiDAR-inertial odometry (FAST-LIO2 method): trajectories, dense map, per-scan stats");
  static std::string recording, calib_path, out_dir, config, map_format = "pcd", trajectory, tum_order = "xyzw";
  static bool json = false, no_dense = false;
  odo->add_option("--recording", recording, "ROS1 bag or extractor folder")->required()->check(CLI::ExistingPath);
  odo->add_option("--calib", calib_path, "calibration YAML (T_imu_lidar, imu_acc_in_g)")->required()->check(CLI::ExistingFile);
  odo->add_option("--out", out_dir, "output folder")->required();
  odo->add_option("--config", config, "odometry options YAML over the close-range defaults that `crackscan run` uses (docs/odometry.md)")->check(CLI::ExistingFile);
  odo->add_option("--trajectory", trajectory,
                  "hand in T_world_imu (TUM, IMU clock) from another odometry: the filter is skipped, scans are "
                  "undistorted and mapped with it")
      ->check(CLI::ExistingFile);
  odo->add_option("--tum-order", tum_order, "quaternion order of --trajectory: xyzw (TUM) or wxyz")
      ->check(CLI::IsMember({"xyzw", "wxyz"}))
      ->capture_default_str();
  odo->add_option("--map-format", map_format, "dense map format: pcd or ply")
      ->check(CLI::IsMember({"pcd", "ply"}))
      ->capture_default_str();
  odo->add_flag("--no-dense", no_dense, "do not collect / write the dense map");
  odo->add_flag("--json", json, "print the run summary as JSON");
  odo->callback([] {
    const Calibration calib = loadCalibration(calib_path);
    // The same defaults as `crackscan run` (close-range settings), so both give the same trajectory.
    const lio::LioOptions defaults = lio::closeRangeOptions();
    lio::LioOptions options = config.empty() ? defaults : lio::loadLioOptions(config, defaults);
    if (no_dense) options.keep_dense_points = false;
    options.check();
    io::ReadOptions ro;
    ro.read_images = false;
    ro.imu_acc_in_g = calib.imu_acc_in_g;
    ensureDirectory(out_dir);
    // Streamed: scans are processed as they arrive and the dense map goes straight to disk, so
    // memory stays bounded by the (windowed) map, not by the recording's length.
    std::unique_ptr<lio::DenseMapWriter> dense;
    const std::string dense_path = out_dir + "/map_dense." + map_format;
    if (options.keep_dense_points) dense = std::make_unique<lio::DenseMapWriter>(dense_path, map_format);
    lio::OdometryResult res;
    std::vector<StampedPose> imu_poses, lidar_poses;
    auto collect = [&](lio::ScanOutput&& out) {
      res.scans.push_back(out.stats);
      if (!out.has_pose) return;
      for (const auto& p : out.imu_poses)
        if (imu_poses.empty() || p.t > imu_poses.back().t) imu_poses.push_back(p);
      if (lidar_poses.empty() || out.T_world_imu.t > lidar_poses.back().t) lidar_poses.push_back(out.T_world_imu);
      if (dense && !out.dense.p_world.empty()) dense->add(out.dense, static_cast<std::uint32_t>(out.stats.index));
    };
    std::size_t n_scans = 0, n_imu = 0;
    ProgressBar bar("odometry");
    io::ReadReport rr;
    if (!trajectory.empty()) {
      const Trajectory given =
          io::readTum(trajectory, tum_order == "wxyz" ? io::TumOrder::kWxyz : io::TumOrder::kXyzw);
      spdlog::info("mapping {} with the handed-in trajectory {} ({} poses); odometry skipped", recording, trajectory,
                   given.size());
      std::size_t outside = 0;
      io::RecordingHandlers h;
      h.on_scan = [&](const LidarScan& scan) {
        auto out = lio::undistortWithTrajectory(scan, n_scans++, given, calib.T_imu_lidar, options, &outside);
        ++res.report.scans_in;
        res.report.total_time_s += out.stats.time_ms * 1e-3;
        if (out.stats.status == lio::ScanStatus::kSkippedOutsideTrajectory) ++res.report.skipped_outside_trajectory;
        if (out.stats.status == lio::ScanStatus::kSkippedEmpty) ++res.report.skipped_empty;
        collect(std::move(out));
        bar.update(n_scans, 0);
      };
      rr = io::streamRecording(recording, h, ro);
      imu_poses = given.poses();
      res.report.points_outside_trajectory = outside;
      if (res.report.skipped_outside_trajectory)
        res.report.warnings.push_back(std::to_string(res.report.skipped_outside_trajectory) +
                                      " scan(s) end outside the given trajectory: skipped");
      if (outside) res.report.warnings.push_back(std::to_string(outside) + " point(s) outside the given trajectory dropped");
    } else {
      spdlog::info("odometry on {}", recording);
      lio::LidarInertialOdometry lio(options, calib.T_imu_lidar);
      // The reader interleaves kinds only roughly by time: a scan waits until the IMU covers it.
      std::deque<LidarScan> pending;
      TimeNs imu_first = 0, imu_last = 0;
      auto scanEnd = [](const LidarScan& s) {
        float m = 0;
        for (const auto& p : s.points) m = std::max(m, p.time_offset);
        return s.stamp + fromSeconds(m);
      };
      auto drain = [&](bool all) {
        // Also wait for the IMU initialisation window, as the batch run (runOdometry) does.
        const bool init_ready = n_imu > 0 && imu_last >= imu_first + fromSeconds(options.init_duration_s);
        while (!pending.empty() && (all || (init_ready && scanEnd(pending.front()) <= imu_last))) {
          collect(lio.processScan(pending.front(), n_scans++));
          pending.pop_front();
          bar.update(n_scans, 0);
        }
      };
      io::RecordingHandlers h;
      h.on_imu = [&](const ImuSample& s) {
        lio.addImu(s);
        if (n_imu == 0) imu_first = s.t;
        imu_last = std::max(imu_last, s.t);
        ++n_imu;
        drain(false);
      };
      h.on_scan = [&](const LidarScan& s) {
        pending.push_back(s);
        drain(false);
      };
      rr = io::streamRecording(recording, h, ro);
      drain(true);
      res.report = lio.report();
    }
    bar.finish();
    for (const auto& w : rr.warnings) spdlog::warn("{}", w);
    spdlog::info("{} scans, {} IMU samples", n_scans, n_imu);
    res.imu_trajectory = Trajectory(std::move(imu_poses));
    res.lidar_trajectory = Trajectory(std::move(lidar_poses));
    if (!res.lidar_trajectory.empty())
      res.report.data_duration_s = toSeconds(res.lidar_trajectory.endTime() - res.lidar_trajectory.startTime());
    lio::addRunWarnings(res.report);
    for (const auto& w : res.report.warnings) spdlog::warn("{}", w);
    std::size_t dense_points = 0;
    if (dense) dense_points = dense->close();
    const lio::OutputFiles files =
        lio::writeOdometryOutputs(out_dir, res, map_format, dense && dense_points ? dense_path : "");
    if (dense && !dense_points) std::remove(dense_path.c_str());
    const double per_scan_ms = res.scans.empty() ? 0.0 : 1e3 * res.report.total_time_s / res.scans.size();
    std::vector<double> times;
    for (const auto& s : res.scans)
      if (s.status == lio::ScanStatus::kUpdated) times.push_back(s.time_ms);
    std::sort(times.begin(), times.end());
    const double median_ms = times.empty() ? 0.0 : times[times.size() / 2];
    const double rt = res.report.total_time_s > 0 ? res.report.data_duration_s / res.report.total_time_s : 0.0;
    if (json) {
      nlohmann::json j = lio::toJson(res.report);
      j["files"] = {{"trajectory_imu", files.trajectory_imu}, {"trajectory_lidar", files.trajectory_lidar},
                    {"scans_csv", files.stats_csv},           {"scans_json", files.stats_json},
                    {"dense_map", files.dense_map}};
      j["mode"] = trajectory.empty() ? "odometry" : "given-trajectory";
      j["dense_points"] = dense_points;
      j["mean_ms_per_scan"] = per_scan_ms;
      j["median_ms_per_updated_scan"] = median_ms;
      j["realtime_factor"] = rt;
      j["peak_rss_mib"] = peakRssMiB();
      std::cout << j.dump(2) << "\n";
    } else {
      spdlog::info("{} of {} scans updated ({} ill-conditioned, {} IMU-only), {} skipped", res.report.scans_updated,
                   res.report.scans_in, res.report.scans_degenerate, res.report.scans_no_update,
                   res.report.skipped_before_imu + res.report.skipped_after_imu + res.report.skipped_out_of_order +
                       res.report.skipped_empty + res.report.skipped_outside_trajectory);
      spdlog::info("{:.1f} ms per scan (median {:.1f} ms, {:.1f}x real time), {} dense points, peak memory {:.0f} MiB",
                   per_scan_ms, median_ms, rt, dense_points, peakRssMiB());
      spdlog::info("wrote {} {} {} {} {}", files.trajectory_imu, files.trajectory_lidar, files.stats_csv,
                   files.stats_json, files.dense_map);
    }
  });
  addEvalCommand(app);
}

}  // namespace crackscan::app
