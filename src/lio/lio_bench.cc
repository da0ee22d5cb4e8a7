// Benchmark / diagnostics of the odometry on the analytic room scene (not a test: prints figures).
// Usage: lio_bench [duration_s] [scan_voxel_m|close] [map_voxel_m] [azimuth_steps] [noise 0|1]
//   "close": the pipeline's close-range options (lio::closeRangeOptions), as shipped.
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
  const double duration = argc > 1 ? std::atof(argv[1]) : 5.0;
  const bool close = argc > 2 && std::string(argv[2]) == "close";
  LioOptions o = close ? closeRangeOptions() : LioOptions{};
  if (!close) {
    if (argc > 2) o.scan_voxel_m = std::atof(argv[2]);
    if (argc > 3) o.map_voxel_m = std::atof(argv[3]);
    o.map_cell_m = std::max(o.map_cell_m, 3 * o.map_voxel_m);
    o.plane_max_neighbor_m = std::max(o.plane_max_neighbor_m, 5 * o.map_voxel_m);
    o.plane_threshold_m = std::max(o.plane_threshold_m, o.map_voxel_m);
    o.plane_min_spread_m = 0.25 * o.map_voxel_m;
  }
  if (const char* e = std::getenv("LIO_SPREAD")) o.plane_min_spread_m = std::atof(e);
  if (const char* e = std::getenv("LIO_KNN")) o.knn = std::atoi(e);
  if (const char* e = std::getenv("LIO_MAX_POINTS")) o.max_update_points = std::atoi(e);
  if (const char* e = std::getenv("LIO_THRESH")) o.plane_threshold_m = std::atof(e);
  if (const char* e = std::getenv("LIO_SIGMA")) o.point_sigma_m = std::atof(e);
  if (const char* e = std::getenv("LIO_ITERS")) o.max_iterations = std::atoi(e);
  if (const char* e = std::getenv("LIO_CELL")) o.map_cell_m = std::atof(e);
  if (const char* e = std::getenv("LIO_RESEARCH")) o.research_trans_m = std::atof(e);
  std::printf("options: %s, scan voxel %.3f m, map voxel %.3f m, cell %.3f m, knn %d, update points %d\n",
              close ? "close-range" : "custom", o.scan_voxel_m, o.map_voxel_m, o.map_cell_m, o.knn, o.max_update_points);
  synthetic::RigSpec rig;
  rig.T_imu_lidar = synthetic::referenceTimuLidar();
  if (argc > 4) rig.azimuth_steps = std::atoi(argv[4]);
  // noise: bit 1 range noise, bit 2 IMU white noise, bit 4 IMU biases (1 = all, as 7)
  const int bits = argc > 5 ? (std::atoi(argv[5]) == 1 ? 7 : std::atoi(argv[5])) : 7;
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
  const OdometryResult res = runOdometry(scans, imu, rig.T_imu_lidar, o);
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
  std::printf("ATE raw %.2f mm (rot %.3f deg), aligned %.2f mm; RPE %.3f %% (%zu pairs)\n", 1e3 * ev.ate_raw.rmse_m,
              ev.ate_raw.rot_rmse_deg, 1e3 * ev.ate_aligned.rmse_m, ev.rpe.trans_percent, ev.rpe.pairs);
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  std::printf("peak RSS %.1f MB (simulated scans included)\n", ru.ru_maxrss / 1024.0);
  return 0;
}
