// Tests of waypoint handheld paths: interpolation, exact derivatives (IMU consistency), rest at the
// start and the end, C2 joins, retiming under speed / turn-rate limits, YAML, and a simulator run.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <random>
#include <string>

#include "sim/motion.h"
#include "sim/motion_testing.h"
#include "sim/paths.h"
#include "sim/scene_spec.h"
#include "sim/simulator.h"

namespace crackscan::sim {
namespace {

TrajectoryWaypoint wp(double time_s, const Vec3& position, const Vec3& look_at) {
  TrajectoryWaypoint w;
  w.time_s = time_s;
  w.position = position;
  w.look_at = look_at;
  return w;
}

/// Lawnmower in front of a wall (the plane y = 0): two rows at 0.7-0.8 m stand-off, a turn down.
std::vector<TrajectoryWaypoint> wallPath() {
  return {wp(0.0, Vec3(-1.0, -0.8, 1.2), Vec3(-1.0, 0, 1.2)), wp(3.0, Vec3(0.0, -0.8, 1.25), Vec3(0.0, 0, 1.2)),
          wp(6.0, Vec3(1.0, -0.8, 1.2), Vec3(1.2, 0, 1.1)), wp(8.0, Vec3(1.0, -0.8, 0.8), Vec3(1.0, 0, 0.7)),
          wp(11.5, Vec3(-1.0, -0.7, 0.8), Vec3(-1.0, 0, 0.8))};
}

TrajectorySpec wallSpec(bool tremor) {
  TrajectorySpec s;
  s.waypoints = wallPath();
  s.static_start_s = 2.0;
  s.duration_s = 2.0 + 11.5 + 1.5;  // 1.5 s at rest after the last waypoint
  if (!tremor) s.tremor_amplitude_m = s.tremor_amplitude_deg = 0;
  return s;
}

TEST(WaypointPath, PassesThroughEveryWaypointAimingAtItsLookAt) {
  const TrajectorySpec spec = wallSpec(false);
  const BodyTrajectory traj(spec, 3);
  for (std::size_t i = 0; i < spec.waypoints.size(); ++i) {
    const auto& w = spec.waypoints[i];
    const Pose T_wc = traj.T_world_camera(spec.static_start_s + w.time_s);
    EXPECT_LT((T_wc.translation() - w.position).norm(), 1e-12) << i;
    const Vec3 aim = (w.look_at - w.position).normalized();
    EXPECT_LT((T_wc.linear().col(2) - aim).norm(), 1e-12) << i;
  }
  // In between: image up on the world-up side, no roll (x camera horizontal without tremor).
  for (double t = 0; t <= spec.duration_s; t += 0.05) {
    const Pose T_wc = traj.T_world_camera(t);
    EXPECT_GT(-T_wc.linear().col(1).z(), 0.3) << t;
    EXPECT_LT(std::abs(T_wc.linear().col(0).z()), 1e-12) << t;
  }
  // With tremor the waypoints are met to within the tremor amplitudes.
  const TrajectorySpec shaky = wallSpec(true);
  const BodyTrajectory hand(shaky, 3);
  for (const auto& w : shaky.waypoints) {
    const Pose T_wc = hand.T_world_camera(shaky.static_start_s + w.time_s);
    EXPECT_LT((T_wc.translation() - w.position).norm(), std::sqrt(3.0) * shaky.tremor_amplitude_m + 1e-12);
    const double angle_deg =
        std::acos(std::clamp(T_wc.linear().col(2).dot((w.look_at - T_wc.translation()).normalized()), -1.0, 1.0)) *
        180 / M_PI;
    EXPECT_LT(angle_deg, 2.0 * shaky.tremor_amplitude_deg);
  }
}

TEST(WaypointPath, DerivativesMatchCentralDifferences) {
  const TrajectorySpec spec = wallSpec(true);
  const BodyTrajectory traj(spec, 5);
  const testing::DerivativeErrors e = testing::derivativeErrors(traj, 0.5, spec.duration_s - 0.5, 0.0371);
  const double max_v = e.v, max_a = e.a, max_w = e.w;
  std::printf("waypoint path vs central differences: v %.3g m/s, a %.3g m/s^2, w %.3g rad/s\n", max_v, max_a, max_w);
  EXPECT_LT(max_v, 1e-7);
  EXPECT_LT(max_a, 1e-4);
  EXPECT_LT(max_w, 1e-7);
}

TEST(WaypointPath, NoiseFreeImuIntegratesBackToThePoses) {
  // Midpoint (RK2) on the 200 Hz samples over the whole path, from the true state at t = 0.
  const TrajectorySpec spec = wallSpec(true);
  const BodyTrajectory traj(spec, 8);
  RigSpec rig;
  rig.noise_free = true;
  std::mt19937_64 rng(1);
  const auto imu = simulateImu(traj, rig, 0, rng);
  ASSERT_GT(imu.size(), 2000u);
  const double dt = 1.0 / rig.imu_rate_hz;
  Mat3 R = traj.T_world_imu(0).linear();
  Vec3 v = traj.velocity_world(0), p = traj.T_world_imu(0).translation();
  double max_p = 0, max_r = 0;
  for (std::size_t k = 0; k + 1 < imu.size(); ++k) {
    const Vec3 w = 0.5 * (imu[k].gyro + imu[k + 1].gyro);
    const Mat3 R_next = R * expSO3(w * dt);
    const Vec3 a0 = R * imu[k].acc + gravityWorld(), a1 = R_next * imu[k + 1].acc + gravityWorld();
    p += v * dt + (a0 / 3.0 + a1 / 6.0) * dt * dt;
    v += 0.5 * (a0 + a1) * dt;
    R = R_next;
    const Pose T = traj.T_world_imu((k + 1) * dt);
    max_p = std::max(max_p, (p - T.translation()).norm());
    max_r = std::max(max_r, logSO3(R.transpose() * T.linear()).norm());
  }
  std::printf("IMU integration over %.1f s of waypoint path: position %.3g m, rotation %.3g rad\n",
              imu.size() * dt, max_p, max_r);
  EXPECT_LT(max_p, 1e-3);
  EXPECT_LT(max_r, 1e-5);
}

TEST(WaypointPath, ExactRestInTheStaticStartAndSmoothOnset) {
  const TrajectorySpec spec = wallSpec(true);
  const BodyTrajectory traj(spec, 7);
  const Pose T0 = traj.T_world_imu(0.0);
  for (double t = -0.5; t <= spec.static_start_s; t += 0.01) {
    const BodyState s = traj.state(t);
    EXPECT_EQ(s.v_world, Vec3::Zero()) << t;
    EXPECT_EQ(s.a_world, Vec3::Zero()) << t;
    EXPECT_EQ(s.omega_body, Vec3::Zero()) << t;
    EXPECT_TRUE(s.T_world_imu.isApprox(T0, 1e-15)) << t;
  }
  EXPECT_LT((traj.T_world_camera(0).translation() - spec.waypoints[0].position).norm(), 1e-12);
  // Velocity and acceleration grow continuously from zero at the onset.
  const double ts = spec.static_start_s;
  EXPECT_LT(traj.velocity_world(ts + 1e-3).norm(), 1e-5);
  EXPECT_LT(traj.acceleration_world(ts + 1e-3).norm(), 1e-2);
  EXPECT_LT((traj.acceleration_world(ts + 1e-6) - traj.acceleration_world(ts - 1e-6)).norm(), 1e-5);
  EXPECT_GT(traj.velocity_world(ts + 1.0).norm(), 0.05);
}

TEST(WaypointPath, AccelerationIsContinuousAtTheWaypoints) {
  for (const bool tremor : {false, true}) {
    const TrajectorySpec spec = wallSpec(tremor);
    const BodyTrajectory traj(spec, 4);
    double max_jump_a = 0, max_jump_w = 0, max_jump_dw = 0, max_a = 0;
    for (const auto& w : spec.waypoints) {
      const double t = spec.static_start_s + w.time_s, e = 1e-8;
      const BodyState l = traj.state(t - e), r = traj.state(t + e);
      max_jump_a = std::max(max_jump_a, (r.a_world - l.a_world).norm());
      max_jump_w = std::max(max_jump_w, (r.omega_body - l.omega_body).norm());
      // Angular acceleration (C2 rotation): one-sided differences of w agree across the knot.
      const Vec3 dw_l = (l.omega_body - traj.state(t - 1e-4).omega_body) / (1e-4 - e);
      const Vec3 dw_r = (traj.state(t + 1e-4).omega_body - r.omega_body) / (1e-4 - e);
      max_jump_dw = std::max(max_jump_dw, (dw_r - dw_l).norm());
      max_a = std::max(max_a, traj.acceleration_world(t).norm());
    }
    std::printf("at the waypoints (tremor %s): |a| up to %.3g m/s^2, jumps a %.3g m/s^2, w %.3g rad/s, "
                "dw/dt %.3g rad/s^2\n", tremor ? "on" : "off", max_a, max_jump_a, max_jump_w, max_jump_dw);
    EXPECT_GT(max_a, 1e-2);  // the interior knots do accelerate ...
    EXPECT_LT(max_jump_a, 1e-5);  // ... without a jump (jerk x 2e-8 s)
    EXPECT_LT(max_jump_w, 1e-7);
    EXPECT_LT(max_jump_dw, 1e-2);  // jerk-level term x 1e-4 s
  }
}

TEST(WaypointPath, ComesToRestAndHoldsTheLastPose) {
  const TrajectorySpec spec = wallSpec(true);
  const BodyTrajectory traj(spec, 9);
  const double t_stop = spec.static_start_s + spec.waypoints.back().time_s;
  const Pose T_stop = traj.T_world_imu(t_stop);
  EXPECT_LT((traj.T_world_camera(t_stop).translation() - spec.waypoints.back().position).norm(), 1e-12);
  for (double t = t_stop; t <= spec.duration_s + 5.0; t += 0.01) {
    const BodyState s = traj.state(t);
    EXPECT_EQ(s.v_world, Vec3::Zero()) << t;
    EXPECT_EQ(s.a_world, Vec3::Zero()) << t;
    EXPECT_EQ(s.omega_body, Vec3::Zero()) << t;
    EXPECT_TRUE(s.T_world_imu.isApprox(T_stop, 1e-15)) << t;
  }
  // Approaching the stop the motion dies out continuously.
  EXPECT_LT(traj.velocity_world(t_stop - 1e-3).norm(), 1e-5);
  EXPECT_LT((traj.acceleration_world(t_stop - 1e-6) - traj.acceleration_world(t_stop + 1e-6)).norm(), 1e-5);
}

TEST(WaypointPath, RejectsBadWaypointsNamingTheField) {
  auto message = [](const TrajectorySpec& s) -> std::string {
    try {
      BodyTrajectory t(s, 1);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "no throw";
  };
  TrajectorySpec s = wallSpec(false);
  s.waypoints[2].time_s = s.waypoints[1].time_s;
  EXPECT_NE(message(s).find("trajectory.waypoints[2].time_s"), std::string::npos) << message(s);
  s = wallSpec(false);
  s.waypoints[0].time_s = 0.5;
  EXPECT_NE(message(s).find("trajectory.waypoints[0].time_s"), std::string::npos) << message(s);
  s = wallSpec(false);
  s.waypoints[3].look_at = s.waypoints[3].position;
  EXPECT_NE(message(s).find("trajectory.waypoints[3].look_at"), std::string::npos) << message(s);
  s = wallSpec(false);
  s.duration_s = 10.0;  // static 2 s + 11.5 s of waypoints
  EXPECT_NE(message(s).find("trajectory.duration_s"), std::string::npos) << message(s);
  s = wallSpec(false);
  s.waypoints.resize(1);
  EXPECT_NE(message(s).find("trajectory.waypoints"), std::string::npos) << message(s);
  s = wallSpec(false);
  s.waypoints[1].look_at = s.waypoints[1].position + Vec3(0.01, 0, -1);  // straight down
  EXPECT_NE(message(s).find("5 deg"), std::string::npos) << message(s);
}

// ---------- retiming and measurement ----------

TEST(Paths, MeasureMinimumJerkMove) {
  // Two waypoints 1 m apart in 4 s, looking the same way: the minimum-jerk move x = D S(t / T),
  // peak speed 15/8 D/T at the middle, peak acceleration 10 / sqrt(3) D/T^2, no rotation.
  TrajectorySpec s;
  s.waypoints = {wp(0, Vec3(0, 0, 1), Vec3(0, 1, 1)), wp(4, Vec3(1, 0, 1), Vec3(1, 1, 1))};
  s.static_start_s = 1;
  s.duration_s = 6;
  s.tremor_amplitude_m = s.tremor_amplitude_deg = 0;
  const PathStats st = measurePath(BodyTrajectory(s, 1));
  EXPECT_NEAR(st.max_speed_m_s, 15.0 / 8.0 / 4.0, 1e-9);
  EXPECT_NEAR(st.max_acc_m_s2, 10.0 / std::sqrt(3.0) / 16.0, 1e-5);
  EXPECT_LT(st.max_turn_deg_s, 1e-9);
  EXPECT_EQ(st.duration_s, 6.0);
  EXPECT_THROW(measurePath(BodyTrajectory(s, 1), 0.0), std::invalid_argument);
}

TEST(Paths, RetimeKeepsSpeedAndTurnRateUnderTheLimits) {
  // The wall lawnmower with its times dropped, plus a pan on the spot (turn-rate bound).
  std::vector<TrajectoryWaypoint> w = wallPath();
  w.push_back(wp(0, Vec3(-1.0, -0.7, 0.8), Vec3(-1.8, 0, 0.8)));
  w.push_back(wp(0, Vec3(-1.1, -0.7, 0.85), Vec3(-1.1, -1.5, 0.9)));
  for (auto& x : w) x.time_s = 0;
  const PathLimits limits;
  const auto timed = retimeWaypoints(w, limits);
  ASSERT_EQ(timed.size(), w.size());
  EXPECT_EQ(timed[0].time_s, 0.0);
  for (std::size_t i = 1; i < timed.size(); ++i) {
    EXPECT_GE(timed[i].time_s - timed[i - 1].time_s, limits.min_segment_s) << i;
    EXPECT_EQ(timed[i].position, w[i].position);
    EXPECT_EQ(timed[i].look_at, w[i].look_at);
  }
  TrajectorySpec s;
  s.waypoints = timed;
  s.static_start_s = 2;
  s.duration_s = 2 + timed.back().time_s + 1;
  s.tremor_amplitude_m = s.tremor_amplitude_deg = 0;
  const PathStats st = measurePath(BodyTrajectory(s, 1));
  std::printf("retimed %zu waypoints: %.2f s of motion, max speed %.3f m/s, max turn %.2f deg/s, max acc %.3f m/s^2\n",
              timed.size(), timed.back().time_s, st.max_speed_m_s, st.max_turn_deg_s, st.max_acc_m_s2);
  EXPECT_LE(st.max_speed_m_s, limits.max_speed_m_s);
  EXPECT_LE(st.max_turn_deg_s, limits.max_turn_deg_s);
  // Not needlessly slow: one of the limits is nearly reached.
  EXPECT_GT(std::max(st.max_speed_m_s / limits.max_speed_m_s, st.max_turn_deg_s / limits.max_turn_deg_s), 0.8);
  // Tighter limits give a slower path that respects them too.
  PathLimits slow;
  slow.max_speed_m_s = 0.2;
  slow.max_turn_deg_s = 20;
  s.waypoints = retimeWaypoints(w, slow);
  s.duration_s = 2 + s.waypoints.back().time_s;
  const PathStats st2 = measurePath(BodyTrajectory(s, 1));
  EXPECT_LE(st2.max_speed_m_s, 0.2);
  EXPECT_LE(st2.max_turn_deg_s, 20.0);
  EXPECT_GT(s.waypoints.back().time_s, timed.back().time_s);
}

TEST(Paths, RetimeAndLimitsRejectBadInput) {
  EXPECT_THROW(retimeWaypoints({wp(0, Vec3(0, 0, 1), Vec3(0, 1, 1))}), std::invalid_argument);
  try {
    retimeWaypoints({wp(0, Vec3(0, 0, 1), Vec3(0, 1, 1)), wp(0, Vec3(1, 0, 1), Vec3(1, 0, 1))});
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("waypoints[1].look_at"), std::string::npos) << e.what();
  }
  PathLimits l;
  l.max_speed_m_s = 0;
  try {
    l.check();
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("max_speed_m_s"), std::string::npos) << e.what();
  }
}

// ---------- YAML and the simulator ----------

std::string sceneYaml(const std::string& trajectory) {
  return R"(name: wall-waypoints
materials:
  - {name: concrete}
primitives:
  - {name: wall, type: box, center: [0, 0.1, 1.0], size: [4, 0.2, 2], material: concrete, object: true}
  - {name: ground, type: plane, center: [0, 0, 0], size: [12, 12], material: concrete}
trajectory:
)" + trajectory;
}

