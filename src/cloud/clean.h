#pragma once
// Map cleaning (method.md section 3): region-of-interest crop, Statistical Outlier Removal,
// Moving Least Squares smoothing with projection onto the fitted surface, optional voxel
// thinning, normals. PCL does the numerics; fields of io::PointCloud are carried through.
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/pose.h"
#include "io/point_cloud.h"

namespace crackscan::cloud {

struct CropBox {
  Eigen::Vector3d min = Eigen::Vector3d::Constant(-1e9);  ///< [m] world
  Eigen::Vector3d max = Eigen::Vector3d::Constant(1e9);   ///< [m] world
};

struct CleanOptions {
  std::optional<CropBox> crop_box;       ///< keep points inside this box
  std::vector<Vec3> crop_path;           ///< keep points within crop_path_radius of these positions
  double crop_path_radius = 1.5;         ///< [m]
  int sor_k = 60;                        ///< SOR neighbours (paper K = 60)
  double sor_std_ratio = 1.0;            ///< SOR N: outlier if mean kNN distance > mu + N sigma (paper N = 1)
  bool mls = true;                       ///< Moving Least Squares smoothing + projection
  double mls_radius = 0.03;              ///< [m] (reference code: 0.03)
  int mls_order = 2;                     ///< polynomial order (reference code: 2)
  double voxel_size = 0.0;               ///< [m] voxel thinning after smoothing, 0 = off
  int normal_k = 20;                     ///< neighbours for normals (when MLS is off)
  int threads = 0;                       ///< MLS threads (OpenMP; 0 = all cores)
  void check() const;                    ///< throws std::invalid_argument naming the field
};

struct CleanResult {
  io::PointCloud cloud;  ///< with nx ny nz (+ every input field)
  std::size_t input_points = 0, after_crop = 0, after_sor = 0, after_mls = 0, after_voxel = 0;
  double seconds = 0;
};

CleanResult cleanCloud(const io::PointCloud& input, const CleanOptions& options);

/// Keeps rows `indices` of every field (helper shared with other stages).
io::PointCloud selectPoints(const io::PointCloud& cloud, const std::vector<int>& indices);

}  // namespace crackscan::cloud
