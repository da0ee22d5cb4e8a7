// Tests of the motion part of the simulator: trajectory derivatives, IMU consistency (integration
// against ground truth), LiDAR geometry, timing, noise and determinism.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>

#include "sim/motion.h"
#include "sim/motion_testing.h"
#include "sim/scene_spec.h"

namespace crackscan::sim {
namespace {

// ---------- helpers ----------

/// A box standing on a bounded floor (z = 0) under a ceiling (so that every azimuth has returns):
/// analytic ground truth independent of the scene part.
struct BoxOnFloor {
  Vec3 box_min{-0.79, -0.15, 0.0}, box_max{0.79, 0.15, 0.45};
  double floor_half = 6.0;  // [m] keeps ranges short (float coordinates stay < 1e-6 m exact)
  double ceiling_z = 3.0;   // [m]
  double floor_reflectivity = 0.2, box_reflectivity = 0.45;

  std::optional<SurfaceHit> raycast(const Ray& ray, double t_min, double t_max) const {
    std::optional<SurfaceHit> best;
    for (int k = 0; k < 2 && std::abs(ray.direction.z()) > 1e-12; ++k) {  // floor, ceiling
      const double z = k == 0 ? 0.0 : ceiling_z;
      const double t = (z - ray.origin.z()) / ray.direction.z();
      const Vec3 p = ray.origin + t * ray.direction;
      if (t >= t_min && t <= t_max && (!best || t < best->t) && std::abs(p.x()) <= floor_half &&
          std::abs(p.y()) <= floor_half) {
        SurfaceHit h;
        h.t = t;
        h.p_world = p;
        h.n_world = k == 0 ? Vec3::UnitZ() : Vec3(-Vec3::UnitZ());
        h.primitive = k == 0 ? 0 : 2;
        h.face = 0;
        best = h;
      }
    }
    // Slab method; the entering face gives the normal.
    double t_near = -1e300, t_far = 1e300;
    int face = -1;
    for (int a = 0; a < 3; ++a) {
      if (std::abs(ray.direction[a]) < 1e-15) {
        if (ray.origin[a] < box_min[a] || ray.origin[a] > box_max[a]) return best;
        continue;
      }
      double t0 = (box_min[a] - ray.origin[a]) / ray.direction[a];
      double t1 = (box_max[a] - ray.origin[a]) / ray.direction[a];
      int f = 2 * a + 1;  // entering through the min side: -axis face
      if (t0 > t1) {
        std::swap(t0, t1);
        f = 2 * a;
      }
      if (t0 > t_near) {
        t_near = t0;
        face = f;
      }
      t_far = std::min(t_far, t1);
    }
    if (t_near <= t_far && t_near >= t_min && t_near <= t_max && (!best || t_near < best->t)) {
      SurfaceHit h;
      h.t = t_near;
      h.p_world = ray.origin + t_near * ray.direction;
      h.n_world = Vec3::Zero();
      h.n_world[face / 2] = face % 2 == 0 ? 1.0 : -1.0;
      h.primitive = 1;
      h.face = face;
      best = h;
    }
    return best;
  }
  Appearance appearance(const SurfaceHit& hit) const {
    Appearance a;
    a.lidar_reflectivity = hit.primitive == 1 ? box_reflectivity : floor_reflectivity;
    a.is_concrete = hit.primitive == 1;
    return a;
  }
  /// Unsigned distance from p to the nearest surface (independent of any ray).
  double boxDistance(const Vec3& p) const {
    const Vec3 c = 0.5 * (box_min + box_max), h = 0.5 * (box_max - box_min);
    const Vec3 q = (p - c).cwiseAbs() - h;
    return q.maxCoeff() > 0 ? q.cwiseMax(0.0).norm() : -q.maxCoeff();
  }
  double distance(const Vec3& p) const {
    const double d_box = boxDistance(p);
    double d_floor = 1e300;
    if (std::abs(p.x()) <= floor_half && std::abs(p.y()) <= floor_half)
      d_floor = std::min(std::abs(p.z()), std::abs(p.z() - ceiling_z));
    return std::min(d_box, d_floor);
  }
  RaycastFn raycastFn() const {
    return [this](const Ray& r, double a, double b) { return raycast(r, a, b); };
  }
  AppearanceFn appearanceFn() const {
    return [this](const SurfaceHit& h) { return appearance(h); };
  }
};

TrajectorySpec testTrajectory() {
  TrajectorySpec s;  // defaults: 120 s, 1 loop, 2 s static start, tremor on
  s.radius_x = 1.6;  // LiDAR stays beyond its 0.5 m blind zone from the box
  s.radius_y = 1.0;
  s.look_at = Vec3(0, 0, 0.3);
  return s;
}

RigSpec noiseFreeRig() {
  RigSpec r;
  r.noise_free = true;
  return r;
}

using Vec4 = Eigen::Vector4d;  // quaternion (w, x, y, z)

Vec4 qdot(const Vec4& q, const Vec3& w) {  // dq/dt = 0.5 q (x) (0, w)
  const Quat Q(q[0], q[1], q[2], q[3]);
  const Quat r = Q * Quat(0.0, w.x(), w.y(), w.z());
  return 0.5 * Vec4(r.w(), r.x(), r.y(), r.z());
}
Mat3 rot(const Vec4& q) { return Quat(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix(); }

struct Integrated {
  double max_position_error = 0;  ///< [m]
  double max_rotation_error = 0;  ///< [rad]
  double max_velocity_error = 0;  ///< [m/s]
};

/// RK4 with step 2 dt on the raw samples (k, k+1, k+2 as start, middle, end) of
/// dR/dt = R [w]x, dv/dt = R a + g, dp/dt = v, from the true state at sample `first`.
Integrated integrateImu(const std::vector<ImuSample>& imu, const BodyTrajectory& traj, double rate,
                        std::size_t first, std::size_t steps) {
  const Vec3 g = gravityWorld();
  const BodyState s0 = traj.state(first / rate);
  const Quat q0(s0.T_world_imu.linear());
  Vec4 q(q0.w(), q0.x(), q0.y(), q0.z());
  Vec3 v = s0.v_world, p = s0.T_world_imu.translation();
  const double h = 2.0 / rate;
  Integrated out;
  for (std::size_t n = 0; n < steps; ++n) {
    const std::size_t k = first + 2 * n;
    const ImuSample &m0 = imu[k], &m1 = imu[k + 1], &m2 = imu[k + 2];
    const Vec4 kq1 = qdot(q, m0.gyro);
    const Vec3 kv1 = rot(q) * m0.acc + g, kp1 = v;
    const Vec4 q2 = q + 0.5 * h * kq1;
    const Vec3 v2 = v + 0.5 * h * kv1;
    const Vec4 kq2 = qdot(q2, m1.gyro);
    const Vec3 kv2 = rot(q2) * m1.acc + g, kp2 = v2;
    const Vec4 q3 = q + 0.5 * h * kq2;
    const Vec3 v3 = v + 0.5 * h * kv2;
    const Vec4 kq3 = qdot(q3, m1.gyro);
    const Vec3 kv3 = rot(q3) * m1.acc + g, kp3 = v3;
    const Vec4 q4 = q + h * kq3;
    const Vec3 v4 = v + h * kv3;
    const Vec4 kq4 = qdot(q4, m2.gyro);
    const Vec3 kv4 = rot(q4) * m2.acc + g, kp4 = v4;
    q += h / 6.0 * (kq1 + 2.0 * kq2 + 2.0 * kq3 + kq4);
    q.normalize();
    v += h / 6.0 * (kv1 + 2.0 * kv2 + 2.0 * kv3 + kv4);
    p += h / 6.0 * (kp1 + 2.0 * kp2 + 2.0 * kp3 + kp4);
    const BodyState s = traj.state((k + 2) / rate);
    out.max_position_error = std::max(out.max_position_error, (p - s.T_world_imu.translation()).norm());
    out.max_velocity_error = std::max(out.max_velocity_error, (v - s.v_world).norm());
    out.max_rotation_error =
        std::max(out.max_rotation_error, logSO3(rot(q).transpose() * s.T_world_imu.linear()).norm());
  }
  return out;
}

struct Residuals {
  std::size_t count = 0, over4 = 0, over6 = 0;
  double max_abs = 0, mean = 0, rms = 0, max_surface = 0, median_surface = 0;
};

/// Puts every point back into the world with the pose at its own firing time and compares its
/// range with a fresh raycast along the same beam (and with the distance to the true surface).
Residuals residuals(const LidarScan& scan, const BoxOnFloor& scene, const BodyTrajectory& traj,
                    const RigSpec& rig, double t_start, double sigma, bool use_start_pose = false) {
  Residuals r;
  double sum = 0, sum2 = 0;
  std::vector<double> surface;
  for (const auto& pt : scan.points) {
    const double t = t_start + (use_start_pose ? 0.0 : static_cast<double>(pt.time_offset));
    const Pose T_world_lidar = traj.T_world_imu(t) * rig.calibration.T_imu_lidar;
    const Vec3 p_world = T_world_lidar * Vec3(pt.x, pt.y, pt.z);
    const Vec3 o = T_world_lidar.translation();
    const double range = (p_world - o).norm();
    const auto hit = scene.raycast({o, (p_world - o) / range}, 1e-6, 1e9);
    const double res = hit ? range - hit->t : 1e9;
    ++r.count;
    sum += res;
    sum2 += res * res;
    r.max_abs = std::max(r.max_abs, std::abs(res));
    surface.push_back(scene.distance(p_world));
    r.max_surface = std::max(r.max_surface, surface.back());
    if (std::abs(res) > 4 * sigma) ++r.over4;
    if (std::abs(res) > 6 * sigma) ++r.over6;
  }
  if (r.count) {
    std::nth_element(surface.begin(), surface.begin() + surface.size() / 2, surface.end());
    r.median_surface = surface[surface.size() / 2];
    r.mean = sum / r.count;
    r.rms = std::sqrt(sum2 / r.count);
  }
  return r;
}

// ---------- trajectory ----------

TEST(Trajectory, StaticStartIsExactlyAtRest) {
  const BodyTrajectory traj(testTrajectory(), 7);
  const Pose T0 = traj.T_world_imu(0.0);
  for (double t = 0.0; t <= testTrajectory().static_start_s; t += 0.01) {
    const BodyState s = traj.state(t);
    EXPECT_EQ(s.v_world, Vec3::Zero()) << t;
    EXPECT_EQ(s.a_world, Vec3::Zero()) << t;
    EXPECT_EQ(s.omega_body, Vec3::Zero()) << t;
    EXPECT_TRUE(s.T_world_imu.isApprox(T0, 1e-15)) << t;
  }
  // Just after the start the C2 ramp makes velocity and acceleration grow from zero continuously.
  const double ts = testTrajectory().static_start_s;
  EXPECT_LT(traj.velocity_world(ts + 1e-3).norm(), 1e-8);
  EXPECT_LT(traj.acceleration_world(ts + 1e-3).norm(), 1e-4);
  EXPECT_GT(traj.velocity_world(ts + 2.0).norm(), 1e-3);
}

TEST(Trajectory, DerivativesMatchCentralDifferences) {
  const BodyTrajectory traj(testTrajectory(), 3);
  const testing::DerivativeErrors e = testing::derivativeErrors(traj, 1.0, 119.0, 1.37);
  const double max_v = e.v, max_a = e.a, max_w = e.w;
  EXPECT_LT(max_v, 1e-7);
  EXPECT_LT(max_a, 1e-4);  // second difference: rounding ~ 1e-16 / h^2
  EXPECT_LT(max_w, 1e-7);
}

TEST(Trajectory, CameraAimsAtTargetWithImageUpAndLidarSeesIt) {
  const TrajectorySpec spec = testTrajectory();
  const BodyTrajectory traj(spec, 11);
  const Pose T_lidar_camera = referenceRigCalibration().T_lidar_camera;
  const Pose T_imu_lidar = referenceRigCalibration().T_imu_lidar;
  double max_elevation_deg = 0;
  for (double t = 0.0; t <= spec.duration_s; t += 0.5) {
    const Pose T_wc = traj.T_world_camera(t);
    EXPECT_TRUE(T_wc.isApprox(traj.T_world_imu(t) * T_imu_lidar * T_lidar_camera, 1e-12));
    const Vec3 to_target = (spec.look_at - T_wc.translation()).normalized();
    const double angle_deg = std::acos(std::clamp(T_wc.linear().col(2).dot(to_target), -1.0, 1.0)) * 180 / M_PI;
    EXPECT_LT(angle_deg, 2.0 * spec.tremor_amplitude_deg + 0.3) << t;  // rotation + position tremor
    // Image up (-y camera) on the world-up side, roll small: x camera stays horizontal.
    EXPECT_GT(-T_wc.linear().col(1).z(), 0.3) << t;
    EXPECT_LT(std::abs(T_wc.linear().col(0).z()), 0.02) << t;
    // The target sits near the middle of the LiDAR's vertical field of view.
    const Vec3 p_lidar = (traj.T_world_imu(t) * T_imu_lidar).inverse() * spec.look_at;
    const double elevation_deg = std::asin(p_lidar.normalized().z()) * 180 / M_PI;
    // (The extrinsic tilts the LiDAR ~1.6 deg, and the camera sits 7 cm below the LiDAR: parallax.)
    max_elevation_deg = std::max(max_elevation_deg, std::abs(elevation_deg));
  }
  std::printf("target elevation in the LiDAR frame: max |%.2f| deg (field of view +-20.15 deg)\n", max_elevation_deg);
  EXPECT_LT(max_elevation_deg, 6.0);
}

TEST(Trajectory, CounterClockwiseAroundCentre) {
  TrajectorySpec spec = testTrajectory();
  spec.tremor_amplitude_m = 0;
  spec.tremor_amplitude_deg = 0;
  const BodyTrajectory smooth(spec, 1);
  for (double t = spec.static_start_s + 0.05; t <= spec.duration_s; t += 0.25) {
    const Vec3 r = smooth.T_world_camera(t).translation() - spec.center;
    // Camera centre velocity from the IMU's: v_c = v_i + w x (R t_ic).
    const BodyState s = smooth.state(t);
    const Vec3 lever = s.T_world_imu.linear() * smooth.T_imu_camera().translation();
    const Vec3 v_c = s.v_world + (s.T_world_imu.linear() * s.omega_body).cross(lever);
    EXPECT_GT(r.cross(v_c).z(), 0.0) << t;
  }
  // With tremor: the unwrapped polar angle turns by 2 pi * loops, and the mean angular momentum is positive.
  const BodyTrajectory traj(testTrajectory(), 1);
  double turned = 0, momentum = 0, prev = 0;
  for (int i = 0; i <= 12000; ++i) {
    const double t = spec.duration_s * i / 12000.0;
    const BodyState s = traj.state(t);
    const Vec3 r = s.T_world_imu.translation() - spec.center;
    const double a = std::atan2(r.y(), r.x());
    if (i > 0) turned += std::remainder(a - prev, 2 * M_PI);
    prev = a;
    momentum += r.cross(s.v_world).z();
  }
  EXPECT_NEAR(turned, 2 * M_PI * spec.loops, 0.05);
  EXPECT_GT(momentum, 0.0);
}

TEST(Trajectory, DeterministicPerSeedAndRejectsBadSpec) {
  const BodyTrajectory a(testTrajectory(), 5), b(testTrajectory(), 5), c(testTrajectory(), 6);
  EXPECT_TRUE(a.T_world_imu(33.3).isApprox(b.T_world_imu(33.3), 0.0));
  EXPECT_GT((a.T_world_imu(33.3).translation() - c.T_world_imu(33.3).translation()).norm(), 1e-5);
  TrajectorySpec bad = testTrajectory();
  bad.radius_y = 0;
  EXPECT_THROW(BodyTrajectory(bad, 1), std::invalid_argument);
  bad = testTrajectory();
  bad.duration_s = 1.5;  // not after the 2 s static start
  try {
    BodyTrajectory t(bad, 1);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("duration_s"), std::string::npos);
  }
  bad = testTrajectory();
  bad.look_at = Vec3(0, 0, -50);  // straight down from everywhere on the path
  bad.radius_x = bad.radius_y = 0.1;
  EXPECT_THROW(BodyTrajectory(bad, 1), std::invalid_argument);
}

// ---------- IMU ----------

TEST(Imu, NoiseFreeIntegrationReproducesTrajectory) {
  const BodyTrajectory traj(testTrajectory(), 42);
  const RigSpec rig = noiseFreeRig();
  std::mt19937_64 rng(1);
  const auto imu = simulateImu(traj, rig, 0, rng);
  // 10 s from the static start (covers the ramp) and 10 s in the middle of the loop.
  for (const double t_begin : {0.0, 50.0}) {
    const auto first = static_cast<std::size_t>(std::llround(t_begin * rig.imu_rate_hz));
    const Integrated e = integrateImu(imu, traj, rig.imu_rate_hz, first, 1000);
    std::printf("IMU RK4 over 10 s from t=%.0f s: position %.3g m, velocity %.3g m/s, rotation %.3g rad\n",
                t_begin, e.max_position_error, e.max_velocity_error, e.max_rotation_error);
    EXPECT_LT(e.max_position_error, 1e-3) << t_begin;
    EXPECT_LT(e.max_rotation_error, 1e-5) << t_begin;
  }
}

TEST(Imu, NoiseFreeIntegrationOnEveryPreset) {
  // The presets' paths (e.g. the 12 s demo loop at ~0.5 m/s) through the same check.
  for (const std::string& name : presetNames()) {
    const SceneSpec spec = presetScene(name);
    RigSpec rig = spec.rig;
    rig.noise_free = true;
    const BodyTrajectory traj(spec.trajectory, spec.geometry_seed, rig.calibration.T_imu_camera());
    std::mt19937_64 rng(1);
    const auto imu = simulateImu(traj, rig, 0, rng);
    const double span = std::min(10.0, traj.duration() - 0.1);
    const auto steps = static_cast<std::size_t>(span * rig.imu_rate_hz / 2);
    const Integrated e = integrateImu(imu, traj, rig.imu_rate_hz, 0, steps);
    std::printf("IMU RK4 on preset %s over %.1f s: position %.3g m, rotation %.3g rad\n", name.c_str(), span,
                e.max_position_error, e.max_rotation_error);
    EXPECT_LT(e.max_position_error, 1e-3) << name;
    // The camera target stays inside the LiDAR's vertical field of view.
    double max_elevation_deg = 0;
    for (double t = 0; t <= traj.duration(); t += 0.25) {
      const Vec3 p = (traj.T_world_imu(t) * rig.calibration.T_imu_lidar).inverse() * spec.trajectory.look_at;
      max_elevation_deg = std::max(max_elevation_deg, std::abs(std::asin(p.normalized().z())) * 180 / M_PI);
    }
    EXPECT_LT(max_elevation_deg, 0.5 * rig.lidar_vertical_fov_deg - 5.0) << name;
  }
}

TEST(Imu, StaticStartMeasuresGravityOnly) {
  const BodyTrajectory traj(testTrajectory(), 9);
  const RigSpec rig = noiseFreeRig();
  std::mt19937_64 rng(1);
  const TimeNs t0 = 1'700'000'000LL * kNsPerSecond;
  const auto imu = simulateImu(traj, rig, t0, rng);
  ASSERT_EQ(imu.size(), static_cast<std::size_t>(std::llround(traj.duration() * rig.imu_rate_hz)) + 1);
  const Mat3 R0 = traj.T_world_imu(0).linear();
  const Vec3 expected = R0.transpose() * Vec3(0, 0, kGravity);
  for (std::size_t k = 0; k < imu.size(); ++k) {
    EXPECT_EQ(imu[k].t, t0 + static_cast<TimeNs>(k) * 5'000'000LL);
    if (k / rig.imu_rate_hz > testTrajectory().static_start_s) break;
    EXPECT_LT(imu[k].gyro.norm(), 1e-15);
    EXPECT_LT((imu[k].acc - expected).norm(), 1e-12);
  }
  // The rig is held upright-ish: specific force mostly along IMU +z (LiDAR spin axis ~ up).
  EXPECT_GT(expected.normalized().z(), 0.5);
}

TEST(Imu, NoiseAndBiasFollowTheDensities) {
  const BodyTrajectory traj(testTrajectory(), 9);
  RigSpec rig;
  ImuSimOptions opt;
  opt.initial_bias.gyro = Vec3(0.002, -0.001, 0.003);
  opt.initial_bias.acc = Vec3(0.05, 0.02, -0.04);
  opt.t_end_s = 2.0;  // static part only: the signal is constant, the rest is noise + bias
  std::mt19937_64 rng(3);
  std::vector<ImuBias> bias;
  const auto imu = simulateImu(traj, rig, 0, rng, opt, &bias);
  ASSERT_EQ(imu.size(), 401u);
  ASSERT_EQ(bias.size(), imu.size());
  EXPECT_EQ(bias.front().gyro, opt.initial_bias.gyro);
  const Vec3 f = traj.T_world_imu(0).linear().transpose() * Vec3(0, 0, kGravity);
  double sg = 0, sa = 0;
  for (std::size_t k = 0; k < imu.size(); ++k) {
    sg += (imu[k].gyro - bias[k].gyro).squaredNorm();
    sa += (imu[k].acc - f - bias[k].acc).squaredNorm();
  }
  const double n = 3.0 * imu.size();
  EXPECT_NEAR(std::sqrt(sg / n), rig.gyro_noise_density * std::sqrt(rig.imu_rate_hz),
              0.08 * rig.gyro_noise_density * std::sqrt(rig.imu_rate_hz));
  EXPECT_NEAR(std::sqrt(sa / n), rig.acc_noise_density * std::sqrt(rig.imu_rate_hz),
              0.08 * rig.acc_noise_density * std::sqrt(rig.imu_rate_hz));
  // Random walk: after 2 s the drift is of order rw * sqrt(2 s), far below the white noise.
  const double drift = (bias.back().acc - bias.front().acc).norm();
  EXPECT_GT(drift, 0.0);
  EXPECT_LT(drift, 6 * rig.acc_bias_random_walk * std::sqrt(2.0) * std::sqrt(3.0));
  // Deterministic per rng seed.
  std::mt19937_64 rng2(3);
  const auto again = simulateImu(traj, rig, 0, rng2, opt);
  EXPECT_EQ(again.back().acc, imu.back().acc);
}

// ---------- LiDAR ----------

TEST(Lidar, BeamGeometryFollowsTheXt32) {
  const RigSpec rig;
  EXPECT_EQ(lidarColumns(rig), 2000);
  EXPECT_NEAR(lidarChannelElevation(rig, 0) * 180 / M_PI, -20.15, 1e-9);
  EXPECT_NEAR(lidarChannelElevation(rig, 31) * 180 / M_PI, 20.15, 1e-9);
  EXPECT_TRUE(lidarBeamDirection(rig, 0, 15).normalized().isApprox(Vec3(0, std::cos(0.65 * M_PI / 180), -std::sin(0.65 * M_PI / 180)), 1e-12));
  EXPECT_GT(lidarBeamDirection(rig, 500, 16).x(), 0.99);   // 90 deg clockwise: +x
  EXPECT_LT(lidarBeamDirection(rig, 1000, 16).y(), -0.99); // 180 deg: -y, the camera's axis
  EXPECT_NEAR(lidarColumnTimeOffset(rig, 1999), 0.1 - 5e-5, 1e-15);
  EXPECT_EQ(lidarIntensity(0.5, 1.0), 128.0f);
  EXPECT_EQ(lidarIntensity(2.0, 0.5), 128.0f);
  EXPECT_EQ(lidarIntensity(0.5, -0.3), 0.0f);
}

TEST(Lidar, NoiseFreePointsLieOnTheSurfaceAtTheirFiringPose) {
  const BoxOnFloor scene;
  const BodyTrajectory traj(testTrajectory(), 21);
  const RigSpec rig = noiseFreeRig();
  std::mt19937_64 rng(5);
  for (const double t_start : {0.0, 37.0, 80.3}) {
    const LidarScan scan = simulateLidarSweep(scene.raycastFn(), scene.appearanceFn(), traj, rig, t_start, 0, rng);
    ASSERT_GT(scan.points.size(), 20000u);
    const Residuals r = residuals(scan, scene, traj, rig, t_start, rig.lidar_range_noise_m);
    std::printf("noise-free sweep at %.1f s: %zu points, max |range residual| %.3g m, max surface distance %.3g m\n",
                t_start, r.count, r.max_abs, r.max_surface);
    EXPECT_LT(r.max_surface, 1e-6);
    // Along the beam, float rounding of x y z is magnified by 1 / cos(incidence) at grazing hits.
    EXPECT_LT(r.max_abs, 1e-5);
    // Without per-point poses (sweep-start pose for all) the moving rig smears the cloud.
    if (t_start > 1) {
      const Residuals wrong = residuals(scan, scene, traj, rig, t_start, 0.005, true);
      std::printf("  same sweep with the sweep-start pose only: median surface distance %.3g m\n",
                  wrong.median_surface);
      EXPECT_GT(wrong.median_surface, 3e-4);
    }
  }
}

TEST(Lidar, NoisyRangesHaveTheRigSigma) {
  const BoxOnFloor scene;
  const BodyTrajectory traj(testTrajectory(), 21);
  const RigSpec rig;
  std::mt19937_64 rng(8);
  Residuals total;
  double sum = 0, sum2 = 0;
  for (const double t_start : {10.0, 60.0, 100.0}) {
    const LidarScan scan = simulateLidarSweep(scene.raycastFn(), scene.appearanceFn(), traj, rig, t_start, 0, rng);
    const Residuals r = residuals(scan, scene, traj, rig, t_start, rig.lidar_range_noise_m);
    total.count += r.count;
    total.over4 += r.over4;
    total.over6 += r.over6;
    total.max_abs = std::max(total.max_abs, r.max_abs);
    sum += r.mean * r.count;
    sum2 += r.rms * r.rms * r.count;
  }
  const double mean = sum / total.count, rms = std::sqrt(sum2 / total.count);
  std::printf("noisy: %zu points, mean %.3g m, rms %.4g m (sigma %.3g), > 4 sigma %.4f %%, max %.2f sigma\n",
              total.count, mean, rms, rig.lidar_range_noise_m, 100.0 * total.over4 / total.count,
              total.max_abs / rig.lidar_range_noise_m);
  EXPECT_LT(static_cast<double>(total.over4) / total.count, 1e-3);
  EXPECT_EQ(total.over6, 0u);
  EXPECT_NEAR(rms, rig.lidar_range_noise_m, 0.02 * rig.lidar_range_noise_m);
  EXPECT_LT(std::abs(mean), 1e-4);
}

TEST(Lidar, PointTimesFollowAzimuthAndSpanOneSweep) {
  const BoxOnFloor scene;
  const BodyTrajectory traj(testTrajectory(), 2);
  const RigSpec rig;
  std::mt19937_64 rng(4);
  const TimeNs t0 = 1'000 * kNsPerSecond;
  const LidarScan scan = simulateLidarSweep(scene.raycastFn(), scene.appearanceFn(), traj, rig, 42.5, t0, rng);
  ASSERT_FALSE(scan.points.empty());
  EXPECT_EQ(scan.stamp, t0 + 42'500'000'000LL);
  EXPECT_TRUE(scan.has_point_times);
  const int columns = lidarColumns(rig);
  float lo = 1e9f, hi = -1e9f, prev = -1.0f;
  std::size_t on_box = 0;
  for (const auto& p : scan.points) {
    EXPECT_GE(p.time_offset, prev);  // column order = firing order
    prev = p.time_offset;
    lo = std::min(lo, p.time_offset);
    hi = std::max(hi, p.time_offset);
    // The raw point's azimuth (Hesai: atan2(x, y), clockwise from +y) gives its firing column.
    double azimuth = std::atan2(p.x, p.y);
    if (azimuth < 0) azimuth += 2 * M_PI;
    const long column = std::lround(azimuth / (2 * M_PI) * columns) % columns;
    EXPECT_EQ(column, std::lround(p.time_offset * columns * rig.lidar_rate_hz));
    // Elevation gives the ring.
    const double elevation = std::asin(p.z / std::sqrt(double(p.x) * p.x + double(p.y) * p.y + double(p.z) * p.z));
    EXPECT_NEAR(elevation, lidarChannelElevation(rig, p.ring), 2e-3);  // noise-free direction, float rounding
    EXPECT_GE(p.intensity, 0.0f);
    EXPECT_LE(p.intensity, 255.0f);
    const Pose T = traj.T_world_imu(42.5 + p.time_offset) * rig.calibration.T_imu_lidar;
    const Vec3 p_world = T * Vec3(p.x, p.y, p.z);
    if (scene.boxDistance(p_world) < 0.03 && p_world.z() > 0.03) ++on_box;
  }
  EXPECT_GE(lo, 0.0f);
  EXPECT_GT(hi - lo, 0.095f);
  EXPECT_LT(hi, 0.1f);
  // The mounting lets the 40.3 deg field of view see the object the camera aims at.
  std::printf("sweep at 42.5 s: %zu points, %zu on the box, times %.5f .. %.5f s\n", scan.points.size(), on_box, lo, hi);
  EXPECT_GT(on_box, 1000u);
}

TEST(Lidar, IntensityFromReflectivityAndIncidence) {
  const BoxOnFloor scene;
  const BodyTrajectory traj(testTrajectory(), 2);
  const RigSpec rig = noiseFreeRig();
  std::mt19937_64 rng(4);
  const LidarScan scan = simulateLidarSweep(scene.raycastFn(), scene.appearanceFn(), traj, rig, 20.0, 0, rng);
  std::size_t checked = 0;
  for (const auto& p : scan.points) {
    const Pose T = traj.T_world_imu(20.0 + p.time_offset) * rig.calibration.T_imu_lidar;
    const Vec3 o = T.translation(), d = (T * Vec3(p.x, p.y, p.z) - o).normalized();
    const auto hit = scene.raycast({o, d}, 1e-6, 1e9);
    ASSERT_TRUE(hit);
    const float expected = lidarIntensity(scene.appearance(*hit).lidar_reflectivity, std::abs(hit->n_world.dot(d)));
    EXPECT_NEAR(p.intensity, expected, 1.0f);  // float rounding can flip a .5
    ++checked;
  }
  EXPECT_GT(checked, 0u);
}

TEST(Lidar, DeterministicForASeedWhateverTheThreads) {
  const BoxOnFloor scene;
  const BodyTrajectory traj(testTrajectory(), 2);
  const RigSpec rig;
  LidarScan a, b, c;
  {
    std::mt19937_64 rng(77);
    a = simulateLidarSweep(scene.raycastFn(), scene.appearanceFn(), traj, rig, 30.0, 0, rng);
  }
  {
    const tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    std::mt19937_64 rng(77);
    b = simulateLidarSweep(scene.raycastFn(), scene.appearanceFn(), traj, rig, 30.0, 0, rng);
  }
  {
    std::mt19937_64 rng(78);
    c = simulateLidarSweep(scene.raycastFn(), scene.appearanceFn(), traj, rig, 30.0, 0, rng);
  }
  ASSERT_EQ(a.points.size(), b.points.size());
  bool same = true, differs = false;
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    same = same && a.points[i].x == b.points[i].x && a.points[i].y == b.points[i].y &&
           a.points[i].z == b.points[i].z && a.points[i].intensity == b.points[i].intensity &&
           a.points[i].ring == b.points[i].ring && a.points[i].time_offset == b.points[i].time_offset;
    if (i < c.points.size()) differs = differs || a.points[i].x != c.points[i].x;
  }
  EXPECT_TRUE(same);
  EXPECT_TRUE(differs);
}

TEST(Lidar, NothingInRangeGivesAnEmptySweepAndBadRigThrows) {
  const BodyTrajectory traj(testTrajectory(), 2);
  RigSpec rig;
  std::mt19937_64 rng(1);
  const auto none = [](const Ray&, double, double) { return std::optional<SurfaceHit>(); };
  const auto look = [](const SurfaceHit&) { return Appearance{}; };
  EXPECT_TRUE(simulateLidarSweep(none, look, traj, rig, 5.0, 0, rng).points.empty());
  rig.lidar_rate_hz = 0;
  EXPECT_THROW(simulateLidarSweep(none, look, traj, rig, 5.0, 0, rng), std::invalid_argument);
}

// ---------- LiDAR on the scene part's Scene (the paper's walkway slab preset) ----------

TEST(LidarOnScene, WalkwaySlabSweepsLieOnSceneSurfaces) {
  SceneSpec spec = presetScene("walkway-slab");
  for (const bool noise_free : {true, false}) {
    spec.rig.noise_free = noise_free;
    const Scene scene(std::make_shared<const SceneSpec>(spec));
    const BodyTrajectory traj(spec.trajectory, spec.geometry_seed, spec.rig.calibration.T_imu_camera());
    const double sigma = spec.rig.lidar_range_noise_m;
    std::mt19937_64 rng(3);
    std::size_t count = 0, over4 = 0, over6 = 0, on_object = 0;
    double max_surface = 0, max_abs = 0, sum2 = 0;
    for (const double t_start : {1.0, 30.0, 61.7, 95.2}) {
      const LidarScan scan = simulateLidarSweep(scene, traj, spec.rig, t_start, 0, rng);
      for (const auto& pt : scan.points) {
        const Pose T_world_lidar = traj.T_world_imu(t_start + pt.time_offset) * spec.rig.calibration.T_imu_lidar;
        const Vec3 p_world = T_world_lidar * Vec3(pt.x, pt.y, pt.z);
        const Vec3 o = T_world_lidar.translation();
        const double range = (p_world - o).norm();
        const auto hit = scene.raycast({o, (p_world - o) / range});
        ASSERT_TRUE(hit);
        ++count;
        if (spec.primitives[hit->primitive].is_object) ++on_object;
        if (noise_free) {
          // Distance to the hit primitive's surface; float x y z keep ~6e-8 relative precision.
          const double d = (scene.closestSurfacePoint(hit->primitive, p_world) - p_world).norm();
          max_surface = std::max(max_surface, d / (1.0 + 0.1 * range));
        } else {
          const double res = range - hit->t;
          sum2 += res * res;
          max_abs = std::max(max_abs, std::abs(res));
          over4 += std::abs(res) > 4 * sigma;
          over6 += std::abs(res) > 6 * sigma;
        }
      }
    }
    std::printf("walkway-slab, %s: %zu points in 4 sweeps, %zu on the slab", noise_free ? "noise-free" : "noisy",
                count, on_object);
    if (noise_free) {
      std::printf(", max surface distance %.3g m per (1 + 0.1 range)\n", max_surface);
      EXPECT_LT(max_surface, 1e-6);
    } else {
      std::printf(", rms %.4g m, > 4 sigma %.4f %%, max %.2f sigma\n", std::sqrt(sum2 / count),
                  100.0 * over4 / count, max_abs / sigma);
      EXPECT_LT(static_cast<double>(over4) / count, 1e-3);
      EXPECT_EQ(over6, 0u);
    }
    EXPECT_GT(count, 40000u);
    EXPECT_GT(on_object, 1000u);  // the slab is in the field of view and beyond the blind zone
  }
}

}  // namespace
}  // namespace crackscan::sim
