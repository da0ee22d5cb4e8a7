#pragma once
// Voxel-centroid thinning of a cloud (every field carried), in one go or point by point.
#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

#include "io/point_cloud.h"

namespace crackscan::cloud {

/// One point per occupied voxel of `leaf_m` [m], at the mean position, every field averaged except
/// "time", which keeps the voxel's first observation (a mean of a loop's start and end would be a
/// moment when the sensor was elsewhere). Points are kept in order of first occurrence; non-finite
/// points are dropped. Throws std::invalid_argument when leaf_m <= 0.
io::PointCloud voxelThin(const io::PointCloud& cloud, double leaf_m);

/// voxelThin built up point by point, so that a long recording's dense map never has to be held
/// (the pipeline's odometry stage feeds it scan by scan): cloud() equals voxelThin of a cloud of
/// every point added, in the order added. Memory grows with the voxels, not the points.
class VoxelAccumulator {
 public:
  /// `fields` and `types`: the values that come with each point (their names and file types).
  /// Throws std::invalid_argument when leaf_m <= 0 or the lists differ in length.
  VoxelAccumulator(double leaf_m, std::vector<std::string> fields, std::vector<io::ScalarType> types);
  /// `values`: one per field, in the constructor's order. Non-finite positions are dropped.
  void add(const Eigen::Vector3f& p, const double* values);
  std::size_t pointsAdded() const { return added_; }
  std::size_t voxels() const { return n_.size(); }
  io::PointCloud cloud() const;
  /// Voxels first .. first + n - 1 of cloud() into `out` (for io::writePcdChunked).
  void cloudRange(std::size_t first, std::size_t n, io::PointCloud& out) const;
  /// An empty cloud with the fields and types of cloud().
  io::PointCloud layout() const;
  /// Frees the voxel index (a third of the memory) once nothing more is added; add() then throws.
  void releaseIndex();

 private:
  double inv_;
  std::vector<std::string> names_;
  std::vector<io::ScalarType> types_;
  int time_field_ = -1;
  /// Open addressing with linear probing, voxel key -> voxel + 1 (0: empty): a node-based
  /// std::unordered_map took 1.2 us per point, most of the odometry stage's time on dense maps.
  std::uint32_t& slot(std::uint64_t key);
  void grow();
  std::vector<std::uint64_t> keys_;
  std::vector<std::uint32_t> slots_;
  int shift_ = 64;
  bool released_ = false;
  std::vector<Eigen::Vector3d> sum_;
  std::vector<std::uint32_t> n_;
  std::vector<double> values_;  ///< voxel-major: sums (the first value for "time")
  std::size_t added_ = 0;
};

}  // namespace crackscan::cloud
