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
  /// RMS distance of the neighbours to their plane over their spread (std along the 2nd axis) above
  /// which the neighbourhood is curved, not planar (0 = off). A cylinder of radius r sampled over a
  /// half-width a gives about 0.26 a / r (a = 7 cm on a 0.3 m pier: 0.06); see plane.h.
  double plane_max_curvature = 0.0;
  /// The plane's offset passes through the mean of this many nearest neighbours instead of all
  /// knn (0 = all, FAST-LIO): removes most of the curvature bias of the residual on close curved
  /// members (plane.h). Must be < knn.
  int plane_anchor_neighbors = 3;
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
  /// [s] shortest still interval accepted for the initialisation; the filter initialises at its
  /// first scan once the IMU covers this much (a shorter still start is a moving start).
  double init_duration_s = 0.5;
  /// [s] the still interval is searched in the first init_max_duration_s of the IMU data at hand
  /// when the filter initialises (sliding windows of init_window_s); all of it is averaged.
  double init_max_duration_s = 5.0;
  double init_window_s = 0.2;            ///< [s] sliding window of the still detection
  double init_still_gyro_std_rad_s = 0.005; ///< [rad/s] window gyro std (per axis, RMS) below which the rig is still (about 2x the white noise per sample: paper rig 0.0024)
  double init_still_acc_std_m_s2 = 0.05; ///< [m/s^2] window acc std (per axis, RMS) below which the rig is still (paper rig noise 0.028)
  /// Without a still interval of init_duration_s at the start (moving start): initialise from the
  /// first init_duration_s anyway with the priors multiplied by this (and a warning).
  double init_moving_prior_scale = 10.0;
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
  /// Degeneracy-aware update: the LiDAR information is kept only in the eigen-directions of the
  /// normalised pose information with eigenvalue >= degeneracy_min_eig; the IMU prior carries the
  /// others (solution remapping, Zhang et al. 2016, in information form as Hinduja et al. 2019).
  bool degeneracy_projection = true;
  /// Zero-velocity update while the IMU is still over a whole scan (the still test of the
  /// initialisation on the scan's samples): v = 0 with this 1-sigma [m/s] (0 = off).
  double zupt_sigma_m_s = 0.002;
  /// [s] LiDAR clock minus IMU clock, subtracted from every LiDAR time (a known offset).
  double lidar_time_offset_s = 0.0;

  // --- quality flags (ScanQuality) and map hygiene
  double quality_max_residual_rms_m = 0.02;   ///< [m] larger residual RMS after the update: suspect
  double quality_min_matched_fraction = 0.1;  ///< fewer matched / update points: suspect
  double quality_lost_matched_fraction = 0.02;///< fewer: lost
  double quality_max_correction_mahal = 6.0;  ///< correction sqrt(d^T P^-1 d) vs the IMU prediction above: suspect
  double quality_lost_correction_mahal = 30.0;///< above: lost
  /// [m] posterior 1-sigma position uncertainty (largest axis) above which a scan is suspect: the
  /// IMU has carried an unobserved direction for too long (0 = off). Chosen on the lio test scenes
  /// (lio_scene_bench): the filter's sigma is pessimistic (IMU noise densities ~3x the paper
  /// rig's); the pier and column stay below 10 / 22 mm at 7-8 mm error, the tunnel passes 30 mm at
  /// ~15 mm error, the wall at ~6 mm.
  double quality_max_position_sigma_m = 0.03;
  /// Only kGood and kDegenerate scans (and kSuspect ones whose only reason is the position
  /// uncertainty) go into the map, so that a bad pose cannot lay down a
  /// ghost copy that then captures the estimate; after this many scans in a row kept out the
  /// next one is inserted anyway (the map must follow the rig; 0 = always insert).
  int map_max_skipped_scans = 10;
  /// Scans taken while the rig is still (ZUPT scans) only refine the map: their points are
  /// averaged into the voxels that exist, no voxel is added, and only from kGood updates (a
  /// degenerate one would bake the IMU drift of its weak directions into the map). A still
  /// spinning LiDAR fires the same beams again; new voxels (noise across voxel borders) only
  /// densify the map along its rings until the k nearest neighbours lie on one ring (a line,
  /// rejected): on the pier the matches fell from 14 % to 7 % of the update points over the static
  /// start, and the yard scene ended 17 mm off. Averaging, though, lowers the noise of the far
  /// rings the walkway leans on (8 s walkway 1.5 mm raw ATE instead of 5.1 mm without it).
  /// true: insert them like any scan.
  bool map_insert_stationary = false;
  /// After a still spell the scans only refine the map until the LiDAR has moved this far [m]
  /// from its still pose or turned map_onset_rotation_deg (0 = off): the first centimetres of a
  /// walk add only noise and the onset's drift as new voxels.
  double map_onset_motion_m = 0.1;
  double map_onset_rotation_deg = 2.0;

  // --- extrinsic (LiDAR-IMU) estimation, off by default
  bool estimate_extrinsic = false;
  double extrinsic_rot_sigma_deg = 1.0;  ///< [deg] prior sigma
  double extrinsic_trans_sigma_m = 0.02; ///< [m] prior sigma

  // --- camera aid along the LiDAR's degenerate directions (lio/visual_aid.h); used when the
  // recording's images are given to the odometry
  bool visual_aid = true;              ///< use the images where the LiDAR cannot see a translation
  /// A degenerate direction (scaled eigenvector of the LiDAR information) whose rotation part has
  /// at least this share is a rotation, carried by the gyro; the camera joins only for the others.
  double visual_max_rotation_share = 0.8;
  double visual_image_width_px = 1024; ///< [px] width of the reduced grey image the features come from
  /// [px of the feature image] the image minus its Gaussian blur of this sigma is tracked (0 = the
  /// grey image itself): the slow brightness of a moving headlight and of vignetting removed.
  double visual_highpass_sigma_px = 16;
  double visual_highpass_gain = 2.0;   ///< contrast gain of that high-pass image (8 bit, around 128)
  int visual_max_features = 600;       ///< corners tracked per image (Shi-Tomasi)
  int visual_window_px = 31;           ///< [px of the feature image] Lucas-Kanade window
  int visual_pyramid_levels = 3;       ///< Lucas-Kanade pyramid levels above the image
  double visual_fb_max_px = 0.5;       ///< [px of the feature image] forward-backward tracking disagreement allowed
  double visual_ransac_px = 3.0;       ///< [px of the feature image] PnP-RANSAC inlier threshold
  double visual_sigma_px = 1.0;        ///< [px of the feature image] 1-sigma reprojection noise
  double visual_huber_px = 2.0;        ///< [px of the feature image] Huber threshold of the residuals
  int visual_min_inliers = 15;         ///< fewer PnP inliers (or anchored points): no visual residuals
  double visual_max_rotation_deg = 3.0;///< [deg] PnP rotation farther from the prediction: matches rejected
  /// Where too few corners track from the predicted pose, retry from the whole image's shift (phase
  /// correlation): a moving start leaves the velocity unknown, and the prediction far off.
  bool visual_global_shift_fallback = true;
  /// Also retry a set that passed with fewer PnP inliers than this share of its tracks (corners
  /// that slid onto look-alike texture from a prediction far off); the set with more inliers wins.
  double visual_weak_inlier_share = 0.5;
  double visual_depth_radius_px = 48;  ///< [px of the feature image] LiDAR points this close to a feature fit its plane
  double visual_depth_max_rms_m = 0.01;///< [m] flatness of that plane
  double visual_max_anchor_age_s = 3.0;///< [s] an anchor older than this is replaced even by a poorly anchored image
  /// Depth from the map where the scan gives too few corners one: a surface closer than the
  /// LiDAR's minimum range (0.5 m) fills the image, but it was mapped earlier, from farther away.
  bool visual_map_depth = true;
  int visual_map_depth_below_points = 30;     ///< scan-depth corners below this: the others take the map's
  double visual_map_depth_radius_px = 256;    ///< [px of the feature image] map points this close fit the plane (5 cm voxels)
  double visual_map_front_layer_m = 0.15;     ///< [m] map points farther than this behind the nearest are hidden
  double visual_map_range_m = 2.5;            ///< [m] map points within this distance of the camera are offered
  /// Where even the map has no points in the image (the camera faces a surface inside the LiDAR's
  /// blind zone that it has never seen from farther away, as in a still start at 0.35 m), the
  /// corners take their depth from a smooth surface fitted to the mapped ring around that blind
  /// spot (lio/visual_aid.h depthFromSurface); only where the ring surrounds the view.
  bool visual_surface_depth = true;
  double visual_surface_radius_m = 1.0;       ///< [m] map points this far (across the optical axis) fit the surface

  // --- smoothing (lio/smoother.h)
  /// Rauch-Tung-Striebel backward pass over the whole run: the written trajectory and the dense
  /// map use the smoothed poses, so that a late correction is spread over the poses it belongs to
  /// instead of landing on one as a jump. Off: the causal filter's poses (as FAST-LIO2).
  bool smooth = true;

  // --- outputs
  bool keep_dense_points = true;  ///< collect every undistorted point in the world frame
  int dense_stride = 1;           ///< keep every n-th dense point (1 = all)

  /// Throws std::invalid_argument naming the first bad field.
  void check() const;
};

