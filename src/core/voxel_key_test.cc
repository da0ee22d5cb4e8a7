#include "core/voxel_key.h"

#include <gtest/gtest.h>

#include <set>

#include "core/pose.h"

namespace crackscan {
namespace {

TEST(VoxelKey, DistinctAcrossTheRangeAndSigns) {
  std::set<std::uint64_t> keys;
  const std::int64_t lim = (std::int64_t{1} << 20) - 1;
  for (std::int64_t x : {-lim - 1, -2L, -1L, 0L, 1L, lim})
    for (std::int64_t y : {-lim - 1, -1L, 0L, lim})
      for (std::int64_t z : {-lim - 1, -1L, 0L, 1L, lim}) keys.insert(packVoxelKey(x, y, z));
  EXPECT_EQ(keys.size(), 6u * 4u * 5u);
  EXPECT_LT(packVoxelKey(lim, lim, lim), std::uint64_t{1} << 63);  // fits a signed 64-bit key too
}

TEST(VoxelKey, LayoutIsOffsetBinaryXHigh) {
  EXPECT_EQ(packVoxelKey(0, 0, 0), (std::uint64_t{1} << 62) | (std::uint64_t{1} << 41) | (std::uint64_t{1} << 20));
  EXPECT_EQ(packVoxelKey(1, 0, 0) - packVoxelKey(0, 0, 0), std::uint64_t{1} << 42);
  EXPECT_EQ(packVoxelKey(0, 0, -1) + 1, packVoxelKey(0, 0, 0));
}

TEST(VoxelKey, PointsFloorIntoTheirVoxel) {
  EXPECT_EQ(voxelKeyOf(Vec3(0.049, -0.001, 0.0), 0.05), packVoxelKey(0, -1, 0));
  EXPECT_EQ(voxelKeyOf(Vec3(-0.051, 0.1, 0.26), 0.05), packVoxelKey(-2, 2, 5));
  EXPECT_EQ(voxelKeyOf(Vec3(0.01, 0.01, 0.01), 0.05, 1, -1, 0), packVoxelKey(1, -1, 0));
}

}  // namespace
}  // namespace crackscan
