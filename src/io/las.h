#pragma once
// ASPRS LAS 1.4 (R15): writes point data record format 7 (x y z, intensity, classification,
// 16-bit RGB) with extra bytes; reads LAS 1.0-1.4, point formats 0-3 and 6-8, uncompressed.
// Layout and codes: docs/formats.md#las.
#include <Eigen/Geometry>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/output_frame.h"
#include "io/point_cloud.h"

namespace crackscan::io {

/// Classification codes crackscan writes. ASPRS has none for cracks; 64-255 are user definable.
constexpr std::uint8_t kLasClassOther = 1;     ///< "unclassified": never seen by a keyframe
constexpr std::uint8_t kLasClassCrack = 64;    ///< crack_label 1
constexpr std::uint8_t kLasClassConcrete = 65; ///< seen by a keyframe (view_count > 0), not crack

/// One variable length record (header 54 bytes + data).
struct LasVlr {
  std::string user_id;      ///< at most 16 characters ("LASF_Spec", "LASF_Projection", "crackscan")
  std::uint16_t record_id = 0;
  std::string description;  ///< at most 32 characters
  std::string data;         ///< the payload bytes
};

struct LasWriteOptions {
  /// Applied to every position in double precision before quantisation (frame change, units):
  /// a frame with large coordinates would lose them in float32.
  Eigen::Affine3d transform = Eigen::Affine3d::Identity();
  double scale = 1e-4;                ///< [file units] coordinate resolution (0.1 mm for metres)
  /// Fields written as extra bytes (LASF_Spec record 4), with their PointCloud type.
  std::vector<std::string> extra_fields;
  /// Descriptor text per extra field (at most 32 characters); "<name> (<type>)" when absent.
  std::map<std::string, std::string> extra_descriptions;
  std::string wkt;                    ///< OGC WKT of the coordinates (LASF_Projection 2112); required
  std::vector<LasVlr> vlrs;           ///< further records (e.g. a frame statement)
  std::string generating_software = "crackscan";
  /// Throws std::invalid_argument naming the field.
  void check() const;
};

struct LasWriteResult {
  std::size_t points = 0;             ///< written
  std::size_t skipped_non_finite = 0; ///< positions LAS cannot hold
  Eigen::Vector3d min = Eigen::Vector3d::Zero(), max = Eigen::Vector3d::Zero();  ///< [file units]
};

/// Writes `cloud` atomically as LAS 1.4, point format 7: red/green/blue (uint8 fields scaled by
/// 257 to 16 bit, others clamped to 0..65535), "intensity", "classification" (uint8; 1 when
/// absent), every extra field. Offsets: the bounding box minimum, floored to a whole file unit.
/// Throws std::invalid_argument naming the field (missing extra field, extent beyond int32 at
/// this scale) and std::runtime_error naming the file on I/O failure.
LasWriteResult writeLas(const std::string& path, const PointCloud& cloud, const LasWriteOptions& options);

struct LasHeader {
  int version_major = 1, version_minor = 4;
  int point_format = 7;
  std::uint16_t header_size = 375, point_record_length = 36, global_encoding = 0;
  std::uint32_t offset_to_points = 0, vlr_count = 0;
  std::uint64_t points = 0;
  Eigen::Vector3d scale = Eigen::Vector3d::Constant(1e-4), offset = Eigen::Vector3d::Zero();
  Eigen::Vector3d min = Eigen::Vector3d::Zero(), max = Eigen::Vector3d::Zero();  ///< as stated
  std::string system_identifier, generating_software;
  int creation_day = 0, creation_year = 0;
};

struct LasCloud {
  LasHeader header;
  std::vector<LasVlr> vlrs;
  std::string wkt;                    ///< LASF_Projection 2112, "" when absent
  std::vector<std::string> extra_fields;  ///< described extra bytes fields, in record order
  std::vector<Eigen::Vector3d> xyz;   ///< [file units] exact (scale x integer + offset)
  /// xyz as float32 plus the fields: intensity (uint16), classification (uint8), red green blue
  /// (uint8: the 16-bit value / 257, rounded), nir, gps_time, and every described extra byte
  /// field (scale and offset of its descriptor applied).
  PointCloud cloud;
};

/// Reads and validates a LAS file; throws std::runtime_error naming the file and the field
/// (signature, version, header size, point format, record length, VLRs, point count vs file size).
LasCloud readLas(const std::string& path);

/// crackscan's classes of a fused cloud (fields crack_label, view_count): kLasClassCrack,
/// kLasClassConcrete, kLasClassOther. Throws std::out_of_range naming a missing field.
std::vector<double> fusedCloudClasses(const PointCloud& fused);

/// A cloud and the options to write it as LAS in the export frame of `frames` (fusion stage,
/// `crackscan convert`): the frame's transform and units, scale 0.1 mm, its WKT LOCAL_CS, the frame
/// statement (core/output_frame.h) as VLR "crackscan" 1 (JSON text); classification from
/// crack_label and view_count when the cloud has both; normals nx ny nz rotated into the frame;
/// every field but red green blue intensity classification as extra bytes.
struct LasExport {
  PointCloud cloud;
  LasWriteOptions options;
};
LasExport lasExport(PointCloud cloud, const RunFrames& frames);

}  // namespace crackscan::io
