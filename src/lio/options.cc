#include "lio/options.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <stdexcept>

#include "core/options_yaml.h"

namespace crackscan::lio {
namespace {

void require(bool ok, const char* field, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("LioOptions.") + field + ": " + what);
}

}  // namespace

void LioOptions::check() const {
  require(blind_m >= 0, "blind_m", "must be >= 0 [m]");
  require(max_range_m > blind_m, "max_range_m", "must be > blind_m [m]");
  require(point_stride >= 1, "point_stride", "must be >= 1");
  require(scan_voxel_m >= 0, "scan_voxel_m", "must be >= 0 [m] (0 = no downsampling)");
  require(max_update_points >= 0, "max_update_points", "must be >= 0");
  require(map_voxel_m > 0, "map_voxel_m", "must be > 0 [m]");
  require(map_cell_m >= map_voxel_m, "map_cell_m", "must be >= map_voxel_m [m]");
  require(map_voxel_average >= 1 && map_voxel_average <= 65535, "map_voxel_average", "must be in [1, 65535]");
  require(local_map_radius_m >= 0, "local_map_radius_m", "must be >= 0 [m] (0 = keep the whole map)");
  require(local_map_radius_m == 0 || local_map_radius_m >= max_range_m, "local_map_radius_m",
          "must be >= max_range_m [m] (or 0): the scan must stay inside the window");
  require(local_map_update_m > 0, "local_map_update_m", "must be > 0 [m]");
  require(knn >= 3 && knn <= 32, "knn", "must be in [3, 32]");
  require(plane_threshold_m > 0, "plane_threshold_m", "must be > 0 [m]");
  require(plane_max_neighbor_m > 0, "plane_max_neighbor_m", "must be > 0 [m]");
  require(plane_min_spread_m >= 0, "plane_min_spread_m", "must be >= 0 [m]");
  require(plane_max_curvature >= 0, "plane_max_curvature", "must be >= 0 (0 = off)");
  require(plane_anchor_neighbors >= 0 && plane_anchor_neighbors < knn, "plane_anchor_neighbors",
          "must be in [0, knn) (0 = all neighbours)");
  require(residual_gate_factor > 0, "residual_gate_factor", "must be > 0");
  require(max_residual_m > 0, "max_residual_m", "must be > 0 [m]");
  require(point_sigma_m > 0, "point_sigma_m", "must be > 0 [m]");
  require(max_iterations >= 1, "max_iterations", "must be >= 1");
  require(converge_rot_deg > 0, "converge_rot_deg", "must be > 0 [deg]");
  require(converge_trans_m > 0, "converge_trans_m", "must be > 0 [m]");
  require(research_trans_m >= 0, "research_trans_m", "must be >= 0 [m]");
  require(min_points_update >= 6, "min_points_update", "must be >= 6 (pose has 6 dof)");
  require(gyro_noise > 0, "gyro_noise", "must be > 0 [rad/s/sqrt(Hz)]");
  require(acc_noise > 0, "acc_noise", "must be > 0 [m/s^2/sqrt(Hz)]");
  require(gyro_bias_walk >= 0, "gyro_bias_walk", "must be >= 0");
  require(acc_bias_walk >= 0, "acc_bias_walk", "must be >= 0");
  require(init_duration_s > 0, "init_duration_s", "must be > 0 [s]");
  require(init_min_samples >= 1, "init_min_samples", "must be >= 1");
  require(init_max_duration_s >= init_duration_s, "init_max_duration_s", "must be >= init_duration_s [s]");
  require(init_window_s > 0 && init_window_s <= init_duration_s, "init_window_s", "must be in (0, init_duration_s] [s]");
  require(init_still_gyro_std_rad_s > 0, "init_still_gyro_std_rad_s", "must be > 0 [rad/s]");
  require(init_still_acc_std_m_s2 > 0, "init_still_acc_std_m_s2", "must be > 0 [m/s^2]");
  require(init_moving_prior_scale >= 1, "init_moving_prior_scale", "must be >= 1");
  require(gravity_m_s2 > 1 && gravity_m_s2 < 20, "gravity_m_s2", "must be in (1, 20) [m/s^2]");
  require(init_static_gyro_rad_s > 0, "init_static_gyro_rad_s", "must be > 0 [rad/s]");
  require(init_velocity_sigma > 0, "init_velocity_sigma", "must be > 0 [m/s]");
  require(init_gyro_bias_sigma > 0, "init_gyro_bias_sigma", "must be > 0 [rad/s]");
  require(init_acc_bias_sigma > 0, "init_acc_bias_sigma", "must be > 0 [m/s^2]");
  require(init_gravity_sigma > 0, "init_gravity_sigma", "must be > 0 [m/s^2]");
  require(imu_gap_s > 0, "imu_gap_s", "must be > 0 [s]");
  require(max_step_s > 0 && max_step_s <= imu_gap_s, "max_step_s", "must be in (0, imu_gap_s] [s]");
  require(degeneracy_min_eig >= 0, "degeneracy_min_eig", "must be >= 0");
  require(zupt_sigma_m_s >= 0, "zupt_sigma_m_s", "must be >= 0 [m/s] (0 = off)");
  require(std::abs(lidar_time_offset_s) < 1.0, "lidar_time_offset_s", "must be in (-1, 1) [s]");
  require(quality_max_residual_rms_m > 0, "quality_max_residual_rms_m", "must be > 0 [m]");
  require(quality_lost_matched_fraction >= 0 && quality_lost_matched_fraction <= quality_min_matched_fraction &&
              quality_min_matched_fraction <= 1,
          "quality_min_matched_fraction", "must satisfy 0 <= quality_lost_matched_fraction <= quality_min_matched_fraction <= 1");
  require(quality_max_position_sigma_m >= 0, "quality_max_position_sigma_m", "must be >= 0 (0 = off)");
  require(quality_max_correction_mahal > 0 && quality_lost_correction_mahal >= quality_max_correction_mahal,
          "quality_max_correction_mahal", "must be > 0 and <= quality_lost_correction_mahal");
  require(map_max_skipped_scans >= 0, "map_max_skipped_scans", "must be >= 0 (0 = always insert)");
  require(extrinsic_rot_sigma_deg > 0, "extrinsic_rot_sigma_deg", "must be > 0 [deg]");
  require(extrinsic_trans_sigma_m > 0, "extrinsic_trans_sigma_m", "must be > 0 [m]");
  require(dense_stride >= 1, "dense_stride", "must be >= 1");
  require(visual_image_width_px >= 64, "visual_image_width_px", "must be >= 64 [px]");
  require(visual_highpass_sigma_px >= 0, "visual_highpass_sigma_px", "must be >= 0 [px]");
  require(visual_highpass_gain > 0, "visual_highpass_gain", "must be > 0");
  require(visual_max_features >= 10, "visual_max_features", "must be >= 10");
  require(visual_window_px >= 5 && visual_window_px % 2 == 1, "visual_window_px", "must be odd and >= 5 [px]");
  require(visual_pyramid_levels >= 0 && visual_pyramid_levels <= 6, "visual_pyramid_levels", "must be in [0, 6]");
  require(visual_fb_max_px > 0, "visual_fb_max_px", "must be > 0 [px]");
  require(visual_ransac_px > 0, "visual_ransac_px", "must be > 0 [px]");
  require(visual_sigma_px > 0, "visual_sigma_px", "must be > 0 [px]");
  require(visual_huber_px > 0, "visual_huber_px", "must be > 0 [px]");
  require(visual_min_inliers >= 6, "visual_min_inliers", "must be >= 6");
  require(visual_max_rotation_deg > 0, "visual_max_rotation_deg", "must be > 0 [deg]");
  require(visual_depth_radius_px > 0, "visual_depth_radius_px", "must be > 0 [px]");
  require(visual_depth_max_rms_m > 0, "visual_depth_max_rms_m", "must be > 0 [m]");
  require(visual_max_rotation_share >= 0 && visual_max_rotation_share <= 1, "visual_max_rotation_share", "must be in [0, 1]");
  require(visual_max_anchor_age_s > 0, "visual_max_anchor_age_s", "must be > 0 [s]");
  require(map_onset_motion_m >= 0, "map_onset_motion_m", "must be >= 0 [m]");
  require(map_onset_rotation_deg > 0, "map_onset_rotation_deg", "must be > 0 [deg]");
  require(visual_map_depth_below_points >= 0, "visual_map_depth_below_points", "must be >= 0");
  require(visual_map_depth_radius_px > 0, "visual_map_depth_radius_px", "must be > 0 [px]");
  require(visual_map_front_layer_m > 0, "visual_map_front_layer_m", "must be > 0 [m]");
  require(visual_map_range_m > 0, "visual_map_range_m", "must be > 0 [m]");
  require(visual_surface_radius_m > 0, "visual_surface_radius_m", "must be > 0 [m]");
  require(visual_weak_inlier_share >= 0 && visual_weak_inlier_share <= 1, "visual_weak_inlier_share", "must be in [0, 1]");
}

