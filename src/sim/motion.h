#pragma once
// CONTRACT for the motion part of the simulator (owned by the motion helper): the ground-truth rig
// trajectory and the IMU and LiDAR measurements taken along it.
//
// Frames (core/pose.h convention): world z up, gravity (0, 0, -9.81). The body frame is the IMU.
// The camera and LiDAR are rigid on the rig with RigSpec::calibration:
//   T_world_camera = T_world_imu * T_imu_lidar * T_lidar_camera.
//
// LiDAR mounting (decided here, from the reference extrinsics): R_imu_lidar is about 180 deg about
// z and the camera looks along LiDAR -y with image "up" = LiDAR +z. The trajectory keeps the
// camera's image up close to world up, so the LiDAR spin axis stays near vertical and the camera's
// optical axis lies in the LiDAR's zero-elevation plane: whatever the camera aims at sits in the
// middle of the +-20.15 deg vertical field of view. Azimuth follows Hesai: 0 at LiDAR +y, growing
// clockwise seen from above (towards +x); the sweep seam (azimuth 0) is therefore behind the
// camera, and the object the camera looks at is never split between two sweeps.
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <optional>
#include <random>
#include <vector>

#include "core/sensor_data.h"
#include "sim/scene.h"

namespace crackscan::sim {

constexpr double kGravity = 9.81;  ///< [m/s^2]
inline Vec3 gravityWorld() { return Vec3(0.0, 0.0, -kGravity); }

/// Shape of the handheld path beyond what TrajectorySpec says.
struct BodyTrajectoryOptions {
  double ramp_s = 3.0;                   ///< [s] C2 blend from rest into motion after static_start_s
                                         ///< (at most half the moving time); on a waypoint path
                                         ///< only the tremor's fade-in and fade-out
  double start_angle_deg = -90.0;        ///< [deg] polar angle of the start point on the ellipse
  double vertical_cycles_per_loop = 2.0; ///< up/down cycles of height_amplitude per revolution
  int tremor_terms = 3;                  ///< sinusoids per tremor axis (3 position + 3 rotation)
  double tremor_min_hz = 0.4;            ///< [Hz] tremor band (hand sway; slow enough for 200 Hz)
  double tremor_max_hz = 2.5;            ///< [Hz]
  /// Throws std::invalid_argument naming the bad field.
  void check() const;
};

/// Full kinematic state of the body (IMU) frame at one time.
struct BodyState {
  Pose T_world_imu = Pose::Identity();
  Vec3 v_world = Vec3::Zero();      ///< [m/s]
  Vec3 a_world = Vec3::Zero();      ///< [m/s^2] (without gravity)
  Vec3 omega_body = Vec3::Zero();   ///< [rad/s] in the IMU frame
};

/// Smooth ground-truth body (IMU) trajectory with analytic derivatives.
///
/// The camera centre follows a counter-clockwise ellipse (seen from above) around spec.center
/// at the absolute world height spec.height (+- height_amplitude, slow), plus hand tremor; the
/// camera's optical axis points at spec.look_at, its image up stays close to world up, and a small
/// rotation tremor is added. The IMU pose follows from the camera pose through T_imu_camera.
/// Everything is a closed-form function of t differentiated exactly (second-order forward-mode
/// derivatives), so IMU samples are consistent with the poses to rounding. For t <= static_start_s
/// the rig is exactly at rest; t < 0 gives the rest pose, t > duration continues the motion.
///
/// With spec.waypoints (>= 2) the camera centre and its look-at point instead follow C2 piecewise
/// quintic curves through the waypoints (position and look-at exactly at each time_s, counted from
/// the end of the static start), starting from rest (zero velocity and acceleration) at the first
/// waypoint and stopping at the last one; the tremor fades in after the start and out before the
/// stop, so from static_start_s + last time_s on the rig holds the final pose exactly.
/// duration_s must be at least static_start_s + the last time_s.
class BodyTrajectory {
 public:
  /// Throws std::invalid_argument naming the bad TrajectorySpec / options field. Pass the rig's
  /// calibration.T_imu_camera() (the default is the reference rig).
  BodyTrajectory(const TrajectorySpec& spec, std::uint64_t seed,
                 const Pose& T_imu_camera = referenceRigCalibration().T_imu_camera(),
                 const BodyTrajectoryOptions& options = {});
  double duration() const;              ///< [s]
  Pose T_world_imu(double t) const;     ///< t in [0, duration]
  Vec3 velocity_world(double t) const;  ///< [m/s]
  Vec3 acceleration_world(double t) const;   ///< [m/s^2]
  Vec3 angular_velocity_body(double t) const;  ///< [rad/s] in the IMU frame
  /// Pose and derivatives from one evaluation (cheaper than the four calls above).
  BodyState state(double t) const;
  /// T_world_imu(t) * T_imu_camera.
  Pose T_world_camera(double t) const;
  const Pose& T_imu_camera() const { return T_imu_camera_; }
  const TrajectorySpec& spec() const { return spec_; }

