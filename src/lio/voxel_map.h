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
#include <unordered_map>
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
  /// Exact k nearest map points within max_radius [m], sorted by distance (fewer when the map
  /// holds fewer within the radius). `out` is cleared first.
  void knn(const Vec3& query, int k, double max_radius, std::vector<Neighbor>& out) const;

  std::size_t size() const { return num_points_; }
  bool empty() const { return num_points_ == 0; }
  std::size_t numCells() const { return cells_.size(); }
  double voxelSize() const { return voxel_; }
  double cellSize() const { return cell_; }
  /// 63-bit key of integer voxel coordinates (|x|, |y|, |z| < 2^20).
  static std::uint64_t packKey(int x, int y, int z);
  /// Every map point (order unspecified).
  std::vector<Vec3> points() const;
  /// Drops cells whose centre is farther than `radius` [m] from `center` (local-map window).
  std::size_t removeFarther(const Vec3& center, double radius);

 private:
  struct Cell {
    std::vector<Eigen::Vector3f> pts;
    std::vector<std::uint64_t> voxel_keys;  // map voxel of each point
    std::vector<std::uint16_t> counts;      // points averaged into each
  };
  struct KeyHash {
    std::size_t operator()(std::uint64_t k) const {
      // splitmix-style mixing: the packed coordinates are highly regular
      k ^= k >> 31;
      k *= 0x7fb5d329728ea185ULL;
      k ^= k >> 27;
      return static_cast<std::size_t>(k);
    }
  };

  double voxel_, cell_, inv_voxel_, inv_cell_;
  int max_average_;
  int ratio_ = 1;  // cell = ratio_ * voxel
  std::unordered_map<std::uint64_t, Cell, KeyHash> cells_;
  std::size_t num_points_ = 0;
};

/// Voxel-grid downsampling: the centroid of the points in each voxel of size `voxel` [m]
/// (as PCL's VoxelGrid), in first-seen voxel order; voxel <= 0 returns the finite points.
std::vector<Vec3> voxelDownsample(const std::vector<Vec3>& points, double voxel);

}  // namespace crackscan::lio