LioOptions closeRangeOptions() {
  LioOptions o;
  o.scan_voxel_m = 0.05;
  o.map_voxel_m = 0.05;
  o.map_cell_m = 0.25;
  o.knn = 8;
  o.max_update_points = 4000;
  o.plane_max_neighbor_m = 0.3;
  o.plane_threshold_m = 0.015;
  o.plane_min_spread_m = 0.0125;
  return o;
}

LioOptions loadLioOptions(const std::string& path, const LioOptions& base) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const std::exception& e) {
    throw std::runtime_error("loadLioOptions: cannot read " + path + ": " + e.what());
  }
  LioOptions o = base;
  if (!root || root.IsNull()) return o;
  // An "odometry:" section is accepted so one pipeline YAML can hold every stage.
  const bool in_section = root.IsMap() && root["odometry"];
  const YAML::Node map = in_section ? root["odometry"] : root;
  if (in_section && map.IsNull()) return o;
  if (!map.IsMap()) throw std::runtime_error("loadLioOptions: " + path + ": expected a map of options");
  options_yaml::readFields(map, o, "loadLioOptions: " + path, in_section ? "odometry" : "");
  try {
    o.check();
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error("loadLioOptions: " + path + ": " + e.what());
  }
  return o;
}

}  // namespace crackscan::lio
