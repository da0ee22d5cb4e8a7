#pragma once
// Voxel-centroid thinning of a cloud (every field carried).
#include "io/point_cloud.h"

namespace crackscan::cloud {

/// One point per occupied voxel of `leaf_m` [m], at the mean position, every field averaged except
/// "time", which keeps the voxel's first observation (a mean of a loop's start and end would be a
/// moment when the sensor was elsewhere). Points are kept in order of first occurrence; non-finite
/// points are dropped. Throws std::invalid_argument when leaf_m <= 0.
io::PointCloud voxelThin(const io::PointCloud& cloud, double leaf_m);

}  // namespace crackscan::cloud
