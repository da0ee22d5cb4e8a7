#pragma once
// Incremental map for the point-to-plane update: a voxel hash map with exact kNN.
//
// Why our own: FAST-LIO2's ikd-Tree is GPL, and PCL's kd-tree must be rebuilt after every
// insertion. Here insertion and kNN never rebuild anything: points live in hash cells of size
// `cell` (the kNN searches shells of cells around the query), and each map voxel of size `voxel`
// keeps one point: the running mean of the first `max_average` points that fell into it.
// (FAST-LIO2 keeps the point nearest the voxel centre; with 5 mm range noise and 2 cm voxels that
// selection snaps walls onto voxel-centre planes, which biased the registration in our tests.)
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/pose.h"

namespace crackscan::lio {

struct Neighbor {
  Vec3 p;
  double dist2 = 0;  ///< [m^2] squared distance to the query
};

class VoxelMap {
 public:
  /// voxel: [m] map resolution; cell: [m] hash cell of the search (>= voxel; rounded to a whole
  /// number of voxels).
  /// Throws std::invalid_argument for non-positive sizes or cell < voxel.
  VoxelMap(double voxel, double cell, int max_average = 20);

  /// Inserts points (world frame); a voxel already holding a point averages it in (up to max_average).
  /// Returns how many voxels were newly filled.
  std::size_t insert(const std::vector<Vec3>& points);
  /// Averages points into the voxels that already hold one and drops the others (no new voxels).
  /// Returns how many were averaged in.
  std::size_t refine(const std::vector<Vec3>& points);
  /// Exact k nearest map points within max_radius [m], sorted by distance (fewer when the map
  /// holds fewer within the radius). `out` is cleared first.
  void knn(const Vec3& query, int k, double max_radius, std::vector<Neighbor>& out) const;

  std::size_t size() const { return num_points_; }
  bool empty() const { return num_points_ == 0; }
  std::size_t numCells() const { return cells_.size(); }
  double voxelSize() const { return voxel_; }
  double cellSize() const { return cell_; }
  /// Every map point (order unspecified).
  std::vector<Vec3> points() const;
  /// The map points within `radius` [m] of `center` (order unspecified); `out` is cleared first.
  /// Visits only the cells of the enclosing cube, not the whole map.
  void pointsWithin(const Vec3& center, double radius, std::vector<Vec3>& out) const;
  /// Drops cells whose centre is farther than `radius` [m] from `center` (local-map window).
  std::size_t removeFarther(const Vec3& center, double radius);

 private:
  struct Cell {
    std::vector<Eigen::Vector3f> pts;
    std::vector<std::uint64_t> voxel_keys;  // map voxel of each point
    std::vector<std::uint16_t> counts;      // points averaged into each
  };
  // Cells live in a vector; a power-of-two open-addressing table (linear probing) maps cell keys
  // to them, and each slot also holds the cell's point pointer and count so a kNN lookup touches
  // one cache line before the points. std::unordered_map's prime-modulo buckets and node chasing
  // were most of the kNN time (about 1 us per query).
  static constexpr std::uint32_t kEmptySlot = 0xFFFFFFFFu;
  struct Slot {
    std::uint64_t key = 0;
    const Eigen::Vector3f* pts = nullptr;
    std::uint32_t n = 0;
    std::uint32_t index = kEmptySlot;  // into cells_
  };
  const Slot* findSlot(std::uint64_t key) const;
  std::size_t slotFor(std::uint64_t key);  // creates the cell if absent
  void rehash(std::size_t capacity);
  std::size_t hashOf(std::uint64_t key) const;
  double voxel_, cell_, inv_voxel_, inv_cell_;
  int max_average_;
  int ratio_ = 1;  // cell = ratio_ * voxel
  std::vector<Cell> cells_;
  std::vector<std::uint64_t> cell_keys_;  // key of cells_[i]
  std::vector<Slot> table_;
  std::size_t num_points_ = 0;
};

/// Voxel-grid downsampling: the centroid of the points in each voxel of size `voxel` [m]
/// (as PCL's VoxelGrid), in first-seen voxel order; voxel <= 0 returns the finite points.
std::vector<Vec3> voxelDownsample(const std::vector<Vec3>& points, double voxel);

}  // namespace crackscan::lio
