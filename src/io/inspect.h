#pragma once
// Summaries of recordings and LAS clouds for `crackscan inspect` and for checks before a long run.
#include <nlohmann/json.hpp>

#include <map>
#include <string>
#include <vector>

#include "io/las.h"
#include "io/recording.h"

namespace crackscan::io {

struct StreamInfo {
  std::string name;    ///< topic (bag) or lidar/, imu.csv, images/ (folder)
  std::string type;    ///< ROS message type, or "pcd", "csv", "jpg/png"
  std::size_t messages = 0;     ///< as stored (before decoding)
  std::size_t delivered = 0;    ///< decoded and kept (0 for topics crackscan does not read)
  TimeNs first = 0, last = 0;   ///< header stamps of the delivered items
  double rate_hz = 0;           ///< (delivered - 1) / (last - first)
};

struct RecordingInfo {
  std::string path;
  bool is_bag = false;
  std::vector<StreamInfo> streams;        ///< every topic (bag) or folder part
  std::vector<std::string> point_fields;  ///< "name:type" of the first scan, in file order
  TimeNs start = 0, end = 0;              ///< over the streams crackscan reads
  ReadReport report;                      ///< skipped items and warnings of a full read
};

/// Lists topics/parts and counts, then streams the whole recording once (images decoded, as a
/// real run would) to fill the report. Throws like streamRecording.
RecordingInfo inspectRecording(const std::string& path, const ReadOptions& options = {});

/// What a LAS file holds (`crackscan inspect --cloud x.las`): header, records, classes, fields,
/// crackscan's frame statement, and what does not agree with the specification or itself.
struct LasInfo {
  std::string path;
  std::uint64_t file_bytes = 0;
  LasHeader header;
  std::vector<LasVlr> vlrs;               ///< data kept (the statement and WKT are small)
  std::string wkt;                        ///< "" when absent
  nlohmann::json frame;                   ///< VLR "crackscan" 1 (core/output_frame.h); null when absent
  std::vector<std::string> extra_fields;  ///< described extra bytes, in record order
  std::map<int, std::uint64_t> classes;   ///< classification code -> points
  bool has_bounds = false;                ///< some point
  Eigen::Vector3d min = Eigen::Vector3d::Zero(), max = Eigen::Vector3d::Zero();  ///< [file units] of the points
  std::vector<FieldRange> fields;         ///< every field but x y z, in name order
  std::vector<std::string> warnings;      ///< e.g. header bounds that differ from the points
};

/// Reads the whole file (io/las.h); throws like readLas.
LasInfo inspectLas(const std::string& path);
/// Name of a classification code: ASPRS 0-18, crackscan's 64 crack / 65 concrete, else "user".
std::string lasClassName(int code);
/// `--json` form: path, version, point_format, record_length, points, scale, offset, bounds,
/// header_bounds, frame, wkt, vlrs [{user_id, record_id, description, bytes}], classes
/// [{code, name, points}], fields [{name, type, extra_bytes, min, max}], warnings.
nlohmann::json lasInfoJson(const LasInfo& info);
/// Several lines for a terminal.
std::string lasInfoText(const LasInfo& info);

}  // namespace crackscan::io
