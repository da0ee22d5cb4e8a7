#pragma once
// Summaries of recordings for `crackscan inspect` and for checks before a long run.
#include <string>
#include <vector>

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

}  // namespace crackscan::io
