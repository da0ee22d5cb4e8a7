#pragma once
// Test helper shared by motion_test and paths_test: a body trajectory's analytic derivatives
// against central differences of its poses.
#include <algorithm>

#include "core/pose.h"
#include "sim/motion.h"

namespace crackscan::sim::testing {

/// Largest differences over t in [t0, t1) at `step`: velocity [m/s], acceleration [m/s^2] (second
/// difference; rounding ~ 1e-16 / h^2), angular velocity [rad/s] (body frame).
struct DerivativeErrors {
  double v = 0, a = 0, w = 0;
};

inline DerivativeErrors derivativeErrors(const BodyTrajectory& traj, double t0, double t1, double step,
                                         double h = 1e-4) {
  DerivativeErrors e;
  for (double t = t0; t < t1; t += step) {
    const Pose Tm = traj.T_world_imu(t - h), T = traj.T_world_imu(t), Tp = traj.T_world_imu(t + h);
    const Vec3 v_fd = (Tp.translation() - Tm.translation()) / (2 * h);
    const Vec3 a_fd = (Tp.translation() - 2 * T.translation() + Tm.translation()) / (h * h);
    const Vec3 w_fd = logSO3(Tm.linear().transpose() * Tp.linear()) / (2 * h);
    e.v = std::max(e.v, (v_fd - traj.velocity_world(t)).norm());
    e.a = std::max(e.a, (a_fd - traj.acceleration_world(t)).norm());
    e.w = std::max(e.w, (w_fd - traj.angular_velocity_body(t)).norm());
  }
  return e;
}

}  // namespace crackscan::sim::testing
