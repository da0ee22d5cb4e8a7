#pragma once
// CONTRACT for the motion part of the simulator (owned by the motion helper).
#include <random>
#include <vector>

#include "core/sensor_data.h"
#include "sim/scene.h"

namespace crackscan::sim {

/// Smooth ground-truth body (IMU) trajectory with analytic derivatives.
class BodyTrajectory {
 public:
  BodyTrajectory(const TrajectorySpec& spec, std::uint64_t seed);
  double duration() const;              ///< [s]
  Pose T_world_imu(double t) const;     ///< t in [0, duration]
  Vec3 velocity_world(double t) const;  ///< [m/s]
  Vec3 acceleration_world(double t) const;   ///< [m/s^2]
  Vec3 angular_velocity_body(double t) const;  ///< [rad/s] in the IMU frame
};

/// IMU samples at rig.imu_rate_hz from the analytic trajectory (+ gravity 9.81 along -z, noise, bias).
std::vector<ImuSample> simulateImu(const BodyTrajectory& traj, const RigSpec& rig, TimeNs t0, std::mt19937_64& rng);

/// One LiDAR sweep starting at time t_start [s], each point stamped as the head spins.
/// Ground truth for tests: every point is rig-noise away from a Scene surface.
LidarScan simulateLidarSweep(const Scene& scene, const BodyTrajectory& traj, const RigSpec& rig,
                             double t_start, TimeNs t0, std::mt19937_64& rng);

}  // namespace crackscan::sim
