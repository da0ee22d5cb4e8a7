#pragma once
// PCD v0.7: reads ascii, binary and binary_compressed (LZF); writes ascii and binary.
#include <string>

#include "io/point_cloud.h"

namespace crackscan::io {

enum class PcdFormat { kAscii, kBinary };

/// Throws std::runtime_error naming the file and the bad header line or field.
PointCloud readPcd(const std::string& path);
/// Writes atomically; x y z plus every field with its ScalarType. red/green/blue fields are
/// written as PCL's packed "rgb" (and unpacked again on reading). See docs/formats.md.
void writePcd(const std::string& path, const PointCloud& cloud, PcdFormat format = PcdFormat::kBinary);

}  // namespace crackscan::io
