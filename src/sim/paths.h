#pragma once
// Waypoint handheld paths (TrajectorySpec::waypoints): timing waypoints so that the rig moves like
// a careful operator, and measuring what a trajectory really does.
#include <vector>

#include "sim/motion.h"

namespace crackscan::sim {

/// How fast a handheld operator moves the rig along a waypoint path.
struct PathLimits {
  double max_speed_m_s = 0.5;    ///< [m/s] camera centre speed
  double max_turn_deg_s = 45.0;  ///< [deg/s] camera angular rate (turn of the viewing direction)
  double min_segment_s = 0.5;    ///< [s] shortest time between two waypoints
  double margin = 0.05;          ///< aim this fraction under both limits (the path is sampled, not bounded)
  /// Throws std::invalid_argument naming the bad field.
  void check() const;
};

/// Sets time_s of every waypoint (first 0) so that the smooth path BodyTrajectory builds through
/// them keeps its camera centre speed under max_speed_m_s and its camera angular rate under
/// max_turn_deg_s, tremor excluded (the hand adds up to tremor_amplitude * 2 pi * tremor_max_hz).
/// Starts from the segment length / speed and the angle between consecutive look directions /
/// turn rate, then stretches the segments where the true path (which starts and stops at rest and
/// overshoots the segment averages, about 1.9 x on the first and last segments) runs too fast,
/// until every segment is under (1 - margin) of the limits. Positions and look-at points are kept.
/// Throws std::invalid_argument naming the field for fewer than 2 waypoints, non-finite values, a
/// look-at point on its position or a path that looks straight up or down.
std::vector<TrajectoryWaypoint> retimeWaypoints(std::vector<TrajectoryWaypoint> waypoints,
                                                const PathLimits& limits = {});

/// What a trajectory does, measured on the true poses.
struct PathStats {
  double max_speed_m_s = 0;    ///< [m/s] camera centre
  double max_turn_deg_s = 0;   ///< [deg/s] camera (= rig) angular rate
  double max_acc_m_s2 = 0;     ///< [m/s^2] camera centre, without gravity
  double duration_s = 0;       ///< [s] trajectory duration (the span measured)
};

/// Samples t = 0, dt, ... up to duration: camera centre velocity v_imu + w x (R_world_imu t_imu_camera)
/// and angular rate |w| exactly from the trajectory's jets, camera centre acceleration by a central
/// difference of that velocity (h = 1e-4 s). Throws std::invalid_argument for dt <= 0.
PathStats measurePath(const BodyTrajectory& trajectory, double dt = 0.005);

}  // namespace crackscan::sim
