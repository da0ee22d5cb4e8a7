// Spinning LiDAR (Hesai XT32M2X-like): one ray per channel and azimuth column, each column fired
// at its own time from the pose the rig has then, so the raw sweep is motion-distorted.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "sim/motion.h"

namespace crackscan::sim {
namespace {

void checkLidarRig(const RigSpec& rig) {
  auto fail = [](const std::string& what) { throw std::invalid_argument("simulateLidarSweep: rig." + what); };
  if (rig.lidar_channels < 1 || rig.lidar_channels > 65535) fail("lidar_channels must be in [1, 65535]");
  if (!(rig.lidar_horizontal_step_deg > 0) || rig.lidar_horizontal_step_deg > 360)
    fail("lidar_horizontal_step_deg must be in (0, 360]");
  if (!(rig.lidar_vertical_step_deg >= 0)) fail("lidar_vertical_step_deg must be >= 0");
  if (!(rig.lidar_rate_hz > 0)) fail("lidar_rate_hz must be > 0");
  if (!(rig.lidar_range_noise_m >= 0)) fail("lidar_range_noise_m must be >= 0");
  if (!(rig.lidar_min_range_m >= 0) || !(rig.lidar_max_range_m > rig.lidar_min_range_m))
    fail("lidar_min_range_m/lidar_max_range_m need 0 <= min < max");
}

}  // namespace

int lidarColumns(const RigSpec& rig) {
  return std::max(1, static_cast<int>(std::lround(360.0 / rig.lidar_horizontal_step_deg)));
}

double lidarChannelElevation(const RigSpec& rig, int channel) {
  // 32 x 1.3 deg spans 40.3 deg: -20.15 .. +20.15 deg about the horizontal.
  return (channel - 0.5 * (rig.lidar_channels - 1)) * rig.lidar_vertical_step_deg * M_PI / 180.0;
}

Vec3 lidarBeamDirection(const RigSpec& rig, int column, int channel) {
  // Hesai: azimuth 0 along +y, clockwise seen from above (towards +x).
  const double azimuth = 2.0 * M_PI * column / lidarColumns(rig);
  const double elevation = lidarChannelElevation(rig, channel);
  const double c = std::cos(elevation);
  return Vec3(c * std::sin(azimuth), c * std::cos(azimuth), std::sin(elevation));
}

double lidarColumnTimeOffset(const RigSpec& rig, int column) {
  return column / (lidarColumns(rig) * rig.lidar_rate_hz);
}

float lidarIntensity(double reflectivity, double cos_incidence) {
  const double v = 255.0 * std::clamp(reflectivity, 0.0, 1.0) * std::clamp(cos_incidence, 0.0, 1.0);
  return static_cast<float>(std::round(v));
}

LidarScan simulateLidarSweep(const RaycastFn& raycast, const AppearanceFn& appearance,
                             const BodyTrajectory& traj, const RigSpec& rig, double t_start,
                             TimeNs t0, std::mt19937_64& rng) {
  checkLidarRig(rig);
  const int columns = lidarColumns(rig);
  const int channels = rig.lidar_channels;
  // One draw per sweep; each column derives its own stream from it, so the result does not
  // depend on how TBB splits the columns.
  const std::uint64_t sweep_seed = rng();
  const double sigma = rig.noise_free ? 0.0 : rig.lidar_range_noise_m;
  const Pose& T_imu_lidar = rig.calibration.T_imu_lidar;

  std::vector<double> cos_elevation(channels), sin_elevation(channels);
  for (int c = 0; c < channels; ++c) {
    cos_elevation[c] = std::cos(lidarChannelElevation(rig, c));
    sin_elevation[c] = std::sin(lidarChannelElevation(rig, c));
  }

  const std::size_t beams = static_cast<std::size_t>(channels) * columns;
  std::vector<LidarPoint> slots(beams);
  std::vector<char> valid(beams, 0);
  tbb::parallel_for(tbb::blocked_range<int>(0, columns, 16), [&](const tbb::blocked_range<int>& range) {
    for (int j = range.begin(); j < range.end(); ++j) {
      const double dt = lidarColumnTimeOffset(rig, j);
      const Pose T_world_lidar = traj.T_world_imu(t_start + dt) * T_imu_lidar;
      SplitMix64 noise(SplitMix64::mix(sweep_seed, static_cast<std::uint64_t>(j)));
      const double azimuth = 2.0 * M_PI * j / columns;  // as lidarBeamDirection
      const double sin_az = std::sin(azimuth), cos_az = std::cos(azimuth);
      for (int c = 0; c < channels; ++c) {
        const std::size_t i = static_cast<std::size_t>(j) * channels + c;
        const double n = sigma > 0 ? sigma * noise.gaussian() : 0.0;  // drawn for every beam
        const Vec3 d_lidar(cos_elevation[c] * sin_az, cos_elevation[c] * cos_az, sin_elevation[c]);
        const Ray ray{T_world_lidar.translation(), T_world_lidar.linear() * d_lidar};
        const auto hit = raycast(ray, 1e-6, rig.lidar_max_range_m);
        // The nearest surface blocks the beam: inside the blind zone there is no return at all.
        if (!hit || hit->t < rig.lidar_min_range_m) continue;
        const double range = hit->t + n;
        if (range < rig.lidar_min_range_m || range > rig.lidar_max_range_m) continue;
        const Vec3 p = range * d_lidar;
        LidarPoint& q = slots[i];
        q.x = static_cast<float>(p.x());
        q.y = static_cast<float>(p.y());
        q.z = static_cast<float>(p.z());
        q.intensity = lidarIntensity(appearance(*hit).lidar_reflectivity, std::abs(hit->n_world.dot(ray.direction)));
        q.time_offset = static_cast<float>(dt);
        q.ring = static_cast<std::uint16_t>(c);
        valid[i] = 1;
      }
    }
  });

  LidarScan scan;
  scan.stamp = t0 + static_cast<TimeNs>(std::llround(t_start * 1e9));
  scan.has_point_times = true;
  scan.points.reserve(static_cast<std::size_t>(std::count(valid.begin(), valid.end(), 1)));
  for (std::size_t i = 0; i < slots.size(); ++i)
    if (valid[i]) scan.points.push_back(slots[i]);
  return scan;
}

}  // namespace crackscan::sim
