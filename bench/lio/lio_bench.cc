// Benchmark / diagnostics of the odometry on the analytic room scene (not a test: prints figures).
// Usage: lio_bench [DURATION_S] [SCAN_VOXEL_M|close] [MAP_VOXEL_M] [AZIMUTH_STEPS] [NOISE] [flags]
//   "close": the pipeline's close-range options (lio::closeRangeOptions), as shipped.
//   Flags (--help) override single LioOptions fields after that.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include <sys/resource.h>

#include "lio/odometry.h"
#include "lio/synthetic.h"
#include "lio/trajectory_eval.h"

using namespace crackscan;
using namespace crackscan::lio;

int main(int argc, char** argv) {
  CLI::App app{"Odometry on the analytic room scene (lio/synthetic.h): per-scan table, step times, ATE / RPE"};
  double duration = 5.0;
  std::string scan_voxel;
  double map_voxel = -1;
  int azimuth_steps = -1, noise = 1;
  app.add_option("duration", duration, "[s] simulated time")->capture_default_str();
  app.add_option("scan_voxel", scan_voxel,
                 "[m] scan voxel, or 'close' for lio::closeRangeOptions() (default: LioOptions{})");
  app.add_option("map_voxel", map_voxel, "[m] map voxel (not with 'close')");
  app.add_option("azimuth_steps", azimuth_steps, "LiDAR steps per revolution (default: the rig's 2000)");
  app.add_option("noise", noise, "bits: 1 range noise, 2 IMU white noise, 4 IMU biases; 1 alone means all (7)")
      ->capture_default_str();
  double spread = 0, thresh = 0, sigma = 0, cell = 0, research = 0;
  int knn = 0, max_points = 0, iters = 0;
  auto* o_spread = app.add_option("--plane-min-spread-m", spread, "[m] LioOptions.plane_min_spread_m");
  auto* o_knn = app.add_option("--knn", knn, "LioOptions.knn");
  auto* o_points = app.add_option("--max-update-points", max_points, "LioOptions.max_update_points");
  auto* o_thresh = app.add_option("--plane-threshold-m", thresh, "[m] LioOptions.plane_threshold_m");
  auto* o_sigma = app.add_option("--point-sigma-m", sigma, "[m] LioOptions.point_sigma_m");
  auto* o_iters = app.add_option("--max-iterations", iters, "LioOptions.max_iterations");
  auto* o_cell = app.add_option("--map-cell-m", cell, "[m] LioOptions.map_cell_m");
  auto* o_research = app.add_option("--research-trans-m", research, "[m] LioOptions.research_trans_m");
  bool no_smooth = false;
  app.add_flag("--no-smooth", no_smooth, "LioOptions.smooth = false (the causal filter only)");
  CLI11_PARSE(app, argc, argv);

  const bool close = scan_voxel == "close";
  LioOptions o = close ? closeRangeOptions() : LioOptions{};
  if (!close) {
    if (!scan_voxel.empty()) o.scan_voxel_m = std::atof(scan_voxel.c_str());
    if (map_voxel >= 0) o.map_voxel_m = map_voxel;
    o.map_cell_m = std::max(o.map_cell_m, 3 * o.map_voxel_m);
    o.plane_max_neighbor_m = std::max(o.plane_max_neighbor_m, 5 * o.map_voxel_m);
    o.plane_threshold_m = std::max(o.plane_threshold_m, o.map_voxel_m);
    o.plane_min_spread_m = 0.25 * o.map_voxel_m;
  }
  if (o_spread->count()) o.plane_min_spread_m = spread;
  if (o_knn->count()) o.knn = knn;
  if (o_points->count()) o.max_update_points = max_points;
  if (o_thresh->count()) o.plane_threshold_m = thresh;
  if (o_sigma->count()) o.point_sigma_m = sigma;
  if (o_iters->count()) o.max_iterations = iters;
  if (o_cell->count()) o.map_cell_m = cell;
  if (o_research->count()) o.research_trans_m = research;
  if (no_smooth) o.smooth = false;
  std::printf("options: %s, scan voxel %.3f m, map voxel %.3f m, cell %.3f m, knn %d, update points %d\n",
              close ? "close-range" : "custom", o.scan_voxel_m, o.map_voxel_m, o.map_cell_m, o.knn, o.max_update_points);
  synthetic::RigSpec rig;
  rig.T_imu_lidar = synthetic::referenceTimuLidar();
  if (azimuth_steps > 0) rig.azimuth_steps = azimuth_steps;
  const int bits = noise == 1 ? 7 : noise;
  if (bits & 1) rig.range_noise_m = 0.005;
  if (bits & 2) {
    rig.gyro_noise = 1.7e-4;
    rig.acc_noise = 2.0e-3;
  }
  if (bits & 4) {
    rig.gyro_bias = Vec3(0.002, -0.003, 0.001);
    rig.acc_bias = Vec3(0.02, -0.03, 0.01);
  }
  synthetic::MotionSpec ms;
  ms.duration_s = duration;
  const synthetic::Motion motion(ms);
  std::mt19937_64 rng(7);
  const auto t_sim = std::chrono::steady_clock::now();
  const auto imu = synthetic::simulateImu(motion, rig, rng);
  const auto scans = synthetic::simulateSweeps(synthetic::roomScene(), motion, rig, rng);
  const double sim_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_sim).count();
  const Trajectory gt = synthetic::groundTruth(motion, rig);
  const Pose T0_inv = gt.poses().front().T.inverse();
  std::vector<StampedPose> rel;
  for (const auto& p : gt.poses()) rel.push_back({p.t, T0_inv * p.T});
  const Trajectory gt0(rel);
  const auto t_run = std::chrono::steady_clock::now();
  const OdometryResult res = runOdometry(scans, imu, rig.T_imu_lidar, o);
  const double run_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_run).count();
  double sum_ms = 0, max_ms = 0, sum_cpu = 0;
  std::printf("scan status raw range upd matched it rms_mm ms min_eig err_mm err_deg\n");
  for (const auto& s : res.scans) {
    sum_ms += s.time_ms;
    sum_cpu += s.cpu_ms;
    max_ms = std::max(max_ms, s.time_ms);
    double e = -1, er = -1;
    if (auto T = res.lidar_trajectory.tryAt(s.end_time)) {
      const Pose G = gt0.at(s.end_time);
      e = 1e3 * (T->translation() - G.translation()).norm();
      er = logSO3(G.linear().transpose() * T->linear()).norm() * 57.2958;
    }
    std::printf("%zu %s %zu %zu %zu %zu %d %.2f %.1f %.3f %.2f %.3f\n", s.index, toString(s.status), s.raw_points,
                s.range_points, s.update_points, s.matched_points, s.iterations, 1e3 * s.residual_rms_m, s.time_ms,
                s.info_eigenvalues[0], e, er);
  }
  std::vector<double> wall, cpu;
  for (const auto& s : res.scans) {
    wall.push_back(s.time_ms);
    cpu.push_back(s.cpu_ms);
  }
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  auto med = [&](double ScanStats::*f) {
    std::vector<double> v;
    for (const auto& s : res.scans) v.push_back(s.*f);
    return median(v);
  };
  std::printf("median per step [ms]: prep %.2f, downsample %.2f, update %.2f, insert %.2f, dense %.2f\n",
              med(&ScanStats::prep_ms), med(&ScanStats::downsample_ms), med(&ScanStats::update_ms),
              med(&ScanStats::insert_ms), med(&ScanStats::dense_ms));
  const auto ev = evaluateTrajectory(res.lidar_trajectory, gt0);
  std::printf("sim %.1f s; scans %zu; wall mean %.1f ms/scan, max %.1f ms; CPU (all threads) mean %.1f ms/scan"
              " (real time: %.0f ms)\n", sim_s, res.scans.size(), sum_ms / res.scans.size(), max_ms,
              sum_cpu / res.scans.size(), 1e3 / 10.0);
  std::printf("median per scan: wall %.2f ms, CPU %.2f ms; raw points per sweep %zu\n", median(wall), median(cpu),
              res.scans.empty() ? std::size_t{0} : res.scans.front().raw_points);
  double scans_ms = 0;
  for (const auto& s : res.scans) scans_ms += s.time_ms;
  std::printf("whole run %.1f ms: scans %.1f ms, the rest (backward pass with smooth %s) %.1f ms\n", run_ms, scans_ms,
              o.smooth ? "on" : "off", run_ms - scans_ms);
  std::printf("ATE raw %.2f mm (rot %.3f deg), aligned %.2f mm; RPE %.3f %% (%zu pairs)\n", 1e3 * ev.ate_raw.rmse_m,
              ev.ate_raw.rot_rmse_deg, 1e3 * ev.ate_aligned.rmse_m, ev.rpe.trans_percent, ev.rpe.pairs);
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  std::printf("peak RSS %.1f MB (simulated scans included)\n", ru.ru_maxrss / 1024.0);
  return 0;
}
