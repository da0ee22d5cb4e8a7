#pragma once
// Test support for the odometry: a scene of boxes (sim box primitives, ray cast by sim::Scene),
// a smooth handheld-like motion with exact derivatives (numerically differentiated to ~1e-9) and
// IMU / spinning-LiDAR simulation with ideal sensors; not part of the pipeline. The filter's
// tests on sim's own trajectories and sensor models are in lio/sim_scenes.h.
#include <memory>
#include <optional>
#include <random>
#include <vector>

#include "core/pose.h"
#include "core/sensor_data.h"
#include "sim/scene.h"

namespace crackscan::lio::synthetic {

struct Box {
  Pose T_world_box = Pose::Identity();
  Vec3 half = Vec3::Constant(0.5);  ///< [m] half extents
};

/// Boxes seen from outside or inside (a room is a box the sensor sits in), as a sim::Scene.
class Scene {
 public:
  explicit Scene(const std::vector<Box>& boxes);
  /// Distance along the unit direction to the nearest surface in [t_min, t_max] (sim::Scene::raycast).
  std::optional<double> raycast(const Vec3& origin, const Vec3& dir, double t_min, double t_max) const;
  const sim::Scene& world() const { return *world_; }

 private:
  std::shared_ptr<const sim::Scene> world_;
};

Scene roomScene();       ///< 8 x 6 x 3 m room with a pillar, a rotated box, a slab on supports
Scene floorOnlyScene();  ///< one horizontal plane (degenerate for the point-to-plane update)

struct MotionSpec {
  double duration_s = 5.0;
  double static_s = 1.0;         ///< [s] at rest at the start
  Vec3 center = Vec3(0, 0, 1.2); ///< [m]
  Vec3 amp = Vec3(0.8, 0.5, 0.15);  ///< [m] sinusoid amplitudes
  Vec3 freq = Vec3(0.15, 0.2, 0.3); ///< [Hz]
  Vec3 rpy_amp_deg = Vec3(8, 6, 40);///< [deg] roll, pitch, yaw amplitudes
  Vec3 rpy_freq = Vec3(0.5, 0.4, 0.12);
  Vec3 rpy0_deg = Vec3(10, -5, 30); ///< [deg] static orientation (gravity not along z_imu)
};

class Motion {
 public:
  explicit Motion(const MotionSpec& spec) : s_(spec) {}
  Pose T_world_imu(double t) const;
  Vec3 velocity(double t) const;
  Vec3 acceleration(double t) const;
  Vec3 omega_body(double t) const;  ///< [rad/s] in the IMU frame
  const MotionSpec& spec() const { return s_; }

 private:
  Vec3 position(double t) const;
  Mat3 rotation(double t) const;
  MotionSpec s_;
};

struct RigSpec {
  Pose T_imu_lidar = Pose::Identity();
  int channels = 32;
  double vfov_deg = 40.3;
  int azimuth_steps = 2000;   ///< per revolution (0.18 deg)
  double rate_hz = 10.0;
  double range_noise_m = 0.0;
  double min_range_m = 0.3;
  double max_range_m = 60.0;
  double imu_rate_hz = 200.0;
  double gyro_noise = 0.0;   ///< [rad/s/sqrt(Hz)]
  double acc_noise = 0.0;    ///< [m/s^2/sqrt(Hz)]
  Vec3 gyro_bias = Vec3::Zero();
  Vec3 acc_bias = Vec3::Zero();
  double gravity = 9.81;
  TimeNs t0 = 1'700'000'000LL * kNsPerSecond;  ///< absolute stamp of t = 0
};

/// The reference rig's T_imu_lidar (reference-code-facts.md).
Pose referenceTimuLidar();

std::vector<ImuSample> simulateImu(const Motion& m, const RigSpec& rig, std::mt19937_64& rng);
LidarScan simulateSweep(const Scene& scene, const Motion& m, const RigSpec& rig, double t_start,
                        std::mt19937_64& rng);
/// All full sweeps in [0, duration].
std::vector<LidarScan> simulateSweeps(const Scene& scene, const Motion& m, const RigSpec& rig,
                                      std::mt19937_64& rng);
/// T_world_imu sampled at `rate_hz`, stamps rig.t0 + t.
Trajectory groundTruth(const Motion& m, const RigSpec& rig, double rate_hz = 200.0);

}  // namespace crackscan::lio::synthetic
