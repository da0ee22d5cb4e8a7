#pragma once
// PLY (ascii and binary_little_endian), vertex element with arbitrary scalar properties.
#include <string>
#include <vector>

#include "io/point_cloud.h"

namespace crackscan::io {

enum class PlyFormat { kAscii, kBinaryLittleEndian };

PointCloud readPly(const std::string& path);
/// `comments`: extra header `comment` lines (one line each, no newline), e.g. the frame statement.
void writePly(const std::string& path, const PointCloud& cloud,
              PlyFormat format = PlyFormat::kBinaryLittleEndian, const std::vector<std::string>& comments = {});

/// Reads .pcd or .ply by extension; throws for other extensions.
PointCloud readCloud(const std::string& path);
void writeCloud(const std::string& path, const PointCloud& cloud);

}  // namespace crackscan::io
