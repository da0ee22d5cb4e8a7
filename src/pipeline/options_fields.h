#pragma once
// The field lists of every option section, one place for the YAML reader, writer and key check
// (internal to options.cc). v(key, field, "comment [unit]").
#include <stdexcept>

#include "pipeline/options.h"

namespace crackscan::pipeline {

template <class V>
void visitFields(lio::LioOptions& o, V& v) {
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
  v("estimate_extrinsic", o.estimate_extrinsic, "estimate T_imu_lidar online");
  v("extrinsic_rot_sigma_deg", o.extrinsic_rot_sigma_deg, "[deg]");
  v("extrinsic_trans_sigma_m", o.extrinsic_trans_sigma_m, "[m]");
  v("keep_dense_points", o.keep_dense_points, "collect the dense map (needed by cleaning)");
  v("dense_stride", o.dense_stride, "keep every n-th dense point");
}

template <class V>
void visitFields(CleaningOptions& o, V& v) {
  v("crop", o.crop, "view (seen by a camera within view_max_depth_m) | path (near the camera path) | box | none");
  v("view_max_depth_m", o.view_max_depth_m, "[m] crop: view");
  v("crop_path_radius_m", o.crop_path_radius_m, "[m] crop: path");
  v("crop_box", o.crop_box, "[m] xmin ymin zmin xmax ymax zmax (crop: box)");
  v("pre_voxel_m", o.pre_voxel_m, "[m] voxel-centroid thinning before SOR/MLS (0 = off)");
  v("sor_k", o.sor_k, "SOR neighbours (paper K = 60; 0 = off)");
  v("sor_std_ratio", o.sor_std_ratio, "SOR N (paper N = 1)");
  v("mls", o.mls, "Moving Least Squares smoothing + projection");
  v("mls_radius_m", o.mls_radius_m, "[m] MLS radius");
  v("mls_order", o.mls_order, "MLS polynomial order");
  v("voxel_m", o.voxel_m, "[m] voxel thinning after MLS (0 = off)");
  v("normal_k", o.normal_k, "neighbours for normals when MLS is off");
}

template <class V>
void visitFields(fusion::KeyframeOptions& o, V& v) {
  v("enabled", o.enabled, "false: every image is a keyframe");
  v("min_translation_m", o.min_translation_m, "[m] new keyframe after this much motion");
  v("min_rotation_deg", o.min_rotation_deg, "[deg] or this much turning");
  v("min_overlap", o.min_overlap, "or when the frustum overlap drops below this");
  v("overlap_samples", o.overlap_samples, "[points] cloud samples for the overlap");
}

template <class V>
void visitFields(SegmentationOptions& o, V& v) {
  v("model", o.model, "model .pt (\"\" = models/crackseg-default.pt)");
  v("masks_dir", o.masks_dir, "use these crack maps (<stamp>.png) instead of the model (\"\" = model)");
  v("downscale", o.downscale, "run the network at 1/downscale resolution (0 = automatic)");
  v("auto_width_px", o.auto_width_px, "[px] automatic downscale: about this image width");
  v("tile", o.tile, "[px] tile side");
  v("overlap", o.overlap, "[px] tile overlap");
  v("tile_batch", o.tile_batch, "tiles per forward pass");
  v("threshold", o.threshold, "probability threshold (< 0: the model's)");
  v("shape_filter", o.shape_filter, "remove long straight lines (joints, saw cuts) and compact blobs (pores) from the masks");
  v("threads", o.threads, "LibTorch threads");
}

template <class V>
void visitFields(RefinementOptions& o, V& v) {
  v("method", o.method, "none | classic | sam");
  v("sam_checkpoint", o.sam_checkpoint, "SAM checkpoint (method sam; also --sam-checkpoint)");
  v("sam_model", o.sam_model, "vit_b | vit_l | vit_h | vit_t");
  v("merge", o.merge, "union | replace: how accepted crops enter the final mask");
  v("apply_qa", o.refine.apply_qa, "quality assessment with fallback to the base mask");
  v("multimask", o.refine.multimask, "ask for several candidates (SAM)");
  v("threshold", o.refine.threshold, "base probability -> base mask");
  auto& p = o.refine.prompts;
  v("cluster_dilation_px", p.cluster_dilation_px, "[px] dilation grouping crack pixels into key areas");
  v("min_cluster_pixels", p.min_cluster_pixels, "[px] smaller key areas are dropped");
  v("crop_margin_px", p.crop_margin_px, "[px] margin around a key area");
  v("min_crop_px", p.min_crop_px, "[px] smallest crop side");
  v("max_crop_px", p.max_crop_px, "[px] largest crop side (larger areas are tiled)");
  v("top_k", p.top_k, "ridge points kept by EDT before sampling (0 = all)");
  v("min_spacing_px", p.min_spacing_px, "[px] minimum distance between positive prompts");
  v("max_positive", p.max_positive, "positive prompts per crop");
  v("max_negative", p.max_negative, "negative prompts per crop");
  auto& q = o.refine.qa;
  v("qa_tau_w", q.tau_w, "reject when max EDT(refined) > tau_w max EDT(base) (paper 2)");
  v("qa_max_new_holes", q.max_new_holes, "reject when the refined mask gains more holes");
  v("qa_max_new_components", q.max_new_components, "reject when it gains more components");
  v("qa_min_base_coverage", q.min_base_coverage, "reject when it covers less of the base mask");
  v("qa_max_area_ratio", q.max_area_ratio, "reject when it is this much larger");
  auto& c = o.classic;
  v("classic_scales_px", c.scales_px, "[px] Hessian scales of the line filter");
  v("classic_prior_weight", c.prior_weight, "crackness = w base prob + (1 - w) vesselness");
  v("classic_grow_threshold", c.grow_threshold, "growth joins pixels with crackness >= this");
  v("classic_grow_band_px", c.grow_band_px, "[px] growth stays this close to the base mask");
  v("classic_min_contrast", c.min_contrast, "growth needs this much local darkening");
  v("classic_max_gap_px", c.max_gap_px, "[px] longest bridge between fragments");
  v("classic_bridge_min_crackness", c.bridge_min_crackness, "mean crackness along a bridge");
  v("ridge_tracking", o.ridge_tracking, "follow the dark ridge beyond the masks' ends (thin crack tails)");
  auto& t = o.ridge;
  v("ridge_step_px", t.step_px, "[px] tracking step");
  v("ridge_max_turn_deg", t.max_turn_deg, "[deg] largest turn per step");
  v("ridge_side_px", t.side_px, "[px] background samples this far on each side");
  v("ridge_min_contrast", t.min_contrast, "(background - centre) / background over the last steps");
  v("ridge_max_misses", t.max_misses, "weak steps bridged before a track stops");
  v("ridge_max_length_px", t.max_length_px, "[px] longest extension from one end");
}

template <class V>
void visitFields(fusion::FusionOptions& o, V& v) {
  v("min_depth_m", o.min_depth_m, "[m] frustum near limit");
  v("max_depth_m", o.max_depth_m, "[m] frustum far limit");
  v("image_border_px", o.image_border_px, "[px] margin inside the image");
  v("visibility", o.visibility, "zbuffer | hpr");
  v("hpr_gamma", o.hpr_gamma, "HPR radius R = max|p| 10^gamma");
  v("zbuffer_scale", o.zbuffer_scale, "buffer / image resolution (0 = automatic)");
  v("zbuffer_cells_per_spacing", o.zbuffer_cells_per_spacing, "automatic scale: cells per point spacing");
  v("zbuffer_splat_px", o.zbuffer_splat_px, "[buffer px] splat radius");
  v("zbuffer_tolerance_m", o.zbuffer_tolerance_m, "[m] depth tolerance");
  v("zbuffer_tolerance_rel", o.zbuffer_tolerance_rel, "relative depth tolerance");
  v("max_incidence_deg", o.max_incidence_deg, "[deg] ignore more oblique views (90 = off)");
  v("back_face_culling", o.back_face_culling, "ignore views from behind the surface (normals oriented to the LiDAR)");
  v("back_face_tolerance", o.back_face_tolerance, "cosine: n.ray above this is back-facing");
  v("normals_outward", o.normals_outward, "the cleaned cloud's normals already point out of the surface");
  v("lambda1", o.lambda1, "weight of S1 = cos(angle to the optical axis)");
  v("lambda2", o.lambda2, "weight of S2 = exp(-(d - d0)^2 / 2 sigma^2)");
  v("ideal_distance_m", o.ideal_distance_m, "[m] d0");
  v("distance_sigma_m", o.distance_sigma_m, "[m] sigma");
  v("top_views", o.top_views, "views kept per point");
  v("incidence_weight_power", o.incidence_weight_power, "weight x cos(incidence)^p, 0 = paper");
  v("label_threshold", o.label_threshold, "crack_label = crack_prob >= this");
  v("normal_neighbours", o.normal_neighbours, "k for PCA normals");
}

template <class V>
void visitFields(measure::StationOptions& o, V& v) {
  v("spacing_mm", o.spacing_mm, "[mm] station spacing along the 3D crack (paper ~10 mm)");
  v("sample_step_px", o.sample_step_px, "[px] per-view samples along each skeleton branch");
  v("min_branch_px", o.min_branch_px, "[px] shorter skeleton branches are ignored");
  v("direction_sigma_px", o.direction_sigma_px, "[px] Gaussian smoothing before the Sobel gradients");
  v("direction_window_px", o.direction_window_px, "[px] structure-tensor window (odd)");
  v("max_half_width_px", o.max_half_width_px, "[px] edge search limit on each side");
  v("method", o.method, "profile (sub-pixel grey-level profile) | mask (mask edges)");
  v("profile_crack_reflectance", o.profile.crack_reflectance, "rho: crack interior / background brightness");
  v("profile_dip_threshold", o.profile.dip_threshold, "dip = samples deeper than this fraction of the deepest");
  v("profile_dip_extension", o.profile.dip_extension, "[samples] added on each side of the dip");
  v("profile_background_fraction", o.profile.background_fraction, "outer share of samples for the background");
  v("profile_centre_search", o.profile.centre_search, "[samples] deepest point searched this far from the centre");
  v("profile_lines", o.profile_lines, "parallel profiles averaged along the crack (odd)");
  v("profile_margin_px", o.profile_margin_px, "[px] background samples beyond the mask edge");
  v("linearize_srgb", o.linearize_srgb, "sRGB grey to linear before the profile");
  v("plane_radius_mm", o.plane_radius_mm, "[mm] cloud points for the local plane");
  v("min_plane_points", o.min_plane_points, "fewer: no plane (no-cloud)");
  v("max_plane_rms_mm", o.max_plane_rms_mm, "[mm] worse plane fits are flagged");
  v("max_depth_offset_mm", o.max_depth_offset_mm, "[mm] crack centre on the plane vs its depth-buffer point (bad-depth)");
  v("zbuffer_scale", o.zbuffer_scale, "depth buffer / image resolution");
  v("zbuffer_splat", o.zbuffer_splat, "[cells] each cloud point also fills its neighbours within this radius (no holes)");
  v("visibility_tolerance_mm", o.visibility_tolerance_mm, "[mm] station visibility against the depth buffer");
  v("max_footprint_mm_per_px", o.max_footprint_mm_per_px, "[mm/px] coarser views are not used");
  v("max_view_angle_deg", o.max_view_angle_deg, "[deg] more oblique views are not used");
  v("match_radius_mm", o.match_radius_mm, "[mm] a view's sample this close to a station measures it");
  v("max_views", o.max_views, "best views kept per station");
}

template <class V>
void visitFields(measure::InventoryOptions& o, V& v) {
  v("link_distance_mm", o.link_distance_mm, "[mm] pieces with samples this close are one crack");
  v("gap_distance_mm", o.gap_distance_mm, "[mm] piece ends this close link too");
  v("voxel_mm", o.voxel_mm, "[mm] centre-line voxel");
  v("graph_radius_mm", o.graph_radius_mm, "[mm] centre-line neighbour radius");
  v("smooth_mm", o.smooth_mm, "[mm] centre-line smoothing half window");
  v("min_length_mm", o.min_length_mm, "[mm] shorter cracks are dropped");
  v("min_views", o.min_views, "cracks seen in fewer views are dropped");
  v("locate_max_footprint_mm_per_px", o.locate_max_footprint_mm_per_px, "[mm/px] views used to locate the centre line");
  v("locate_max_angle_deg", o.locate_max_angle_deg, "[deg] views used to locate the centre line");
}

/// The "measurement" section: StationOptions plus the cloud crop.
struct MeasurementSection {
  MeasurementOptions& o;
};
template <class V>
void visitFields(MeasurementSection s, V& v) {
  visitFields(s.o.stations, v);
  v("cloud_crop_m", s.o.cloud_crop_m, "[m] plane points only this close to crack points (0 = all)");
}

template <class V>
void visitFields(ReportOptions& o, V& v) {
  v("overview_px", o.overview_px, "[px] long side of the overview renderings");
  v("crops_per_crack", o.crops_per_crack, "image crops shown per crack");
  v("crop_px", o.crop_px, "[px] side of a crop");
  v("gt_match_radius_mm", o.gt_match_radius_mm, "[mm] --gt: station match radius");
  v("gt_align", o.gt_align, "--gt: run frame to ground truth by se3 (trajectory fit) or first (first pose)");
  v("gt_width_threshold_mm", o.gt_width_threshold_mm, "[mm] --gt: table 6 lists references at least this wide");
}

}  // namespace crackscan::pipeline
