#pragma once
// Neighbour search on a voxel grid (no kd-tree dependency) and PCA normals.
#include <Eigen/Core>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace crackscan::fusion {

/// Points bucketed into cubic cells; k nearest neighbours are searched in the 3x3x3 cells around
/// a query (approximate beyond one cell size, which is chosen so that this holds k points).
class VoxelNeighbours {
 public:
  /// cell_m <= 0: chosen from the cloud so that a point's 3x3x3 block holds about 3 k points.
  VoxelNeighbours(const std::vector<Eigen::Vector3f>& points, int k, double cell_m = 0.0);
  double cellSize() const { return cell_; }
  /// Indices of up to k nearest points to point i (excluding i), nearest first.
  void knn(std::size_t i, int k, std::vector<std::uint32_t>* out) const;

 private:
  std::int64_t key(const Eigen::Vector3f& p) const;
  std::int64_t key(std::int64_t x, std::int64_t y, std::int64_t z) const;
  void build(double cell_m);

  const std::vector<Eigen::Vector3f>& points_;
  double cell_ = 0;
  std::vector<std::uint32_t> order_;  // point indices sorted by cell key
  std::unordered_map<std::int64_t, std::pair<std::uint32_t, std::uint32_t>> cells_;  // [begin, end) in order_
};

struct NormalsResult {
  std::vector<Eigen::Vector3f> normals;  ///< unit; zero where fewer than 3 neighbours
  std::size_t failed = 0;                ///< points left with a zero normal
  double median_spacing_m = 0;           ///< median distance to the nearest neighbour
  double cell_m = 0;                     ///< grid cell used
};

/// PCA normal (eigenvector of the smallest covariance eigenvalue) over the k nearest neighbours.
/// Sign is arbitrary; fusion orients it towards the best view.
NormalsResult estimateNormals(const std::vector<Eigen::Vector3f>& points, int k);

/// Turns each normal to face the sensor origin that measured its point, which makes the normals
/// of a surface scanned from outside point out of it (needed for back-face culling). Zero normals
/// and points whose origin is not finite are left alone. Returns the number of normals flipped.
/// Throws std::invalid_argument when the three vectors differ in length.
std::size_t orientNormalsTowards(const std::vector<Eigen::Vector3f>& points,
                                 const std::vector<Eigen::Vector3f>& origins,
                                 std::vector<Eigen::Vector3f>* normals);

/// Median nearest-neighbour distance [m] over up to `samples` points (0 for < 2 points).
double medianPointSpacing(const std::vector<Eigen::Vector3f>& points, std::size_t samples = 20000);

}  // namespace crackscan::fusion
