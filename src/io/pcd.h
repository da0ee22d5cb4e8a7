#pragma once
// PCD v0.7: reads ascii, binary and binary_compressed (LZF); writes ascii and binary.
#include <functional>
#include <string>

#include "io/point_cloud.h"

namespace crackscan::io {

enum class PcdFormat { kAscii, kBinary };

/// Throws std::runtime_error naming the file and the bad header line or field.
PointCloud readPcd(const std::string& path);
/// Writes atomically; x y z plus every field with its ScalarType. red/green/blue fields are
/// written as PCL's packed "rgb" (and unpacked again on reading). See docs/formats.md.
void writePcd(const std::string& path, const PointCloud& cloud, PcdFormat format = PcdFormat::kBinary);

/// Writes a binary PCD of `count` points that come in chunks, so that a large cloud never has to
/// be held whole: `fill(first, n, chunk)` sets `chunk` to points first .. first + n - 1 with the
/// fields of `layout` (names and types; its points are not used). No packed rgb. Atomic, as writePcd.
void writePcdChunked(const std::string& path, const PointCloud& layout, std::size_t count,
                     const std::function<void(std::size_t first, std::size_t n, PointCloud& chunk)>& fill,
                     std::size_t chunk_points = std::size_t{1} << 20);

}  // namespace crackscan::io
