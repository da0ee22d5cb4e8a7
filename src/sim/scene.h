#pragma once
// Simulated scene: primitives with procedural concrete materials, cracks, distractors, clutter.
// YAML format: docs/scene-format.md. World frame: z up, metres.
//
// CONTRACT between the scene/render part (scene.*, render.*, ground_truth.*, simulator.*) and the
// motion part (trajectory.*, imu_sim.*, lidar_sim.*): the motion part uses only Scene::raycast,
// Scene::appearance, SceneSpec::rig and SceneSpec::trajectory. The scene part may add members.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/pose.h"

namespace crackscan::sim {

struct Ray {
  Vec3 origin;     ///< [m] world
  Vec3 direction;  ///< unit, world
};

struct SurfaceHit {
  double t = 0;          ///< [m] ray parameter (distance along the unit direction)
  Vec3 p_world;          ///< [m]
  Vec3 n_world;          ///< unit outward normal (cylinder with `inside`: towards the axis)
  int primitive = -1;    ///< index into SceneSpec::primitives
  int face = -1;         ///< box 0..5 (+x -x +y -y +z -z), plane 0, cylinder 0 side / 1 top / 2 bottom
};

/// What lies at a surface point besides the material.
enum class MarkingKind { kNone, kCrack, kJoint, kPen, kShadow, kMarker };

/// What a surface point looks like; used by the camera renderer and by LiDAR intensity.
struct Appearance {
  Vec3 albedo_rgb = Vec3::Constant(0.5);  ///< [0,1] linear, after cracks/stains/markers
  double lidar_reflectivity = 0.3;        ///< [0,1] -> intensity 0..255 (markers are retro-reflective)
  bool is_crack = false;                  ///< point lies inside a true crack footprint
  bool is_concrete = true;                ///< false for clutter
  MarkingKind marking = MarkingKind::kNone;  ///< strongest marking at the point
  int crack_id = -1;                      ///< crack index when is_crack
};

/// Handheld-rig sensor settings (defaults: paper-rig, see configs/rigs/paper-rig.yaml).
struct RigSpec {
  Calibration calibration = referenceRigCalibration();
  double camera_rate_hz = 5.0;
  double exposure_noise_sigma = 0.01;  ///< [0-1 grey] per-pixel noise
  double defocus_sigma_px = 0.0;       ///< [px] Gaussian blur, 0 = off
  double motion_blur = 0.0;            ///< 0 = off, 1 = exposure-time smear from the motion
  double exposure_time_s = 0.002;      ///< [s]
  int supersampling = 4;               ///< rays per pixel side (4 -> 16 rays/px)
  /// Supersample only pixels near a crack, marking, marker or silhouette (others: 1 ray, the
  /// grain is far coarser than a pixel). Off = every pixel gets supersampling^2 rays.
  bool adaptive_supersampling = true;
  double image_scale = 1.0;            ///< render at a fraction of the full resolution (demo)
  // LiDAR: Hesai XT32M2X
  int lidar_channels = 32;
  double lidar_vertical_fov_deg = 40.3;
  double lidar_vertical_step_deg = 1.3;
  double lidar_horizontal_step_deg = 0.18;
  double lidar_rate_hz = 10.0;
  double lidar_range_noise_m = 0.005;  ///< 1 sigma
  double lidar_min_range_m = 0.5;
  double lidar_max_range_m = 300.0;
  // IMU: low-cost MEMS at 200 Hz
  double imu_rate_hz = 200.0;
  double gyro_noise_density = 1.7e-4;   ///< [rad/s/sqrt(Hz)]
  double acc_noise_density = 2.0e-3;    ///< [m/s^2/sqrt(Hz)]
  double gyro_bias_random_walk = 2.0e-5;  ///< [rad/s^2/sqrt(Hz)]
  double acc_bias_random_walk = 3.0e-4;   ///< [m/s^3/sqrt(Hz)]
  bool noise_free = false;              ///< disable all sensor noise (tests)
};

/// One waypoint of a waypoint path (TrajectorySpec::waypoints).
struct TrajectoryWaypoint {
  double time_s = 0;          ///< [s] since the end of the static start; strictly increasing, first = 0
  Vec3 position = Vec3::Zero();  ///< [m] world camera centre at time_s
  Vec3 look_at = Vec3::Zero();   ///< [m] world point the camera aims at, at time_s
};

/// Handheld path: by default counter-clockwise loop(s) of an ellipse around the object; with
/// `waypoints`, a smooth path through them (lawnmower along a wall, arc under a deck, tunnel walk).
/// Tremor and the static start apply to both.
struct TrajectorySpec {
  /// Non-empty (>= 2): the camera centre and its look-at point follow smooth interpolating curves
  /// through these, and center/radius_*/height*/loops/look_at are ignored.
  std::vector<TrajectoryWaypoint> waypoints;
  Vec3 center = Vec3::Zero();      ///< [m] world point the path circles
  double radius_x = 1.2, radius_y = 0.6;  ///< [m] ellipse semi-axes of the path (stand-off 0.3-1 m)
  double height = 0.9;             ///< [m] rig height above ground
  double height_amplitude = 0.15;  ///< [m] slow up/down
  double duration_s = 120.0;       ///< [s] total, including the static start
  double static_start_s = 2.0;     ///< [s] at rest at the start
  double loops = 1.0;              ///< number of revolutions
  double tremor_amplitude_m = 0.003;   ///< [m]
  double tremor_amplitude_deg = 0.3;   ///< [deg]
  Vec3 look_at = Vec3::Zero();     ///< [m] the camera aims at this point (plus tremor)
};

// Geometry and materials: owned by the scene part (sim/scene_spec.h); declared here so the motion
// part compiles against a complete type.
struct SceneSpec;

/// A crack after draping onto its host surface: dense polyline (about 1 mm steps) on the surface.
struct CrackGeometry {
  int id = 0;                      ///< index into SceneSpec::cracks
  std::string name;
  int host = 0;                    ///< primitive index
  std::vector<Vec3> points;        ///< [m] world, on the surface
  std::vector<Vec3> normals;       ///< outward surface normal at each point
  std::vector<double> width_mm;    ///< true width at each point
  std::vector<double> depth_mm;
  std::vector<double> arc_mm;      ///< arc length from the first point
  /// [mm] growth drawn along the surface before the first / after the last point of the spec's
  /// line (CrackSpec::extend_*); shorter than asked where the surface ends (an open edge).
  double extension_start_mm = 0, extension_end_mm = 0;
  double length_mm() const { return arc_mm.empty() ? 0.0 : arc_mm.back(); }
};


class Scene {
 public:
  explicit Scene(std::shared_ptr<const SceneSpec> spec);
  /// Nearest hit with t in [t_min, t_max], or nullopt.
  std::optional<SurfaceHit> raycast(const Ray& ray, double t_min = 1e-6, double t_max = 1e9) const;
  Appearance appearance(const SurfaceHit& hit) const;
  const SceneSpec& spec() const { return *spec_; }
  const RigSpec& rig() const;
  const TrajectorySpec& trajectory() const;

