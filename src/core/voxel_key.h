#pragma once
// One 64-bit hash key per integer voxel (x, y, z): 21 bits per axis in offset binary, so voxels
// with x, y, z in [-2^20, 2^20) (about +-10 km at 1 cm) get distinct keys; outside, keys wrap.
#include <cmath>
#include <cstdint>

namespace crackscan {

constexpr int kVoxelKeyBits = 21;

constexpr std::uint64_t packVoxelKey(std::int64_t x, std::int64_t y, std::int64_t z) {
  constexpr std::uint64_t mask = (std::uint64_t{1} << kVoxelKeyBits) - 1;
  constexpr std::int64_t offset = std::int64_t{1} << (kVoxelKeyBits - 1);
  return ((static_cast<std::uint64_t>(x + offset) & mask) << (2 * kVoxelKeyBits)) |
         ((static_cast<std::uint64_t>(y + offset) & mask) << kVoxelKeyBits) |
         (static_cast<std::uint64_t>(z + offset) & mask);
}

/// Integer voxel coordinate of v for voxels of edge `size`: floor(v / size).
inline std::int64_t voxelIndex(double v, double size) { return static_cast<std::int64_t>(std::floor(v / size)); }

/// Key of the voxel of edge `size` [m] holding p (any 3-vector with x(), y(), z()), shifted by
/// (dx, dy, dz) voxels (neighbour look-ups).
template <class V>
std::uint64_t voxelKeyOf(const V& p, double size, int dx = 0, int dy = 0, int dz = 0) {
  return packVoxelKey(voxelIndex(p.x(), size) + dx, voxelIndex(p.y(), size) + dy, voxelIndex(p.z(), size) + dz);
}

}  // namespace crackscan