/// The YAML keys of LioOptions (the odometry section of a pipeline config; core/field_visitor.h).
template <class V>
void visitFields(LioOptions& o, V& v) {
  v("blind_m", o.blind_m, "[m] points closer to the LiDAR are dropped");
  v("max_range_m", o.max_range_m, "[m] points farther are dropped");
  v("point_stride", o.point_stride, "keep every n-th raw point");
  v("scan_voxel_m", o.scan_voxel_m, "[m] scan downsampling for the update");
  v("max_update_points", o.max_update_points, "cap on update points per scan (0 = none)");
  v("map_voxel_m", o.map_voxel_m, "[m] map resolution (5 cm: see docs/odometry.md)");
  v("map_cell_m", o.map_cell_m, "[m] kNN hash cell (>= map_voxel_m)");
  v("map_voxel_average", o.map_voxel_average, "a map voxel averages its first n points");
  v("local_map_radius_m", o.local_map_radius_m, "[m] map cells farther from the LiDAR are dropped (0 = keep all)");
  v("local_map_update_m", o.local_map_update_m, "[m] re-centre the local map after this much motion");
  v("knn", o.knn, "neighbours of the plane fit");
  v("plane_threshold_m", o.plane_threshold_m, "[m] plane validity: neighbours within this of the plane");
  v("plane_max_neighbor_m", o.plane_max_neighbor_m, "[m] farther neighbours are not used");
  v("plane_min_spread_m", o.plane_min_spread_m, "[m] neighbours must span 2D");
  v("plane_max_curvature", o.plane_max_curvature, "reject neighbourhoods more curved than this (0 = off)");
  v("plane_anchor_neighbors", o.plane_anchor_neighbors, "the plane passes through the centroid of this many nearest neighbours (curved surfaces)");
  v("residual_gate_factor", o.residual_gate_factor, "[sqrt(m)] |r| <= factor sqrt(range)");
  v("max_residual_m", o.max_residual_m, "[m] absolute residual gate");
  v("point_sigma_m", o.point_sigma_m, "[m] point-to-plane noise");
  v("max_iterations", o.max_iterations, "iterated-update iterations");
  v("converge_rot_deg", o.converge_rot_deg, "[deg] convergence");
  v("converge_trans_m", o.converge_trans_m, "[m] convergence");
  v("research_trans_m", o.research_trans_m, "[m] search neighbours again after moving this much");
  v("min_points_update", o.min_points_update, "fewer valid residuals: propagate only");
  v("gyro_noise", o.gyro_noise, "[rad/s/sqrt(Hz)]");
  v("acc_noise", o.acc_noise, "[m/s^2/sqrt(Hz)]");
  v("gyro_bias_walk", o.gyro_bias_walk, "[rad/s^2/sqrt(Hz)]");
  v("acc_bias_walk", o.acc_bias_walk, "[m/s^3/sqrt(Hz)]");
  v("init_duration_s", o.init_duration_s, "[s] static start averaged for the initialisation");
  v("init_min_samples", o.init_min_samples, "minimum IMU samples in that window");
  v("init_max_duration_s", o.init_max_duration_s, "[s] longest still interval used for the initialisation");
  v("init_window_s", o.init_window_s, "[s] sliding window of the still detection");
  v("init_still_gyro_std_rad_s", o.init_still_gyro_std_rad_s, "[rad/s] window gyro std below which the rig is still");
  v("init_still_acc_std_m_s2", o.init_still_acc_std_m_s2, "[m/s^2] window acc std below which the rig is still");
  v("init_moving_prior_scale", o.init_moving_prior_scale, "prior sigmas widened by this without a static start");
  v("gravity_m_s2", o.gravity_m_s2, "[m/s^2]");
  v("normalize_acc", o.normalize_acc, "scale accelerations so the static mean is gravity");
  v("detect_acc_in_g", o.detect_acc_in_g, "detect an IMU reporting in g");
  v("init_static_gyro_rad_s", o.init_static_gyro_rad_s, "[rad/s] moving-start flag");
  v("init_velocity_sigma", o.init_velocity_sigma, "[m/s]");
  v("init_gyro_bias_sigma", o.init_gyro_bias_sigma, "[rad/s]");
  v("init_acc_bias_sigma", o.init_acc_bias_sigma, "[m/s^2]");
  v("init_gravity_sigma", o.init_gravity_sigma, "[m/s^2]");
  v("imu_gap_s", o.imu_gap_s, "[s] larger IMU steps are gaps");
  v("max_step_s", o.max_step_s, "[s] propagation sub-step across gaps");
  v("degeneracy_min_eig", o.degeneracy_min_eig, "ill-conditioned update flag");
  v("degeneracy_projection", o.degeneracy_projection, "constrain only the observable directions of each update");
  v("zupt_sigma_m_s", o.zupt_sigma_m_s, "[m/s] zero-velocity update on still scans (0 = off)");
  v("lidar_time_offset_s", o.lidar_time_offset_s, "[s] known LiDAR clock offset against the IMU");
  v("quality_max_residual_rms_m", o.quality_max_residual_rms_m, "[m] larger residual RMS: suspect scan");
  v("quality_min_matched_fraction", o.quality_min_matched_fraction, "fewer matched points: suspect scan");
  v("quality_lost_matched_fraction", o.quality_lost_matched_fraction, "fewer matched points: lost scan");
  v("quality_max_correction_mahal", o.quality_max_correction_mahal, "larger update correction (Mahalanobis): suspect scan");
  v("quality_lost_correction_mahal", o.quality_lost_correction_mahal, "larger update correction (Mahalanobis): lost scan");
  v("quality_max_position_sigma_m", o.quality_max_position_sigma_m, "[m] larger posterior position sigma: suspect scan (0 = off)");
  v("map_max_skipped_scans", o.map_max_skipped_scans, "after this many scans kept out of the map, insert one anyway");
  v("map_insert_stationary", o.map_insert_stationary, "insert still scans as new map points (off: they only refine)");
  v("map_onset_motion_m", o.map_onset_motion_m, "[m] after a still spell, scans only refine the map until the LiDAR moved this far (0 = off)");
  v("map_onset_rotation_deg", o.map_onset_rotation_deg, "[deg] after a still spell, scans only refine the map until the LiDAR turned this far (or moved map_onset_motion_m)");
  v("estimate_extrinsic", o.estimate_extrinsic, "estimate T_imu_lidar online");
  v("extrinsic_rot_sigma_deg", o.extrinsic_rot_sigma_deg, "[deg]");
  v("extrinsic_trans_sigma_m", o.extrinsic_trans_sigma_m, "[m]");
  v("visual_aid", o.visual_aid, "camera aid where the LiDAR cannot see a translation (when images are given)");
  v("visual_max_rotation_share", o.visual_max_rotation_share, "degenerate directions with this rotation share are left to the gyro");
  v("visual_image_width_px", o.visual_image_width_px, "[px] width of the reduced image the features come from");
  v("visual_highpass_sigma_px", o.visual_highpass_sigma_px, "[px of the feature image] track the image minus its blur of this sigma (0 = off)");
  v("visual_highpass_gain", o.visual_highpass_gain, "contrast gain of that high-pass image");
  v("visual_max_features", o.visual_max_features, "corners tracked per image");
  v("visual_window_px", o.visual_window_px, "[px of the feature image] Lucas-Kanade window");
  v("visual_pyramid_levels", o.visual_pyramid_levels, "Lucas-Kanade pyramid levels");
  v("visual_fb_max_px", o.visual_fb_max_px, "[px of the feature image] forward-backward tracking check");
  v("visual_ransac_px", o.visual_ransac_px, "[px of the feature image] PnP-RANSAC inlier threshold");
  v("visual_sigma_px", o.visual_sigma_px, "[px of the feature image] reprojection noise");
  v("visual_huber_px", o.visual_huber_px, "[px of the feature image] Huber threshold");
  v("visual_min_inliers", o.visual_min_inliers, "fewer inliers: no visual residuals");
  v("visual_max_rotation_deg", o.visual_max_rotation_deg, "[deg] PnP rotation this far from the prediction: rejected");
  v("visual_global_shift_fallback", o.visual_global_shift_fallback, "retry tracking from the whole image's shift where the prediction fails");
  v("visual_weak_inlier_share", o.visual_weak_inlier_share, "a set with fewer PnP inliers than this share of its tracks is retried from the image shift too (0 = only failed sets)");
  v("visual_depth_radius_px", o.visual_depth_radius_px, "[px of the feature image] LiDAR points this close fit the feature's plane");
  v("visual_depth_max_rms_m", o.visual_depth_max_rms_m, "[m] flatness of that plane");
  v("visual_max_anchor_age_s", o.visual_max_anchor_age_s, "[s] older anchors are replaced by any image");
  v("visual_map_depth", o.visual_map_depth, "depth from the map where the scan gives too few corners one");
  v("visual_map_depth_below_points", o.visual_map_depth_below_points, "scan-depth corners below this: the map fills in");
  v("visual_map_depth_radius_px", o.visual_map_depth_radius_px, "[px of the feature image] map points this close fit the plane");
  v("visual_map_front_layer_m", o.visual_map_front_layer_m, "[m] map points this far behind the nearest are hidden");
  v("visual_map_range_m", o.visual_map_range_m, "[m] map points this close to the camera are offered");
  v("visual_surface_depth", o.visual_surface_depth, "depth from a surface fitted around the view where the map has no points in it");
  v("visual_surface_radius_m", o.visual_surface_radius_m, "[m] map points this far across the optical axis fit that surface");
  v("smooth", o.smooth, "smooth the trajectory with a backward pass (the map and outputs use it)");
  v("keep_dense_points", o.keep_dense_points, "collect the dense map (needed by cleaning)");
  v("dense_stride", o.dense_stride, "keep every n-th dense point");
}

/// Settings for close-range inspection (the walkway-slab rig; the pipeline's defaults): 5 cm scan
/// and map voxels, and 8 neighbours per plane. With XT32 rings 2-11 cm apart on the ground and
/// walls 1-5 m away, the 5 nearest map points often lie on one ring (a line, rejected), so a
/// static start kept only ~12 % of the points and the height drifted by ~18 mm at motion onset;
/// 8 neighbours span two rings (docs/odometry.md). 4 000 update points then suffice
/// (full walkway ATE 0.80 mm, 1.00 with 5 000), and a 25 cm search cell suits the 8-th
/// neighbour's distance.
LioOptions closeRangeOptions();

/// Reads a YAML file of the keys of visitFields(LioOptions) over `base` (all optional), either
/// bare or under an "odometry:" section (a pipeline config). Throws std::runtime_error naming the
/// file and key for unknown keys, bad values and failed checks.
LioOptions loadLioOptions(const std::string& path, const LioOptions& base = {});

}  // namespace crackscan::lio
