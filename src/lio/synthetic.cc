#include "lio/synthetic.h"

#include <cmath>
#include <memory>
#include <string>

#include "sim/scene_spec.h"

namespace crackscan::lio::synthetic {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

Box box(const Vec3& c, const Vec3& size, double yaw_deg = 0, double pitch_deg = 0) {
  Box b;
  b.T_world_box = makePose(Mat3(Eigen::AngleAxisd(yaw_deg * kDeg, Vec3::UnitZ()) *
                                Eigen::AngleAxisd(pitch_deg * kDeg, Vec3::UnitY())),
                           c);
  b.half = 0.5 * size;
  return b;
}

// 0 -> 1 over [0, 1] with zero first and second derivatives at both ends.
double smootherstep(double x) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  return x * x * x * (x * (6 * x - 15) + 10);
}

}  // namespace

Scene::Scene(const std::vector<Box>& boxes) {
  auto spec = std::make_shared<sim::SceneSpec>();
  spec->name = "lio-synthetic";
  sim::MaterialSpec m;
  m.name = "plain";
  m.type = sim::MaterialType::kPlain;
  spec->materials.push_back(m);
  for (const Box& b : boxes) {
    sim::PrimitiveSpec p;
    p.name = "box" + std::to_string(spec->primitives.size());
    p.type = sim::PrimitiveType::kBox;
    p.T_world_local = b.T_world_box;
    p.size = 2 * b.half;
    spec->primitives.push_back(p);
  }
  world_ = std::make_shared<const sim::Scene>(spec);
}

std::optional<double> Scene::raycast(const Vec3& origin, const Vec3& dir, double t_min, double t_max) const {
  // sim's box hit: the entering face from outside, or the far face from inside (room walls).
  const auto hit = world_->raycast(sim::Ray{origin, dir}, t_min, t_max);
  if (!hit) return std::nullopt;
  return hit->t;
}

Scene roomScene() {
  return Scene({
      box(Vec3(0, 0, 1.5), Vec3(8, 6, 3)),                    // room (seen from inside)
      box(Vec3(2.2, 1.4, 1.5), Vec3(0.5, 0.5, 3.0)),          // pillar
      box(Vec3(-1.8, -1.2, 0.4), Vec3(1.0, 0.6, 0.8), 30),    // rotated box
      box(Vec3(0.3, 1.6, 0.84), Vec3(1.58, 0.3, 0.08)),       // walkway slab
      box(Vec3(-0.3, 1.6, 0.4), Vec3(0.1, 0.3, 0.8)),         // its supports
      box(Vec3(0.9, 1.6, 0.4), Vec3(0.1, 0.3, 0.8)),
      box(Vec3(-2.5, 2.0, 1.0), Vec3(1.2, 0.05, 1.6), 20, 15),  // tilted board
  });
}

Scene floorOnlyScene() { return Scene({box(Vec3(0, 0, -0.05), Vec3(100, 100, 0.1))}); }

Vec3 Motion::position(double t) const {
  const double tau = t - s_.static_s;
  const double ramp = smootherstep(tau);
  Vec3 p = s_.center;
  for (int a = 0; a < 3; ++a) p(a) += ramp * s_.amp(a) * std::sin(2 * kPi * s_.freq(a) * tau);
  return p;
}

Mat3 Motion::rotation(double t) const {
  const double tau = t - s_.static_s;
  const double ramp = smootherstep(tau);
  Vec3 a;
  for (int i = 0; i < 3; ++i)
    a(i) = (s_.rpy0_deg(i) + ramp * s_.rpy_amp_deg(i) * std::sin(2 * kPi * s_.rpy_freq(i) * tau)) * kDeg;
  return (Eigen::AngleAxisd(a(2), Vec3::UnitZ()) * Eigen::AngleAxisd(a(1), Vec3::UnitY()) *
          Eigen::AngleAxisd(a(0), Vec3::UnitX()))
      .toRotationMatrix();
}

Pose Motion::T_world_imu(double t) const { return makePose(rotation(t), position(t)); }

Vec3 Motion::velocity(double t) const {
  const double h = 1e-5;
  return (position(t + h) - position(t - h)) / (2 * h);
}

Vec3 Motion::acceleration(double t) const {
  const double h = 1e-4;
  return (position(t + h) - 2 * position(t) + position(t - h)) / (h * h);
}

Vec3 Motion::omega_body(double t) const {
  const double h = 1e-5;
  return logSO3(rotation(t - h).transpose() * rotation(t + h)) / (2 * h);
}

