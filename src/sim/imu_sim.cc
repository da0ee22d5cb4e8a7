// IMU measurements from the analytic trajectory: specific force and body rate, plus white noise
// and bias random walks (continuous-time densities discretised at the sample rate).
#include <cmath>
#include <stdexcept>
#include <string>

#include "sim/motion.h"

namespace crackscan::sim {

std::vector<ImuSample> simulateImu(const BodyTrajectory& traj, const RigSpec& rig, TimeNs t0, std::mt19937_64& rng) {
  return simulateImu(traj, rig, t0, rng, ImuSimOptions{}, nullptr);
}

std::vector<ImuSample> simulateImu(const BodyTrajectory& traj, const RigSpec& rig, TimeNs t0,
                                   std::mt19937_64& rng, const ImuSimOptions& options,
                                   std::vector<ImuBias>* true_bias) {
  if (!(rig.imu_rate_hz > 0)) throw std::invalid_argument("simulateImu: rig.imu_rate_hz must be > 0");
  const double t_end = options.t_end_s < 0 ? traj.duration() : options.t_end_s;
  const double rate = rig.imu_rate_hz;
  // Sample indices k with k / rate in [t_begin, t_end] (1 ns slack against rounding).
  const auto k_begin = static_cast<std::int64_t>(std::ceil(options.t_begin_s * rate - 1e-9 * rate));
  const auto k_end = static_cast<std::int64_t>(std::floor(t_end * rate + 1e-9 * rate));
  std::vector<ImuSample> out;
  if (true_bias) true_bias->clear();
  if (k_end < k_begin) return out;
  out.reserve(static_cast<std::size_t>(k_end - k_begin + 1));
  if (true_bias) true_bias->reserve(out.capacity());

  // Discrete white noise: sigma_d = density * sqrt(rate); random walk step: rw * sqrt(dt).
  const double sqrt_rate = std::sqrt(rate);
  const double sigma_g = rig.gyro_noise_density * sqrt_rate;
  const double sigma_a = rig.acc_noise_density * sqrt_rate;
  const double step_bg = rig.gyro_bias_random_walk / sqrt_rate;
  const double step_ba = rig.acc_bias_random_walk / sqrt_rate;
  SplitMix64 noise(rng());
  auto gauss3 = [&noise]() { return Vec3(noise.gaussian(), noise.gaussian(), noise.gaussian()); };

  ImuBias bias = rig.noise_free ? ImuBias{} : options.initial_bias;
  const Vec3 g_world = gravityWorld();
  for (std::int64_t k = k_begin; k <= k_end; ++k) {
    const double t = static_cast<double>(k) / rate;
    const BodyState s = traj.state(t);
    ImuSample m;
    m.t = t0 + static_cast<TimeNs>(std::llround(static_cast<double>(k) * 1e9 / rate));
    m.gyro = s.omega_body;
    m.acc = s.T_world_imu.linear().transpose() * (s.a_world - g_world);
    if (!rig.noise_free) {
      m.gyro += bias.gyro + sigma_g * gauss3();
      m.acc += bias.acc + sigma_a * gauss3();
    }
    out.push_back(m);
    if (true_bias) true_bias->push_back(bias);
    if (!rig.noise_free) {
      bias.gyro += step_bg * gauss3();
      bias.acc += step_ba * gauss3();
    }
  }
  return out;
}

}  // namespace crackscan::sim
