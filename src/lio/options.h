#pragma once
// Settings of the LiDAR-inertial odometry. Defaults are the close-range inspection settings of
// the reference rig (reference-code-facts.md: blind 0.5 m, max range 10-20 m, 2 cm voxels).
#include <string>

namespace crackscan::lio {

struct LioOptions {
  // --- scan preprocessing
  double blind_m = 0.5;          ///< [m] points closer to the LiDAR are dropped
  double max_range_m = 15.0;     ///< [m] points farther are dropped
  int point_stride = 1;          ///< keep every n-th raw point (1 = all)
  double scan_voxel_m = 0.02;    ///< [m] voxel of the scan downsampling used in the update
  int max_update_points = 10000; ///< cap on downsampled points per update, evenly strided (0 = no cap; bounds the time per scan)

  // --- map (voxel hash map, one point per map voxel)
  double map_voxel_m = 0.02;     ///< [m] map resolution (one point kept per voxel)
  double map_cell_m = 0.08;      ///< [m] hash cell used for the kNN search (>= map_voxel_m)
  int map_voxel_average = 20;    ///< a map voxel holds the running mean of its first n points
  double local_map_radius_m = 30.0;  ///< [m] map cells farther from the LiDAR are dropped (local-map window; 0 = keep all)
  double local_map_update_m = 1.0;   ///< [m] the window is re-centred when the LiDAR moved this far

  // --- point-to-plane measurement
  int knn = 5;                          ///< neighbours of the plane fit (FAST-LIO: 5)
  double plane_threshold_m = 0.03;      ///< [m] every neighbour within this of the fitted plane
  double plane_max_neighbor_m = 0.15;   ///< [m] neighbours farther from the point are not used
  double plane_min_spread_m = 0.005;    ///< [m] neighbours must span 2D (std along 2nd axis): rejects single-ring lines
  double residual_gate_factor = 1.0 / 9.0;  ///< [sqrt(m)] keep |r| <= factor*sqrt(range) (FAST-LIO's 1-0.9|r|/sqrt(range) > 0.9)
  double max_residual_m = 0.1;          ///< [m] absolute residual gate
  double point_sigma_m = 0.01;          ///< [m] 1-sigma point-to-plane noise (plane fit + range)
  int max_iterations = 4;               ///< iterated-update iterations (FAST-LIO: 4)
  double converge_rot_deg = 0.01;       ///< [deg] update step below which the iteration stops
  double converge_trans_m = 1e-4;       ///< [m]
  double research_trans_m = 0.002;      ///< [m] neighbours are searched again when the pose moved more
  int min_points_update = 20;           ///< fewer valid residuals: the scan is propagated only

  // --- IMU noise (continuous-time densities)
  double gyro_noise = 1e-2;       ///< [rad/s/sqrt(Hz)]
  double acc_noise = 1e-1;        ///< [m/s^2/sqrt(Hz)]
  double gyro_bias_walk = 1e-4;   ///< [rad/s^2/sqrt(Hz)]
  double acc_bias_walk = 1e-3;    ///< [m/s^3/sqrt(Hz)]

  // --- initialisation from the static start
  double init_duration_s = 0.5;   ///< [s] of IMU data averaged (rig must be at rest)
  int init_min_samples = 10;      ///< fewer samples in the window: error
  double gravity_m_s2 = 9.81;     ///< [m/s^2] gravity magnitude
  bool normalize_acc = true;      ///< scale accelerations so the static mean equals gravity_m_s2 (FAST-LIO)
  bool detect_acc_in_g = true;    ///< static |acc| near 1: accelerations are in g, scaled by 9.80665
  double init_static_gyro_rad_s = 0.05;  ///< [rad/s] larger mean |gyro - mean| flags a moving start
  double init_velocity_sigma = 0.01;     ///< [m/s] prior sigma of the start velocity
  double init_gyro_bias_sigma = 1e-3;    ///< [rad/s]
  double init_acc_bias_sigma = 0.05;     ///< [m/s^2]
  double init_gravity_sigma = 0.01;      ///< [m/s^2]

  // --- robustness
  double imu_gap_s = 0.05;        ///< [s] a larger IMU step is reported as a gap
  double max_step_s = 0.01;       ///< [s] propagation sub-step bound across gaps
  double degeneracy_min_eig = 0.005; ///< normalised J^T J eigenvalue below which an update is flagged ill-conditioned (a room: ~0.015; one plane: ~0)

  // --- extrinsic (LiDAR-IMU) estimation, off by default
  bool estimate_extrinsic = false;
  double extrinsic_rot_sigma_deg = 1.0;  ///< [deg] prior sigma
  double extrinsic_trans_sigma_m = 0.02; ///< [m] prior sigma

  // --- outputs
  bool keep_dense_points = true;  ///< collect every undistorted point in the world frame
  int dense_stride = 1;           ///< keep every n-th dense point (1 = all)

  /// Throws std::invalid_argument naming the first bad field.
  void Check() const;
};

/// Reads a YAML file whose keys are the field names above (all optional); unknown keys throw,
/// naming the file and key.
/// Settings for close-range inspection (the walkway-slab rig; the pipeline's defaults): 5 cm scan
/// and map voxels, and 8 neighbours per plane. With XT32 rings 2-11 cm apart on the ground and
/// walls 1-5 m away, the 5 nearest map points often lie on one ring (a line, rejected), so a
/// static start kept only ~12 % of the points and the height drifted by ~18 mm at motion onset;
/// 8 neighbours span two rings (docs/odometry.md, session 5). 4 000 update points then suffice
/// (full walkway ATE 0.80 mm, 1.00 with 5 000; session 6), and a 25 cm search cell suits the 8-th
/// neighbour's distance.
LioOptions closeRangeOptions();

LioOptions loadLioOptions(const std::string& path, const LioOptions& base = {});

}  // namespace crackscan::lio