Pose referenceTimuLidar() {
  Mat3 R;
  R << -0.999932976767, 0.00906085500713, -0.0072071408771, -0.00925659733277, -0.999576009547,
      0.0276064583681, -0.00695394700164, 0.027671321695, 0.999592887418;
  return makePose(Quat(R).normalized(), Vec3(-0.064336, 0.047986, 0.100924));
}

std::vector<ImuSample> simulateImu(const Motion& m, const RigSpec& rig, std::mt19937_64& rng) {
  std::vector<ImuSample> out;
  std::normal_distribution<double> nd(0.0, 1.0);
  const double dt = 1.0 / rig.imu_rate_hz;
  const Vec3 g(0, 0, -rig.gravity);
  const double sg = rig.gyro_noise / std::sqrt(dt), sa = rig.acc_noise / std::sqrt(dt);
  const int n = static_cast<int>(std::floor(m.spec().duration_s * rig.imu_rate_hz + 1e-9)) + 1;
  for (int i = 0; i < n; ++i) {
    const double t = i * dt;
    ImuSample s;
    s.t = rig.t0 + fromSeconds(t);
    const Mat3 R = m.T_world_imu(t).linear();
    s.gyro = m.omega_body(t) + rig.gyro_bias;
    s.acc = R.transpose() * (m.acceleration(t) - g) + rig.acc_bias;
    if (sg > 0)
      for (int a = 0; a < 3; ++a) s.gyro(a) += sg * nd(rng);
    if (sa > 0)
      for (int a = 0; a < 3; ++a) s.acc(a) += sa * nd(rng);
    out.push_back(s);
  }
  return out;
}

LidarScan simulateSweep(const Scene& scene, const Motion& m, const RigSpec& rig, double t_start,
                        std::mt19937_64& rng) {
  LidarScan scan;
  scan.stamp = rig.t0 + fromSeconds(t_start);
  std::normal_distribution<double> nd(0.0, 1.0);
  const double period = 1.0 / rig.rate_hz;
  std::vector<Vec3> dirs(static_cast<std::size_t>(rig.channels));
  scan.points.reserve(static_cast<std::size_t>(rig.channels * rig.azimuth_steps));
  for (int j = 0; j < rig.azimuth_steps; ++j) {
    const double frac = static_cast<double>(j) / rig.azimuth_steps;
    const double t = t_start + frac * period;
    const Pose T_wl = m.T_world_imu(t) * rig.T_imu_lidar;
    const double az = 2 * kPi * frac;
    for (int c = 0; c < rig.channels; ++c) {
      const double el = (-0.5 * rig.vfov_deg + rig.vfov_deg * c / std::max(1, rig.channels - 1)) * kDeg;
      const Vec3 d_l(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
      const Vec3 d_w = T_wl.linear() * d_l;
      auto hit = scene.raycast(T_wl.translation(), d_w, 1e-6, rig.max_range_m);
      if (!hit) continue;
      double r = *hit;
      if (rig.range_noise_m > 0) r += rig.range_noise_m * nd(rng);
      if (r < rig.min_range_m || r > rig.max_range_m) continue;
      LidarPoint p;
      const Vec3 pl = d_l * r;
      p.x = static_cast<float>(pl.x());
      p.y = static_cast<float>(pl.y());
      p.z = static_cast<float>(pl.z());
      p.intensity = static_cast<float>(50 + c);
      p.time_offset = static_cast<float>(t - t_start);
      p.ring = static_cast<std::uint16_t>(c);
      scan.points.push_back(p);
    }
  }
  return scan;
}

std::vector<LidarScan> simulateSweeps(const Scene& scene, const Motion& m, const RigSpec& rig,
                                      std::mt19937_64& rng) {
  std::vector<LidarScan> scans;
  const double period = 1.0 / rig.rate_hz;
  for (int k = 0;; ++k) {
    const double t0 = k * period;
    if (t0 + period > m.spec().duration_s + 1e-9) break;
    scans.push_back(simulateSweep(scene, m, rig, t0, rng));
  }
  return scans;
}

Trajectory groundTruth(const Motion& m, const RigSpec& rig, double rate_hz) {
  std::vector<StampedPose> poses;
  const int n = static_cast<int>(std::floor(m.spec().duration_s * rate_hz + 1e-9)) + 1;
  for (int i = 0; i < n; ++i) {
    const double t = i / rate_hz;
    poses.push_back({rig.t0 + fromSeconds(t), m.T_world_imu(t)});
  }
  return Trajectory(std::move(poses));
}

}  // namespace crackscan::lio::synthetic
