#include "sim/paths.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace crackscan::sim {
namespace {

[[noreturn]] void bad(const std::string& field, const std::string& why) {
  throw std::invalid_argument("retimeWaypoints: " + field + " " + why);
}

double angleBetween(const Vec3& a, const Vec3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)); }

/// Peak camera centre speed [m/s] and angular rate [deg/s] on each segment of the tremor-free
/// path through `w`, with the camera as the body frame (its velocity and rate come out exactly).
void segmentPeaks(const std::vector<TrajectoryWaypoint>& w, std::vector<double>& speed, std::vector<double>& turn) {
  TrajectorySpec spec;
  spec.waypoints = w;
  spec.static_start_s = 0;
  spec.duration_s = w.back().time_s;
  spec.tremor_amplitude_m = 0;
  spec.tremor_amplitude_deg = 0;
  const BodyTrajectory traj(spec, 0, Pose::Identity());
  constexpr int kSamples = 64;  // per segment: the peaks of a quintic are resolved to ~0.1 %
  speed.assign(w.size() - 1, 0.0);
  turn.assign(w.size() - 1, 0.0);
  for (std::size_t k = 0; k + 1 < w.size(); ++k) {
    for (int j = 0; j <= kSamples; ++j) {
      const double t = w[k].time_s + (w[k + 1].time_s - w[k].time_s) * j / kSamples;
      const BodyState s = traj.state(t);
      speed[k] = std::max(speed[k], s.v_world.norm());
      turn[k] = std::max(turn[k], s.omega_body.norm() * 180.0 / M_PI);
    }
  }
}

}  // namespace

void PathLimits::check() const {
  auto fail = [](const std::string& f, const std::string& why) {
    throw std::invalid_argument("PathLimits: " + f + " " + why);
  };
  if (!(max_speed_m_s > 0) || !std::isfinite(max_speed_m_s)) fail("max_speed_m_s", "must be > 0 and finite");
  if (!(max_turn_deg_s > 0) || !std::isfinite(max_turn_deg_s)) fail("max_turn_deg_s", "must be > 0 and finite");
  if (!(min_segment_s > 0) || !std::isfinite(min_segment_s)) fail("min_segment_s", "must be > 0 and finite");
  if (!(margin >= 0 && margin < 1)) fail("margin", "must be in [0, 1)");
}

std::vector<TrajectoryWaypoint> retimeWaypoints(std::vector<TrajectoryWaypoint> w, const PathLimits& limits) {
  limits.check();
  if (w.size() < 2) bad("waypoints", "needs at least 2 waypoints, got " + std::to_string(w.size()));
  for (std::size_t i = 0; i < w.size(); ++i) {
    const std::string f = "waypoints[" + std::to_string(i) + "].";
    if (!w[i].position.allFinite()) bad(f + "position", "must be finite");
    if (!w[i].look_at.allFinite()) bad(f + "look_at", "must be finite");
    if (!((w[i].look_at - w[i].position).norm() > 0)) bad(f + "look_at", "must differ from position");
  }
  const double v_max = (1.0 - limits.margin) * limits.max_speed_m_s;
  const double w_max = (1.0 - limits.margin) * limits.max_turn_deg_s;

  // Segment averages first: distance / speed and view-direction angle / turn rate.
  std::vector<double> dt(w.size() - 1);
  for (std::size_t k = 0; k + 1 < w.size(); ++k) {
    const double distance = (w[k + 1].position - w[k].position).norm();
    const double angle_deg = angleBetween(w[k].look_at - w[k].position, w[k + 1].look_at - w[k + 1].position) *
                             180.0 / M_PI;
    dt[k] = std::max({limits.min_segment_s, distance / v_max, angle_deg / w_max});
  }
  auto applyTimes = [&] {
    w[0].time_s = 0;
    for (std::size_t k = 0; k < dt.size(); ++k) w[k + 1].time_s = w[k].time_s + dt[k];
  };

  // Stretch the segments whose true peak is over the limit. Stretching one segment changes its
  // neighbours' knot slopes (the spline is global), hence the iteration; it converges in a few
  // rounds, and a last uniform stretch settles any remainder exactly: the path is covariant under
  // a time scale (every knot slope scales by 1/k, so speeds and rates do too).
  std::vector<double> speed, turn;
  for (int round = 0; round < 30; ++round) {
    applyTimes();
    segmentPeaks(w, speed, turn);
    double worst = 0;
    for (std::size_t k = 0; k < dt.size(); ++k) {
      const double ratio = std::max(speed[k] / v_max, turn[k] / w_max);
      worst = std::max(worst, ratio);
      if (ratio > 1.0) dt[k] *= 1.02 * ratio;  // a little extra: the neighbours' stretch feeds back
    }
    if (worst <= 1.0) return w;
  }
  applyTimes();
  segmentPeaks(w, speed, turn);
  double worst = 1.0;
  for (std::size_t k = 0; k < dt.size(); ++k) worst = std::max({worst, speed[k] / v_max, turn[k] / w_max});
  for (double& d : dt) d *= worst;
  applyTimes();
  return w;
}

PathStats measurePath(const BodyTrajectory& trajectory, double dt) {
  if (!(dt > 0)) throw std::invalid_argument("measurePath: dt must be > 0, got " + std::to_string(dt));
  const Vec3 t_imu_camera = trajectory.T_imu_camera().translation();
  // Rigid lever: v_camera = v_imu + w_world x (R_world_imu t_imu_camera).
  auto cameraVelocity = [&](const BodyState& s) {
    const Mat3& R = s.T_world_imu.linear();
    return Vec3(s.v_world + (R * s.omega_body).cross(R * t_imu_camera));
  };
  constexpr double h = 1e-4;  // [s] central difference: truncation ~h^2 |v'''|, rounding ~1e-16 / h
  PathStats out;
  out.duration_s = trajectory.duration();
  const auto n = static_cast<long>(std::floor(out.duration_s / dt + 1e-9));
  for (long i = 0; i <= n; ++i) {
    const double t = i * dt;
    const BodyState s = trajectory.state(t);
    out.max_speed_m_s = std::max(out.max_speed_m_s, cameraVelocity(s).norm());
    out.max_turn_deg_s = std::max(out.max_turn_deg_s, s.omega_body.norm() * 180.0 / M_PI);
    const Vec3 a = (cameraVelocity(trajectory.state(t + h)) - cameraVelocity(trajectory.state(t - h))) / (2 * h);
    out.max_acc_m_s2 = std::max(out.max_acc_m_s2, a.norm());
  }
  return out;
}

}  // namespace crackscan::sim