  /// Draped cracks (ground truth geometry), in SceneSpec::cracks order.
  const std::vector<CrackGeometry>& cracks() const;
  /// True when a crack, marking or marker lies within `radius` [m] of the hit point (footprint).
  bool featureNear(const SurfaceHit& hit, double radius) const;
  /// Distance [m] from p to crack `id`'s centre line, minus its local half-width (<= 0: inside).
  /// Brute force over the polyline (an independent check of the grid lookup, for tests).
  double signedDistanceToCrack(const Vec3& p, int id) const;
  /// Closest point on primitive `i`'s surface to p (cracks are draped with it).
  Vec3 closestSurfacePoint(int primitive, const Vec3& p, int* face = nullptr) const;
  /// Walks `length_mm` on primitive `i`'s surface from p (snapped first) along `direction`
  /// (projected onto the tangent plane), carried over edges onto the next face, in 1 mm steps.
  /// Returns the points after the start (the walk ends early where the surface does); their
  /// outward normals in *normals when given. Used to grow cracks and to place new ones (epochs).
  std::vector<Vec3> walkOnSurface(int primitive, const Vec3& p, const Vec3& direction, double length_mm,
                                  std::vector<Vec3>* normals = nullptr) const;

  struct Impl;

 private:
  std::shared_ptr<const SceneSpec> spec_;
  std::shared_ptr<const Impl> impl_;  // face grids of marking segments, textures
};

}  // namespace crackscan::sim