const char* kWaypointsYaml = R"(  static_start_s: 1.0
  waypoints:
    - {time_s: 0, position: [-1.0, -0.8, 1.2], look_at: [-1.0, 0, 1.2]}
    - {time_s: 2.5, position: [0.0, -0.8, 1.25], look_at: [0.0, 0, 1.2]}
    - {time_s: 5.0, position: [1.0, -0.8, 1.2], look_at: [1.2, 0, 1.1]}
)";

std::string parseError(const std::string& yaml) {
  try {
    parseSceneSpec(yaml, "test.yaml");
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "no throw";
}

TEST(WaypointYaml, ParsesWaypointsAndDefaultsTheDuration) {
  const SceneSpec s = parseSceneSpec(sceneYaml(kWaypointsYaml), "test.yaml");
  ASSERT_EQ(s.trajectory.waypoints.size(), 3u);
  EXPECT_EQ(s.trajectory.waypoints[1].time_s, 2.5);
  EXPECT_EQ(s.trajectory.waypoints[2].position, Vec3(1.0, -0.8, 1.2));
  EXPECT_EQ(s.trajectory.waypoints[2].look_at, Vec3(1.2, 0, 1.1));
  EXPECT_EQ(s.trajectory.duration_s, 6.0);  // static start + last time_s when duration_s is absent
  const SceneSpec longer = parseSceneSpec(sceneYaml(std::string(kWaypointsYaml) + "  duration_s: 9\n"), "t.yaml");
  EXPECT_EQ(longer.trajectory.duration_s, 9.0);
  EXPECT_TRUE(parseSceneSpec(sceneYaml("  waypoints: []\n"), "t.yaml").trajectory.waypoints.empty());
}

TEST(WaypointYaml, ErrorsNameTheField) {
  struct Case {
    std::string trajectory, field, why;
  };
  const std::vector<Case> cases = {
      {"  waypoints:\n    - {time_s: 0, position: [0, -1, 1], look_at: [0, 0, 1]}\n"
       "    - {time_s: 1, position: [1, -1, 1], look_at: [1, 0, 1]}\n"
       "    - {time_s: 2.5, position: [2, -1, 1], look_at: [2, 0, 1]}\n"
       "    - {time_s: 2.5, position: [3, -1, 1], look_at: [3, 0, 1]}\n",
       "'trajectory.waypoints[3].time_s'", "must be greater than the previous (2.5)"},
      {"  waypoints:\n    - {time_s: 0.2, position: [0, -1, 1], look_at: [0, 0, 1]}\n"
       "    - {time_s: 1, position: [1, -1, 1], look_at: [1, 0, 1]}\n",
       "'trajectory.waypoints[0].time_s'", "must be 0"},
      {"  waypoints:\n    - {time_s: 0, position: [0, -1, 1], look_at: [0, 0, 1]}\n"
       "    - {time_s: 1, position: [1, -1, 1]}\n",
       "'trajectory.waypoints[1].look_at'", "missing"},
      {"  waypoints:\n    - {time_s: 0, position: [0, -1, 1], look_at: [0, 0, 1], speed: 2}\n"
       "    - {time_s: 1, position: [1, -1, 1], look_at: [1, 0, 1]}\n",
       "'trajectory.waypoints[0].speed'", "unknown field"},
      {"  waypoints:\n    - {time_s: 0, position: [0, -1, 1], look_at: [0, 0, 1]}\n"
       "    - {time_s: 1, position: [1, -1], look_at: [1, 0, 1]}\n",
       "'trajectory.waypoints[1].position'", "expected [x, y, z]"},
      {"  waypoints:\n    - {time_s: 0, position: [0, -1, 1], look_at: [0, 0, 1]}\n"
       "    - {time_s: one, position: [1, -1, 1], look_at: [1, 0, 1]}\n",
       "'trajectory.waypoints[1].time_s'", "expected a number"},
      {"  waypoints:\n    - {time_s: 0, position: [0, -1, 1], look_at: [0, 0, 1]}\n"
       "    - {time_s: 1, position: [1, -1, 1], look_at: [1, -1, 1]}\n",
       "'trajectory.waypoints[1].look_at'", "must differ from position"},
      {"  waypoints:\n    - {time_s: 0, position: [0, -1, 1], look_at: [0, 0, 1]}\n",
       "'trajectory.waypoints'", "at least 2"},
      {"  waypoints: {time_s: 0}\n", "'trajectory.waypoints'", "expected a list"},
      {"  duration_s: 4\n  waypoints:\n    - {time_s: 0, position: [0, -1, 1], look_at: [0, 0, 1]}\n"
       "    - {time_s: 3, position: [1, -1, 1], look_at: [1, 0, 1]}\n",
       "'trajectory.duration_s'", "must cover static_start_s"},
  };
  for (const auto& c : cases) {
    const std::string e = parseError(sceneYaml(c.trajectory));
    EXPECT_NE(e.find("test.yaml"), std::string::npos) << e;
    EXPECT_NE(e.find(c.field), std::string::npos) << e;
    EXPECT_NE(e.find(c.why), std::string::npos) << e;
  }
  // SceneSpec::check() applies the same rules to specs built in code.
  SceneSpec s = parseSceneSpec(sceneYaml(kWaypointsYaml), "test.yaml");
  s.trajectory.waypoints[2].time_s = 1.0;
  try {
    s.check();
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("trajectory.waypoints[2].time_s"), std::string::npos) << e.what();
  }
}

