#pragma once
// Internal: the PointCloud2/PCD point layouts (Hesai XT32, Velodyne, Ouster) and the decoding of
// any layout into a LidarScan. See docs/formats.md. Not part of the io API.
#include <cstdint>
#include <string>
#include <vector>

#include "core/sensor_data.h"
#include "io/point_cloud.h"
#include "io/recording.h"

namespace crackscan::io::detail {

struct FieldSpec {
  std::string name;
  ScalarType type = ScalarType::kFloat32;
  std::uint32_t offset = 0;  ///< [bytes] within a point
};

struct PointLayout {
  std::vector<FieldSpec> fields;
  std::uint32_t point_step = 0;  ///< [bytes]
};

PointLayout layoutFor(WriteOptions::LidarLayout layout);
std::string toString(WriteOptions::LidarLayout layout);

/// Packs a scan's points into rows of `layout` (host byte order = little endian). Throws
/// std::invalid_argument naming the stamp when a value cannot be stored (negative Ouster time).
std::vector<std::uint8_t> packScan(const LidarScan& scan, WriteOptions::LidarLayout layout);

/// Same content as a PointCloud with typed fields (the folder layout's PCD files).
PointCloud scanToCloud(const LidarScan& scan, WriteOptions::LidarLayout layout);

/// How per-point time is stored.
enum class PointTimeKind { kNone, kAbsoluteSeconds, kRelativeSeconds, kRelativeNs };

struct DecodeStats {
  std::size_t dropped_nan = 0;
  std::size_t offsets_beyond_1s = 0;  ///< |time offset| > 1 s: likely a wrong time convention
  PointTimeKind time_kind = PointTimeKind::kNone;
  std::string time_field;
};

/// Picks the time field from the field names: "timestamp" (Hesai, absolute s), "time"
/// (Velodyne, relative s), "t" (Ouster, relative ns), in that order.
PointTimeKind pickTimeField(const std::vector<std::string>& names, std::string* field);

/// Decodes packed rows with the given fields into a scan. Missing x/y/z throw (naming `source`);
/// non-finite points are dropped and counted.
LidarScan decodeRows(const std::uint8_t* data, std::size_t n_points, std::size_t point_step,
                     const std::vector<FieldSpec>& fields, TimeNs stamp, const std::string& source,
                     DecodeStats* stats);
/// Same for a PointCloud read from PCD/PLY.
LidarScan decodeCloud(const PointCloud& cloud, TimeNs stamp, const std::string& source,
                      DecodeStats* stats);

}  // namespace crackscan::io::detail
