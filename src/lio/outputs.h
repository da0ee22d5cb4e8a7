#pragma once
// Writing a run's products through io (TUM, PCD/PLY) plus the per-scan statistics (CSV, JSON).
// Files: docs/odometry.md ("Outputs").
#include <nlohmann/json.hpp>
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
void writeScanStatsJson(const std::string& path, const OdometryResult& result);

/// The dense map as an io::PointCloud: xyz (world), intensity (float32), time (float64, absolute
/// point time [s]), scan (uint32, index of the input scan).
io::PointCloud denseCloud(const OdometryResult& result);

struct OutputFiles {
  std::string trajectory_imu, trajectory_lidar, stats_csv, stats_json, dense_map;
};
/// Writes trajectory_imu.tum, trajectory_lidar.tum, scans.csv, scans.json and map_dense.<ext>
/// (ext "pcd" or "ply", binary) into `dir` (created). Returns the paths.
OutputFiles writeOdometryOutputs(const std::string& dir, const OdometryResult& result,
                                 const std::string& map_ext = "pcd");

}  // namespace crackscan::lio