TEST(WaypointScene, SimulatorRunsImuAndLidarOnAWaypointScene) {
  SceneSpec spec = parseSceneSpec(sceneYaml(kWaypointsYaml), "test.yaml");
  spec.rig.noise_free = true;
  const auto shared = std::make_shared<const SceneSpec>(spec);
  const Scene scene(shared);
  const BodyTrajectory traj(spec.trajectory, spec.geometry_seed, spec.rig.calibration.T_imu_camera());
  std::mt19937_64 rng(2);
  ImuSimOptions io;
  io.t_begin_s = 2.0;
  io.t_end_s = 2.1;
  const auto imu = simulateImu(traj, spec.rig, 0, rng, io);
  ASSERT_EQ(imu.size(), 21u);
  for (const auto& m : imu) {
    const BodyState s = traj.state(static_cast<double>(m.t) / kNsPerSecond);
    EXPECT_LT((m.gyro - s.omega_body).norm(), 1e-6);  // stamps are whole nanoseconds
  }
  // One sweep mid-path: the points lie on the wall or the ground at their firing poses.
  const double t_sweep = 3.2;
  const LidarScan scan = simulateLidarSweep(scene, traj, spec.rig, t_sweep, 0, rng);
  ASSERT_GT(scan.points.size(), 1000u);
  std::size_t on_wall = 0;
  double max_surface = 0;
  for (const auto& pt : scan.points) {
    const Pose T = traj.T_world_imu(t_sweep + pt.time_offset) * spec.rig.calibration.T_imu_lidar;
    const Vec3 p = T * Vec3(pt.x, pt.y, pt.z);
    const Vec3 o = T.translation();
    const auto hit = scene.raycast({o, (p - o).normalized()});
    ASSERT_TRUE(hit);
    max_surface = std::max(max_surface, (scene.closestSurfacePoint(hit->primitive, p) - p).norm());
    on_wall += hit->primitive == 0;
  }
  std::printf("waypoint scene sweep at %.1f s: %zu points, %zu on the wall, max surface distance %.3g m\n", t_sweep,
              scan.points.size(), on_wall, max_surface);
  EXPECT_LT(max_surface, 1e-5);
  EXPECT_GT(on_wall, 1000u);

  // The whole simulator (LiDAR + IMU only, first 0.3 s) on the same scene.
  const std::string out = (std::filesystem::temp_directory_path() / "crackscan_paths_test_sim").string();
  std::filesystem::remove_all(out);
  SimulateOptions so;
  so.out_dir = out;
  so.duration_s = 0.3;
  so.write_images = false;
  so.format = SimulateOptions::Format::kFolder;
  const SimulationSummary sum = simulate(spec, so);
  EXPECT_GE(sum.imu_samples, 60u);
  EXPECT_GE(sum.scans, 2u);
  std::filesystem::remove_all(out);
}

}  // namespace
}  // namespace crackscan::sim
