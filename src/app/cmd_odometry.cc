// `crackscan odometry`: lio::runRecordingOdometry, as the pipeline's odometry stage, with its defaults.
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "core/atomic_file.h"
#include "core/calibration.h"
#include "core/profile.h"
#include "core/progress.h"
#include "io/tum.h"
#include "lio/outputs.h"
#include "lio/recording_odometry.h"

namespace crackscan::app {
namespace {

struct OdometryArgs {
  std::string recording, calib, out, config, map_format = "pcd", trajectory, tum_order = "xyzw";
  bool json = false, no_dense = false, no_camera = false;
};

io::TumOrder order(const std::string& s) { return s == "wxyz" ? io::TumOrder::kWxyz : io::TumOrder::kXyzw; }

// Peak resident set size of this process [MiB] (core/profile.h).
double peakRssMiB() { return static_cast<double>(peakRssBytes()) / (1024.0 * 1024.0); }

void runOdometryCommand(const OdometryArgs& a) {
  const Calibration calib = loadCalibration(a.calib);
  lio::RecordingOdometryOptions o;  // the close-range defaults `crackscan run` uses
  if (!a.config.empty()) o.lio = lio::loadLioOptions(a.config, o.lio);
  if (a.no_dense) o.lio.keep_dense_points = false;
  o.imu_acc_in_g = calib.imu_acc_in_g;
  if (a.no_camera) o.lio.visual_aid = false;
  o.camera = calib;  // the camera aid reads the images (odometry option visual_aid)
  if (!a.trajectory.empty()) o.trajectory = io::readTum(a.trajectory, order(a.tum_order));
  spdlog::info("{} {}", o.trajectory.empty() ? "odometry on" : "mapping with the handed-in trajectory:", a.recording);
  // The dense map goes to disk scan by scan: a long recording's map is never held.
  std::unique_ptr<lio::DenseMapWriter> dense;
  if (o.lio.keep_dense_points) {
    ensureDirectory(a.out);
    dense = std::make_unique<lio::DenseMapWriter>(a.out + "/map_dense." + a.map_format, a.map_format);
    o.dense_sink = [&dense](const lio::DensePoints& d, std::uint32_t scan) { dense->add(d, scan); };
  }
  ProgressBar bar("odometry");
  const lio::RecordingOdometry r = lio::runRecordingOdometry(a.recording, calib.T_imu_lidar, o, bar.callback());
  bar.finish();
  const std::size_t dense_points = dense ? dense->close() : 0;
  if (dense && dense_points == 0) std::remove((a.out + "/map_dense." + a.map_format).c_str());  // no map, no file
  const lio::OdometryResult& res = r.odometry;
  for (const auto& w : r.read.warnings) spdlog::warn("{}", w);
  for (const auto& w : res.report.warnings) spdlog::warn("{}", w);
  const lio::OutputFiles files = lio::writeOdometryOutputs(
      a.out, res, a.map_format, dense && dense_points > 0 ? a.out + "/map_dense." + a.map_format : "");
  const double per_scan_ms = res.scans.empty() ? 0.0 : 1e3 * res.report.total_time_s / res.scans.size();
  std::vector<double> times;
  for (const auto& s : res.scans)
    if (s.status == lio::ScanStatus::kUpdated) times.push_back(s.time_ms);
  std::sort(times.begin(), times.end());
  const double median_ms = times.empty() ? 0.0 : times[times.size() / 2];
  const double rt = res.report.total_time_s > 0 ? res.report.data_duration_s / res.report.total_time_s : 0.0;
  if (a.json) {
    nlohmann::json j = lio::toJson(res.report);
    j["files"] = {{"trajectory_imu", files.trajectory_imu}, {"trajectory_lidar", files.trajectory_lidar},
                  {"scans_csv", files.stats_csv},           {"scans_json", files.stats_json},
                  {"dense_map", files.dense_map}};
    j["mode"] = r.handed_in ? "given-trajectory" : "odometry";
    j["dense_points"] = dense_points;
    j["mean_ms_per_scan"] = per_scan_ms;
    j["median_ms_per_updated_scan"] = median_ms;
    j["realtime_factor"] = rt;
    j["peak_rss_mib"] = peakRssMiB();
    std::cout << j.dump(2) << "\n";
    return;
  }
  const auto& rep = res.report;
  spdlog::info("{} of {} scans updated ({} ill-conditioned, {} IMU-only), {} skipped", rep.scans_updated, rep.scans_in,
               rep.scans_degenerate, rep.scans_no_update,
               rep.skipped_before_imu + rep.skipped_after_imu + rep.skipped_out_of_order + rep.skipped_empty +
                   rep.skipped_outside_trajectory);
  spdlog::info("{:.1f} ms per scan (median {:.1f} ms, {:.1f}x real time), {} dense points, peak memory {:.0f} MiB",
               per_scan_ms, median_ms, rt, dense_points, peakRssMiB());
  spdlog::info("wrote {} {} {} {} {}", files.trajectory_imu, files.trajectory_lidar, files.stats_csv, files.stats_json,
               files.dense_map);
}

}  // namespace

void addOdometryCommand(CLI::App& app) {
  auto* odo = app.add_subcommand("odometry", "LiDAR-inertial odometry (FAST-LIO2 method): trajectories, dense map, per-scan stats");
  auto a = std::make_shared<OdometryArgs>();
  odo->add_option("--recording", a->recording, "ROS1 bag or extractor folder")->required()->check(CLI::ExistingPath);
  odo->add_option("--calib", a->calib, "calibration YAML (T_imu_lidar, imu_acc_in_g)")->required()->check(CLI::ExistingFile);
  odo->add_option("--out", a->out, "output folder")->required();
  odo->add_option("--config", a->config, "odometry options YAML over the close-range defaults that `crackscan run` uses (docs/odometry.md)")->check(CLI::ExistingFile);
  odo->add_option("--trajectory", a->trajectory,
                  "hand in T_world_imu (TUM, IMU clock) from another odometry: the filter is skipped, scans are "
                  "undistorted and mapped with it")
      ->check(CLI::ExistingFile);
  odo->add_option("--tum-order", a->tum_order, "quaternion order of --trajectory: xyzw (TUM) or wxyz")
      ->check(CLI::IsMember({"xyzw", "wxyz"}))
      ->capture_default_str();
  odo->add_option("--map-format", a->map_format, "dense map format: pcd or ply")
      ->check(CLI::IsMember({"pcd", "ply"}))
      ->capture_default_str();
  odo->add_flag("--no-dense", a->no_dense, "do not collect / write the dense map");
  odo->add_flag("--no-camera", a->no_camera, "LiDAR and IMU only: no camera aid along the LiDAR's degenerate directions (= visual_aid: false)");
  odo->add_flag("--json", a->json, "print the run summary as JSON");
  odo->callback([a] { runOdometryCommand(*a); });
}

}  // namespace crackscan::app
