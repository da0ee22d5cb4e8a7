// End-to-end tests of the odometry on the analytic scene of lio/synthetic.h (the simulator of
// src/sim has its own end-to-end test in sim_odometry_test.cc once it exists).
#include "lio/odometry.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "lio/synthetic.h"
#include "lio/trajectory_map.h"
#include "lio/trajectory_eval.h"

namespace crackscan::lio {
namespace {

struct SimData {
  std::vector<LidarScan> scans;
  std::vector<ImuSample> imu;
  Trajectory gt_first_imu;  // truth in the estimator's world (= first IMU frame)
  synthetic::RigSpec rig;
};

SimData simulate(const synthetic::Scene& scene, synthetic::MotionSpec ms, synthetic::RigSpec rig,
                 std::uint64_t seed = 7) {
  SimData d;
  d.rig = rig;
  const synthetic::Motion motion(ms);
  std::mt19937_64 rng(seed);
  d.imu = synthetic::simulateImu(motion, rig, rng);
  d.scans = synthetic::simulateSweeps(scene, motion, rig, rng);
  const Trajectory gt = synthetic::groundTruth(motion, rig);
  const Pose T0_inv = gt.poses().front().T.inverse();
  std::vector<StampedPose> rel;
  for (const auto& p : gt.poses()) rel.push_back({p.t, T0_inv * p.T});
  d.gt_first_imu = Trajectory(std::move(rel));
  return d;
}

synthetic::RigSpec noisyRig() {
  synthetic::RigSpec rig;
  rig.T_imu_lidar = synthetic::referenceTimuLidar();
  rig.range_noise_m = 0.005;  // Hesai XT32M2X 1 sigma
  rig.gyro_noise = 1.7e-4;
  rig.acc_noise = 2.0e-3;
  rig.gyro_bias = Vec3(0.002, -0.003, 0.001);
  rig.acc_bias = Vec3(0.02, -0.03, 0.01);
  return rig;
}

LioOptions testOptions() {
  LioOptions o;
  o.scan_voxel_m = 0.05;  // keeps the unit test fast; the CLI default is 2 cm
  o.map_voxel_m = 0.05;
  o.map_cell_m = 0.15;
  o.plane_max_neighbor_m = 0.3;
  o.plane_threshold_m = 0.05;
  o.max_range_m = 20.0;
  return o;
}

TEST(Odometry, RoomNoisyMatchesTruth) {
  synthetic::MotionSpec ms;
  ms.duration_s = 5.0;
  const SimData d = simulate(synthetic::roomScene(), ms, noisyRig());
  const OdometryResult res = runOdometry(d.scans, d.imu, d.rig.T_imu_lidar, testOptions());
  ASSERT_EQ(res.scans.size(), d.scans.size());
  EXPECT_EQ(res.report.scans_in, d.scans.size());
  EXPECT_EQ(res.scans.front().status, ScanStatus::kMapInit);
  for (std::size_t i = 1; i < res.scans.size(); ++i) {
    EXPECT_EQ(res.scans[i].status, ScanStatus::kUpdated) << i;
    EXPECT_FALSE(res.scans[i].degenerate) << i;
  }
  const auto lidar = evaluateTrajectory(res.lidar_trajectory, d.gt_first_imu);
  const auto dense = evaluateTrajectory(res.imu_trajectory, d.gt_first_imu);
  std::printf("[room, noisy] scans %zu  ATE lidar-rate raw %.2f mm aligned %.2f mm, rot %.3f deg;"
              " IMU-rate raw %.2f mm; mean %.1f ms/scan\n",
              res.scans.size(), 1e3 * lidar.ate_raw.rmse_m, 1e3 * lidar.ate_aligned.rmse_m,
              lidar.ate_raw.rot_rmse_deg, 1e3 * dense.ate_raw.rmse_m,
              1e3 * res.report.total_time_s / res.scans.size());
  EXPECT_LT(lidar.ate_raw.rmse_m, 0.02);
  EXPECT_LT(lidar.ate_aligned.rmse_m, 0.01);
  EXPECT_LT(lidar.ate_raw.rot_rmse_deg, 0.3);
  EXPECT_LT(dense.ate_raw.rmse_m, 0.02);
  EXPECT_FALSE(res.report.init.acc_was_in_g);
  // Dense map: every in-range point of every scan.
  std::size_t in_range = 0;
  for (const auto& s : res.scans) in_range += s.range_points;
  EXPECT_EQ(res.dense.p_world.size(), in_range);
  EXPECT_EQ(res.dense.time_s.size(), in_range);
  EXPECT_EQ(res.dense_scan.size(), in_range);
}

TEST(Odometry, SinglePlaneIsFlaggedDegenerate) {
  synthetic::MotionSpec ms;
  ms.duration_s = 2.5;
  ms.amp = Vec3(0.2, 0.1, 0.02);
  ms.rpy0_deg = Vec3(0, 0, 0);
  ms.rpy_amp_deg = Vec3(2, 2, 5);
  synthetic::RigSpec rig;
  rig.azimuth_steps = 1000;
  const SimData d = simulate(synthetic::floorOnlyScene(), ms, rig);
  const OdometryResult res = runOdometry(d.scans, d.imu, rig.T_imu_lidar, testOptions());
  std::size_t flagged = 0;
  for (const auto& s : res.scans)
    if (s.status == ScanStatus::kUpdated && s.degenerate) ++flagged;
  EXPECT_EQ(flagged, res.report.scans_updated);
  EXPECT_GT(flagged, 0u);
  EXPECT_EQ(res.report.scans_degenerate, flagged);
  // Two in-plane translations unobservable: the smallest normal eigenvalues are ~0.
  EXPECT_LT(res.scans.back().normal_eigenvalues[1], 1e-3);
}

TEST(Odometry, SurvivesImuGapDroppedScansAndEarlyScans) {
  synthetic::MotionSpec ms;
  ms.duration_s = 4.0;
  synthetic::RigSpec rig = noisyRig();
  rig.azimuth_steps = 1000;
  SimData d = simulate(synthetic::roomScene(), ms, rig);
  // IMU starts 0.25 s after the LiDAR: the first scans are skipped and counted.
  const TimeNs imu_start = rig.t0 + fromSeconds(0.25);
  std::vector<ImuSample> imu;
  for (const auto& s : d.imu) {
    const double t = toSeconds(s.t - rig.t0);
    if (s.t < imu_start) continue;
    if (t > 2.5 && t < 2.62) continue;  // 120 ms IMU gap while moving
    imu.push_back(s);
  }
  std::vector<LidarScan> scans;
  for (std::size_t i = 0; i < d.scans.size(); ++i)
    if (i != 20 && i != 21) scans.push_back(d.scans[i]);  // two dropped scans
  const OdometryResult res = runOdometry(scans, imu, rig.T_imu_lidar, testOptions());
  EXPECT_EQ(res.report.skipped_before_imu, 3u);  // scans starting at 0, 0.1, 0.2 s
  EXPECT_EQ(res.report.imu_gaps, 1u);
  EXPECT_GT(res.report.max_imu_gap_s, 0.1);
  bool gap_flagged = false;
  for (const auto& s : res.scans) gap_flagged |= s.imu_gap;
  EXPECT_TRUE(gap_flagged);
  // Truth relative to the first IMU sample's pose (the estimator's world frame).
  const synthetic::Motion motion(ms);
  const Pose T0_inv = motion.T_world_imu(0.25).inverse();
  std::vector<StampedPose> rel;
  const Trajectory gt = synthetic::groundTruth(motion, rig);
  for (const auto& p : gt.poses()) rel.push_back({p.t, T0_inv * p.T});
  const auto ev = evaluateTrajectory(res.lidar_trajectory, Trajectory(rel));
  std::printf("[room, gap + drops] ATE raw %.2f mm\n", 1e3 * ev.ate_raw.rmse_m);
  EXPECT_LT(ev.ate_raw.rmse_m, 0.03);
}

TEST(Odometry, AccelerometerInG) {
  synthetic::MotionSpec ms;
  ms.duration_s = 2.5;
  synthetic::RigSpec rig;
  rig.azimuth_steps = 1000;
  SimData d = simulate(synthetic::roomScene(), ms, rig);
  for (auto& s : d.imu) s.acc /= 9.80665;
  const OdometryResult res = runOdometry(d.scans, d.imu, rig.T_imu_lidar, testOptions());
  EXPECT_TRUE(res.report.init.acc_was_in_g);
  EXPECT_FALSE(res.report.warnings.empty());
  const auto ev = evaluateTrajectory(res.lidar_trajectory, d.gt_first_imu);
  EXPECT_LT(ev.ate_raw.rmse_m, 0.02);
}

TEST(Odometry, LocalMapWindowEvictsFarCells) {
  synthetic::MotionSpec ms;
  ms.duration_s = 3.0;
  synthetic::RigSpec rig;
  rig.azimuth_steps = 1000;
  const SimData d = simulate(synthetic::roomScene(), ms, rig);
  LioOptions o = testOptions();
  o.max_range_m = 4.0;
  o.local_map_radius_m = 4.0;
  o.local_map_update_m = 0.1;
  LidarInertialOdometry lio(o, rig.T_imu_lidar);
  for (const auto& s : d.imu) lio.addImu(s);
  Vec3 last_lidar = Vec3::Zero();
  std::vector<StampedPose> poses;
  for (std::size_t i = 0; i < d.scans.size(); ++i) {
    const ScanOutput out = lio.processScan(d.scans[i], i);
    if (!out.has_pose) continue;
    last_lidar = (out.T_world_imu.T * rig.T_imu_lidar).translation();
    poses.push_back(out.T_world_imu);
  }
  EXPECT_GT(lio.report().local_map_evictions, 0u);
  // Nothing older than one re-centring survives outside radius + cell diagonal + update step.
  const double bound = o.local_map_radius_m + std::sqrt(3.0) * lio.map().cellSize() + o.local_map_update_m + 0.2;
  for (const auto& p : lio.map().points()) ASSERT_LT((p - last_lidar).norm(), bound);
  // The window must not hurt the estimate here.
  const auto ev = evaluateTrajectory(Trajectory(poses), d.gt_first_imu);
  EXPECT_LT(ev.ate_raw.rmse_m, 0.02);
  o.local_map_radius_m = 2.0;  // smaller than the range: the scan would leave the window
  EXPECT_THROW(o.check(), std::invalid_argument);
}

TEST(Odometry, BadOptionsThrow) {
  LioOptions o;
  o.map_cell_m = 0.001;
  EXPECT_THROW(LidarInertialOdometry(o, Pose::Identity()), std::invalid_argument);
  try {
    o.check();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("map_cell_m"), std::string::npos);
  }
}

}  // namespace
}  // namespace crackscan::lio

