// End-to-end: the odometry on the project simulator (src/sim) against its ground truth.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>

#include "lio/odometry.h"
#include "lio/trajectory_eval.h"
#include "sim/motion.h"
#include "sim/scene.h"
#include "sim/scene_spec.h"

namespace crackscan::lio {
namespace {

struct SimRun {
  OdometryResult res;
  TrajectoryEvalResult lidar, imu;
};

// A few seconds of the walkway-slab preset: static start, then the start of the loop.
SimRun runWalkway(double duration_s, const LioOptions& options, bool noise_free) {
  auto spec = std::make_shared<sim::SceneSpec>(sim::presetScene("walkway-slab"));
  spec->rig.noise_free = noise_free;
  const sim::Scene scene(spec);
  const sim::RigSpec& rig = spec->rig;
  const sim::BodyTrajectory traj(spec->trajectory, 3, rig.calibration.T_imu_camera());
  const TimeNs t0 = 1'700'000'000LL * kNsPerSecond;
  std::mt19937_64 rng(5);
  sim::ImuSimOptions io;
  io.t_end_s = duration_s;
  const std::vector<ImuSample> imu = sim::simulateImu(traj, rig, t0, rng, io);
  std::vector<LidarScan> scans;
  const double period = 1.0 / rig.lidar_rate_hz;
  for (int k = 0; (k + 1) * period <= duration_s + 1e-9; ++k)
    scans.push_back(sim::simulateLidarSweep(scene, traj, rig, k * period, t0, rng));
  SimRun r;
  r.res = runOdometry(scans, imu, rig.calibration.T_imu_lidar, options);
  // Truth in the estimator's world frame (the first IMU frame).
  const Pose T0_inv = traj.T_world_imu(0.0).inverse();
  std::vector<StampedPose> gt;
  for (int i = 0; i <= static_cast<int>(duration_s * 200); ++i) {
    const double t = i / 200.0;
    gt.push_back({t0 + fromSeconds(t), T0_inv * traj.T_world_imu(t)});
  }
  const Trajectory gt_traj(std::move(gt));
  r.lidar = evaluateTrajectory(r.res.lidar_trajectory, gt_traj, {true, 0.5});
  if (std::getenv("CRACKSCAN_LIO_SIM_DUMP")) {  // per-scan diagnostics
    for (const auto& s : r.res.scans) {
      auto T = r.res.lidar_trajectory.tryAt(s.end_time);
      if (!T) continue;
      const Pose G = gt_traj.at(s.end_time);
      std::printf("%zu %s upd %zu matched %zu it %d rms %.2f mm eig %.4f err %.2f mm %.3f deg\n", s.index,
                  toString(s.status), s.update_points, s.matched_points, s.iterations, 1e3 * s.residual_rms_m,
                  s.info_eigenvalues[0], 1e3 * (T->translation() - G.translation()).norm(),
                  logSO3(G.linear().transpose() * T->linear()).norm() * 57.29578);
    }
  }
  r.imu = evaluateTrajectory(r.res.imu_trajectory, gt_traj, {true, 0.5});
  return r;
}

void print(const char* name, const SimRun& r) {
  double cpu = 0;
  for (const auto& s : r.res.scans) cpu += s.cpu_ms;
  std::printf("[%s] scans %zu (updated %zu, degenerate %zu), path %.2f m: ATE lidar-rate raw %.2f mm / aligned "
              "%.2f mm, rot %.3f deg; IMU-rate raw %.2f mm; RPE %.3f %% over 0.5 m; CPU %.1f ms/scan\n",
              name, r.res.scans.size(), r.res.report.scans_updated, r.res.report.scans_degenerate,
              r.lidar.gt_length_m, 1e3 * r.lidar.ate_raw.rmse_m, 1e3 * r.lidar.ate_aligned.rmse_m,
              r.lidar.ate_raw.rot_rmse_deg, 1e3 * r.imu.ate_raw.rmse_m, r.lidar.rpe.trans_percent,
              cpu / std::max<std::size_t>(1, r.res.scans.size()));
}

double durationFromEnv(double fallback) {
  const char* e = std::getenv("CRACKSCAN_LIO_SIM_SECONDS");
  return e ? std::atof(e) : fallback;
}

// The walkway runs use the pipeline's close-range options (closeRangeOptions): the slab is mostly
// inside the 0.5 m blind zone, so the update leans on the ground and walls 1-5 m away.

TEST(SimOdometry, WalkwaySlabNoisy) {
  const char* cfg = std::getenv("CRACKSCAN_LIO_SIM_CONFIG");
  const SimRun r = runWalkway(durationFromEnv(8.0), cfg ? loadLioOptions(cfg) : closeRangeOptions(), false);
  print("walkway-slab, noisy, 5 cm options", r);
  EXPECT_EQ(r.res.report.skipped_before_imu + r.res.report.skipped_after_imu, 0u);
  EXPECT_EQ(r.res.report.scans_updated + 1, r.res.scans.size());
  // Measured 1.0 / 0.7 / 1.0 mm (5 nearest neighbours and 10 000 points: 3.0 / 2.2 / 3.0 mm).
  EXPECT_LT(r.lidar.ate_raw.rmse_m, 0.004);
  EXPECT_LT(r.lidar.ate_aligned.rmse_m, 0.002);
  EXPECT_LT(r.imu.ate_raw.rmse_m, 0.004);
}

TEST(SimOdometry, WalkwaySlabNoiseFree) {
  const SimRun r = runWalkway(durationFromEnv(8.0), closeRangeOptions(), true);
  print("walkway-slab, noise-free, 5 cm options", r);
  // Measured 3.7 mm (14.5 mm with 5 neighbours: the perfect rings of a noise-free static start
  // gave even fewer valid planes); still worse than the noisy run.
  EXPECT_LT(r.lidar.ate_raw.rmse_m, 0.008);
}

// The 2 cm defaults on this scene: reported, not a pass criterion (known gap, docs/odometry.md).
TEST(SimOdometry, WalkwaySlabNoisyDefaultOptionsReport) {
  const SimRun r = runWalkway(durationFromEnv(8.0), LioOptions{}, false);
  print("walkway-slab, noisy, default 2 cm options", r);
  EXPECT_EQ(r.res.lidar_trajectory.size(), r.res.scans.size());
  EXPECT_LT(r.lidar.ate_raw.rmse_m, 0.2);
}

}  // namespace
}  // namespace crackscan::lio