 private:
  struct Sinusoid {
    double amplitude = 0;  ///< [m] or [rad]
    double omega = 0;      ///< [rad/s]
    double phase = 0;      ///< [rad]
  };
  TrajectorySpec spec_;
  BodyTrajectoryOptions options_;
  Pose T_imu_camera_;
  double phi0_ = 0;        ///< [rad] start polar angle
  double loop_rate_ = 0;   ///< [rad/s] polar angle rate after the ramp
  std::vector<Sinusoid> tremor_[6];  ///< x y z [m] in world, rx ry rz [rad] in the camera frame
  // Waypoint path (empty: ellipse). Segment i spans knot_s_[i]..knot_s_[i+1] (time since the end
  // of the static start); a curve there is sum_k coeff[k] x^k with x in [0, 1] across the segment.
  using Quintic = std::array<Vec3, 6>;
  std::vector<double> knot_s_;        ///< [s] waypoint times
  std::vector<Quintic> centre_poly_;  ///< [m] camera centre, one per segment
  std::vector<Quintic> target_poly_;  ///< [m] look-at point, one per segment
};

/// True IMU biases at one sample (ground truth for estimator tests).
struct ImuBias {
  Vec3 gyro = Vec3::Zero();  ///< [rad/s]
  Vec3 acc = Vec3::Zero();   ///< [m/s^2]
};

struct ImuSimOptions {
  ImuBias initial_bias;   ///< turn-on bias (ignored when rig.noise_free)
  double t_begin_s = 0.0; ///< [s] trajectory time of the first sample
  double t_end_s = -1.0;  ///< [s] last sample at or before this; < 0: trajectory duration
};

/// IMU samples at rig.imu_rate_hz from the analytic trajectory (+ gravity 9.81 along -z, noise, bias).
/// gyro = omega_body + b_g + n_g; acc = R_world_imu^T (a_world - g_world) + b_a + n_a, with white
/// noise sigma = density * sqrt(rate) and bias random walks sigma = rw * sqrt(1 / rate) per sample.
/// Sample k is taken at trajectory time k / rate and stamped t0 + k / rate (ns). orientation is
/// left identity (unknown), as the estimator must not see ground truth.
std::vector<ImuSample> simulateImu(const BodyTrajectory& traj, const RigSpec& rig, TimeNs t0, std::mt19937_64& rng);
/// Same, with options; `true_bias` (optional) receives the bias in effect at each sample.
std::vector<ImuSample> simulateImu(const BodyTrajectory& traj, const RigSpec& rig, TimeNs t0,
                                   std::mt19937_64& rng, const ImuSimOptions& options,
                                   std::vector<ImuBias>* true_bias = nullptr);

/// Beam geometry of the spinning LiDAR (RigSpec fields; Hesai azimuth convention, see top).
int lidarColumns(const RigSpec& rig);  ///< azimuth steps per sweep: round(360 / horizontal step)
/// Elevation of a channel [rad]: channels spaced by lidar_vertical_step_deg, symmetric about the
/// horizontal; ring 0 is the lowest beam.
double lidarChannelElevation(const RigSpec& rig, int channel);
/// Unit beam direction in the LiDAR frame.
Vec3 lidarBeamDirection(const RigSpec& rig, int column, int channel);
/// [s] firing time of a column after the sweep start: column / (columns * rate).
double lidarColumnTimeOffset(const RigSpec& rig, int column);
/// Hesai-like reflectivity 0..255: lidar_reflectivity * 255 * cos(incidence) (Lambertian), rounded.
float lidarIntensity(double reflectivity, double cos_incidence);

/// The two Scene queries the LiDAR needs (must be safe to call from several threads at once).
using RaycastFn = std::function<std::optional<SurfaceHit>(const Ray& ray, double t_min, double t_max)>;
using AppearanceFn = std::function<Appearance(const SurfaceHit& hit)>;

/// One sweep over any surface model. Columns run in parallel (TBB); the result depends only on
/// the inputs and one draw from `rng`, not on the thread count. Points are in the LiDAR frame at
/// their own firing time (raw, motion-distorted), ordered by column then channel.
LidarScan simulateLidarSweep(const RaycastFn& raycast, const AppearanceFn& appearance,
                             const BodyTrajectory& traj, const RigSpec& rig, double t_start,
                             TimeNs t0, std::mt19937_64& rng);

/// One LiDAR sweep starting at time t_start [s], each point stamped as the head spins.
/// Ground truth for tests: every point is rig-noise away from a Scene surface.
/// stamp = t0 + t_start (header stamp = sweep start); time_offset = firing time - t_start; ring =
/// channel. Uses rig.calibration.T_imu_lidar: T_world_lidar(t) = T_world_imu(t) * T_imu_lidar.
/// (Inline so that users of the generic overload do not need the Scene's symbols.)
inline LidarScan simulateLidarSweep(const Scene& scene, const BodyTrajectory& traj, const RigSpec& rig,
                                    double t_start, TimeNs t0, std::mt19937_64& rng) {
  return simulateLidarSweep(
      [&scene](const Ray& ray, double t_min, double t_max) { return scene.raycast(ray, t_min, t_max); },
      [&scene](const SurfaceHit& hit) { return scene.appearance(hit); }, traj, rig, t_start, t0, rng);
}

/// Platform-independent random numbers (std distributions differ between standard libraries).
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  ///< [0, 1)
  /// Standard normal (Box-Muller; one value per call, two uniforms).
  double gaussian() {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  }
  /// Hash of two values, for independent streams (e.g. seed x sweep x column).
  static std::uint64_t mix(std::uint64_t a, std::uint64_t b) {
    SplitMix64 g(a ^ (b * 0xD1B54A32D192ED03ULL + 0x8CB92BA72F3D8DD7ULL));
    g.next();
    return g.next();
  }

 private:
  std::uint64_t state_;
};

}  // namespace crackscan::sim
