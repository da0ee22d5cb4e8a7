#pragma once
// Map cleaning (method.md section 3), as `crackscan clean` and the pipeline's cleaning stage run
// it: region-of-interest crop (what the cameras saw, near the camera path, or a box), optional
// voxel-centroid pre-thinning, Statistical Outlier Removal, Moving Least Squares smoothing with
// projection onto the fitted surface, optional voxel thinning, normals. PCL's kd-tree serves the
// SOR's searches (on every core) and the normals without MLS; MLS is cloud/mls.h. Fields of
// io::PointCloud are carried through.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/calibration.h"
#include "core/pose.h"
#include "io/point_cloud.h"

namespace crackscan::cloud {

struct CleanOptions {
  /// "view": keep points some camera pose along the trajectory sees within view_max_depth_m
  /// (frustum test on 2 cm voxels); "path": within crop_path_radius_m of the camera path;
  /// "box": inside crop_box; "none".
  std::string crop = "view";
  double view_max_depth_m = 1.5;    ///< [m] crop: view
  double crop_path_radius_m = 1.0;  ///< [m] crop: path
  std::vector<double> crop_box;     ///< [m] xmin ymin zmin xmax ymax zmax (world; crop: box)
  /// [m] voxel-centroid thinning before SOR/MLS (0 = off). The dense LiDAR map holds millions of
  /// points per m^2 whose 5 mm range noise MLS smooths anyway; thinning bounds SOR/MLS time.
  /// The pipeline thins in its odometry stage as the scans come (memory grows with the voxels,
  /// not the points), so its view crop runs after the thinning.
  double pre_voxel_m = 0.003;
  int sor_k = 60;                ///< SOR neighbours (paper K = 60; 0 = off)
  double sor_std_ratio = 1.0;    ///< SOR N: outlier if mean kNN distance > mu + N sigma (paper N = 1)
  bool mls = true;               ///< Moving Least Squares smoothing + projection
  double mls_radius_m = 0.02;    ///< [m] MLS search radius (reference code 0.03; 0.02 is 2x faster, see docs)
  int mls_order = 2;             ///< MLS polynomial order (reference code 2)
  double voxel_m = 0.0;          ///< [m] voxel thinning after MLS (0 = off)
  int normal_k = 20;             ///< neighbours for normals when MLS is off
  int threads = 0;               ///< threads of the crop, SOR and MLS (TBB; 0 = all cores); not a config key
  bool needsTrajectory() const { return crop == "view" || crop == "path"; }
  void check() const;            ///< throws std::invalid_argument naming the field
};

/// The config keys of CleanOptions (section "cleaning" of the pipeline YAML).
template <class V>
void visitFields(CleanOptions& o, V& v) {
  v("crop", o.crop, "view (seen by a camera within view_max_depth_m) | path (near the camera path) | box | none");
  v("view_max_depth_m", o.view_max_depth_m, "[m] crop: view");
  v("crop_path_radius_m", o.crop_path_radius_m, "[m] crop: path");
  v("crop_box", o.crop_box, "[m] xmin ymin zmin xmax ymax zmax (crop: box)");
  v("pre_voxel_m", o.pre_voxel_m,
    "[m] voxel-centroid thinning before SOR/MLS (0 = off); crackscan run applies it in the odometry stage, as the "
    "map is built");
  v("sor_k", o.sor_k, "SOR neighbours (paper K = 60; 0 = off)");
  v("sor_std_ratio", o.sor_std_ratio, "SOR N (paper N = 1)");
  v("mls", o.mls, "Moving Least Squares smoothing + projection");
  v("mls_radius_m", o.mls_radius_m, "[m] MLS radius");
  v("mls_order", o.mls_order, "MLS polynomial order");
  v("voxel_m", o.voxel_m, "[m] voxel thinning after MLS (0 = off)");
  v("normal_k", o.normal_k, "neighbours for normals when MLS is off");
}

/// Where the camera went, for the view and path crops.
struct CameraTrack {
  Trajectory T_world_imu;
  Calibration calibration;  ///< camera model and T_imu_camera
};

struct CleanResult {
  io::PointCloud cloud;  ///< with nx ny nz (+ every input field)
  std::size_t input_points = 0;
  std::size_t after_view_crop = 0;  ///< = input_points unless crop view
  std::size_t after_pre_voxel = 0;
  std::size_t after_crop = 0;       ///< after the path / box crop (= after_pre_voxel otherwise)
  std::size_t after_sor = 0, after_mls = 0, after_voxel = 0;
  double crop_voxel_s = 0;  ///< [s] view crop + pre-voxel thinning
  double seconds = 0;       ///< [s] the rest (path/box crop, SOR, MLS, voxel, normals)
};

/// Throws std::invalid_argument for bad options, and when crop view / path has no `track`.
CleanResult cleanCloud(const io::PointCloud& input, const CleanOptions& options, const CameraTrack* track = nullptr);

/// Keeps rows `indices` of every field (helper shared with other stages).
io::PointCloud selectPoints(const io::PointCloud& cloud, const std::vector<int>& indices);

/// Statistical outlier removal (Rusu et al. 2008), as PCL's StatisticalOutlierRemoval but with the
/// neighbour searches on every core: indices of the points whose mean distance to their `k`
/// nearest neighbours is at most the mean of those distances + `std_ratio` standard deviations.
/// Clouds of at most `k` points are kept whole. Own code because PCL's filter searches on one core.
std::vector<int> statisticalInliers(const io::PointCloud& cloud, int k, double std_ratio);

}  // namespace crackscan::cloud
