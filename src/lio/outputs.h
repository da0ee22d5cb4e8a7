#pragma once
// Writing a run's products through io (TUM, PCD/PLY) plus the per-scan statistics (CSV, JSON).
// Files: docs/odometry.md ("Outputs").
#include <nlohmann/json.hpp>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "io/point_cloud.h"
#include "lio/odometry.h"

namespace crackscan::lio {

/// Per-scan statistics as CSV (one header line, one row per scan).
void writeScanStatsCsv(const std::string& path, const std::vector<ScanStats>& scans);
/// Summary + per-scan statistics as JSON.
nlohmann::json toJson(const ScanStats& s);
nlohmann::json toJson(const RunReport& r);
/// The run's odometry quality, machine-readable (for timings.json / the pipeline manifest):
/// {"ok": no suspect/lost/IMU-only scan, "scans": {"good", "degenerate", "suspect", "lost"},
///  "scans_not_inserted", "init": {"still_s", "used_s", "moving"},
///  "bad_intervals": [{"t_begin_s", "t_end_s" (recording clock), "rel_begin_s", "rel_end_s" (since
///  the first IMU sample), "first_scan", "last_scan", "scans", "worst", "reasons"}]}.
/// Also inside toJson(RunReport) as "quality".
nlohmann::json qualityJson(const RunReport& r);
/// What the camera aid did: {"camera_given", "images", "images_without_scan", "matched_images",
/// "anchored_images", "mean_inliers", "updates"} (also inside toJson(RunReport) as "camera_aid").
nlohmann::json visualJson(const RunReport& r);
void writeScanStatsJson(const std::string& path, const OdometryResult& result);

/// The dense map as an io::PointCloud: xyz (world), intensity (float32), time (float64, absolute
/// point time [s]), scan (uint32, index of the input scan).
io::PointCloud denseCloud(const OdometryResult& result);

/// Streams the dense map to a binary PCD or PLY file scan by scan (same fields as denseCloud), so
/// a long recording's map never has to be held in memory. The body goes to a temporary file; close()
/// writes the header (the point count is known only then) and the body to `path` atomically.
class DenseMapWriter {
 public:
  /// ext: "pcd" or "ply". Throws std::runtime_error naming the path when it cannot be written.
  DenseMapWriter(std::string path, std::string ext);
  ~DenseMapWriter();
  DenseMapWriter(const DenseMapWriter&) = delete;
  DenseMapWriter& operator=(const DenseMapWriter&) = delete;
  void add(const DensePoints& points, std::uint32_t scan);
  /// Returns the number of points written.
  std::size_t close();
  std::size_t size() const { return count_; }

 private:
  std::string path_, ext_, body_path_;
  std::FILE* body_ = nullptr;
  std::size_t count_ = 0;
};

struct OutputFiles {
  std::string trajectory_imu, trajectory_lidar, stats_csv, stats_json, dense_map;
};
/// Writes trajectory_imu.tum, trajectory_lidar.tum, scans.csv, scans.json and map_dense.<ext>
/// (ext "pcd" or "ply", binary) into `dir` (created). Returns the paths.
/// With `dense_written` (the map went through a DenseMapWriter) the map is not written again and
/// OutputFiles::dense_map is that path.
OutputFiles writeOdometryOutputs(const std::string& dir, const OdometryResult& result,
                                 const std::string& map_ext = "pcd", const std::string& dense_written = "");

}  // namespace crackscan::lio
