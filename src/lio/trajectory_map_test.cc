// The dense map from a handed-in trajectory (odometry skipped).
#include "lio/trajectory_map.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "lio/synthetic.h"

namespace crackscan::lio {
namespace {

TEST(TrajectoryMap, UndistortsAMovingSweepOntoTheFloor) {
  const synthetic::Scene scene = synthetic::floorOnlyScene();
  const auto hit = scene.raycast(Vec3(0, 0, 10), Vec3(0, 0, -1), 0, 100);
  ASSERT_TRUE(hit);
  const double floor_z = 10 - *hit;
  synthetic::MotionSpec ms;
  ms.duration_s = 1.6;
  ms.static_s = 0.2;
  ms.freq = Vec3(0.6, 0.5, 0.4);          // fast: the sweep is visibly distorted without per-point poses
  ms.rpy_freq = Vec3(0.8, 0.7, 0.5);
  synthetic::RigSpec rig;
  rig.T_imu_lidar = synthetic::referenceTimuLidar();
  rig.azimuth_steps = 500;
  const synthetic::Motion motion(ms);
  std::mt19937_64 rng(3);
  const auto scans = synthetic::simulateSweeps(scene, motion, rig, rng);
  ASSERT_GE(scans.size(), 10u);
  const Trajectory gt = synthetic::groundTruth(motion, rig, 200.0);

  LioOptions o;
  o.blind_m = 0.3;
  o.max_range_m = 30;
  const OdometryResult r = mapWithTrajectory(scans, gt, rig.T_imu_lidar, o, {}, 0);  // a pose per point
  ASSERT_GT(r.dense.p_world.size(), 10000u);
  EXPECT_EQ(r.dense.p_world.size(), r.dense_scan.size());
  EXPECT_EQ(r.lidar_trajectory.size(), scans.size());
  double worst = 0;
  for (const auto& p : r.dense.p_world) worst = std::max(worst, std::abs(p.z() - floor_z));
  EXPECT_LT(worst, 1e-3);  // float storage + linear interpolation of 200 Hz poses at up to 30 m range

  // The default reuses a pose for 0.5 ms: the same points in the same order, moved by at most the
  // motion within 0.5 ms (this sweep turns fast and reaches 30 m).
  const OdometryResult reuse = mapWithTrajectory(scans, gt, rig.T_imu_lidar, o);
  ASSERT_EQ(reuse.dense.p_world.size(), r.dense.p_world.size());
  double worst_reuse = 0;
  for (std::size_t i = 0; i < r.dense.p_world.size(); ++i) {
    EXPECT_EQ(reuse.dense.time_s[i], r.dense.time_s[i]);
    worst_reuse = std::max(worst_reuse, double((reuse.dense.p_world[i] - r.dense.p_world[i]).norm()));
  }
  EXPECT_GT(worst_reuse, 0.0);
  EXPECT_LT(worst_reuse, 0.05);
  EXPECT_EQ(reuse.lidar_trajectory.size(), r.lidar_trajectory.size());

  // One pose per scan (no per-point times) leaves the distortion in: the test can fail.
  std::vector<LidarScan> no_times = scans;
  for (auto& s : no_times) s.has_point_times = false;
  const OdometryResult bad = mapWithTrajectory(no_times, gt, rig.T_imu_lidar, o);
  double worst_bad = 0;
  for (const auto& p : bad.dense.p_world) worst_bad = std::max(worst_bad, std::abs(p.z() - floor_z));
  EXPECT_GT(worst_bad, 0.01);

  // A trajectory covering only part of the recording: later scans are skipped and counted.
  std::vector<StampedPose> half;
  for (const auto& p : gt.poses())
    if (p.t < rig.t0 + fromSeconds(0.8)) half.push_back(p);
  const OdometryResult part = mapWithTrajectory(scans, Trajectory(half), rig.T_imu_lidar, o, {}, 0);
  EXPECT_GT(part.report.skipped_outside_trajectory, 0u);
  EXPECT_GT(part.report.points_outside_trajectory, 0u);
  EXPECT_EQ(part.lidar_trajectory.size() + part.report.skipped_outside_trajectory, scans.size());
  EXPECT_FALSE(part.report.warnings.empty());
  for (const auto& p : part.dense.p_world) ASSERT_LT(std::abs(p.z() - floor_z), 1e-3);
}

}  // namespace
}  // namespace crackscan::lio
