#pragma once
// Test and bench support: hard cases for the odometry built on the project simulator (src/sim),
// and one call that simulates a case, runs the odometry and measures it against the ground truth.
// Scenes are YAML strings (sim::parseSceneSpec) so that a failing case can be written out and
// replayed with `crackscan simulate --scene`.
#include <memory>
#include <string>
#include <vector>

#include "lio/odometry.h"
#include "lio/trajectory_eval.h"
#include "sim/scene_spec.h"

namespace crackscan::lio::simcases {

/// Scene names accepted by sceneYaml / makeCase:
///   pier     circular bridge pier (cylinder r 0.3 m, vertical) + ground + deck soffit at 4 m +
///            four thin posts at 2.5-4.5 m; rig circles at 0.6 m from the surface (the scene)
///   column   the same pier with ground only (no deck, no posts): rotation about the axis and
///            translation along it are seen by the ground and the curvature only
///   wall     one wall + the ground: translation along the wall is unobservable
///   tunnel   inside a horizontal cylinder (r 2.5 m, 80 m long, axis x) with a flat floor: the
///            translation along the axis is unobservable
///   yard     ground + a few boxes and posts around an open point (fast turns)
///   walkway  (makeCase only) the walkway-slab preset unchanged; its first duration_s simulated
std::vector<std::string> sceneNames();
/// YAML text of a scene with its trajectory (duration_s total, static_start_s at rest, `loops`
/// revolutions of the path). Throws std::invalid_argument for an unknown name.
std::string sceneYaml(const std::string& name, double duration_s, double static_start_s = 2.0,
                      double loops = -1.0);

struct SimCase {
  std::string name;                  ///< for printing
  std::shared_ptr<sim::SceneSpec> spec;
  double duration_s = 8.0;           ///< [s] simulated
  std::uint64_t seed = 5;            ///< sensor noise
  double lidar_clock_offset_s = 0.0; ///< [s] added to every LiDAR stamp (its clock runs late)
  std::vector<int> drop_sweeps;      ///< sweep indices left out of the recording
  int dominant_plane_sweep = -1;     ///< in this sweep keep only `dominant_fraction` ground points
  double dominant_fraction = 0.95;   ///< (the rest of the sweep is thinned to make up 5 %)
  /// > 0: images are rendered at this rate and given to the odometry's camera aid.
  double camera_rate_hz = 0.0;
  double image_scale = 0.2;          ///< of the rig's camera (4096 px wide: 819 px)
};
/// spec from sceneYaml(scene, duration_s, static_start_s, loops).
SimCase makeCase(const std::string& scene, double duration_s, double static_start_s = 2.0, double loops = -1.0);

struct SimCaseResult {
  OdometryResult res;
  TrajectoryEvalResult eval;         ///< lidar-rate trajectory vs truth in the first IMU frame
  std::vector<double> t_s;           ///< [s] since the start, per estimated scan pose
  std::vector<double> err_m;         ///< [m] translation error per estimated scan pose (raw frames)
  std::vector<double> rot_err_deg;   ///< [deg]
  double max_err_m = 0, max_err_t_s = 0;
  double static_max_err_m = 0;       ///< [m] largest error while the rig is at rest
  double max_jump_m = 0, max_jump_t_s = 0;  ///< largest change of the error between consecutive poses
  /// Map consistency: fraction of map points farther than 3 cm from every true surface (ghosts),
  /// with the map taken into the scene frame by the true first pose.
  double map_ghost_fraction = 0;
  std::size_t map_points = 0;
  std::size_t images = 0;            ///< rendered and given to the camera aid
};
SimCaseResult runCase(const SimCase& c, const LioOptions& options);

/// One line of figures (ATE, max error, jump, quality counts).
std::string summary(const SimCaseResult& r);

}  // namespace crackscan::lio::simcases