namespace crackscan::lio {
namespace {

// With smoothing, `crackscan odometry` and the pipeline build the dense map in a further pass
// with OdometryResult::map_trajectory: that must put every point where the filter put it, moved
// with its scan's smoothing correction (the held dense points here), not blend the scans.
TEST(Odometry, MapTrajectoryPlacesThePointsLikeTheSmoothedFilter) {
  synthetic::MotionSpec ms;
  ms.duration_s = 4.0;
  const SimData d = simulate(synthetic::roomScene(), ms, noisyRig());
  LioOptions o = testOptions();
  ASSERT_TRUE(o.smooth);
  const OdometryResult res = runOdometry(d.scans, d.imu, d.rig.T_imu_lidar, o);
  ASSERT_TRUE(res.report.smoothed);
  ASSERT_FALSE(res.map_trajectory.empty());
  const OdometryResult mapped = mapWithTrajectory(d.scans, res.map_trajectory, d.rig.T_imu_lidar, o, {}, 0);
  ASSERT_EQ(mapped.dense.size(), res.dense.size());
  double worst = 0;
  for (std::size_t i = 0; i < res.dense.size(); ++i)
    worst = std::max(worst, static_cast<double>((mapped.dense.p_world[i] - res.dense.p_world[i]).norm()));
  // The IMU-rate trajectory spreads each update's correction over its scan (a shear of the scan).
  const OdometryResult spread = mapWithTrajectory(d.scans, res.imu_trajectory, d.rig.T_imu_lidar, o, {}, 0);
  double worst_spread = 0;
  for (std::size_t i = 0; i < std::min(spread.dense.size(), res.dense.size()); ++i)
    worst_spread = std::max(worst_spread, static_cast<double>((spread.dense.p_world[i] - res.dense.p_world[i]).norm()));
  std::printf("largest point difference: map trajectory %.4f mm, IMU-rate trajectory %.4f mm\n", 1e3 * worst,
              1e3 * worst_spread);
  EXPECT_LT(worst, 5e-5) << "m";  // 0.014 mm here; the IMU-rate trajectory gives 2.5 mm
  // And the smoothing moved something, so the test is not of two identical maps.
  EXPECT_GT(res.report.max_smoothing_correction_m, 0.0);
}

}  // namespace
}  // namespace crackscan::lio
