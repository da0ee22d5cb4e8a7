#include "lio/outputs.h"

#include <cerrno>
#include <cstring>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "core/atomic_file.h"
#include "io/pcd.h"
#include "io/ply.h"
#include "io/tum.h"

namespace crackscan::lio {

void writeScanStatsCsv(const std::string& path, const std::vector<ScanStats>& scans) {
  writeFileAtomically(path, [&](std::ostream& os) {
    os << "index,stamp_s,end_time_s,status,raw_points,range_points,update_points,matched_points,iterations,"
          "converged,residual_rms_m,time_ms,cpu_ms,eig0,eig1,eig2,eig3,eig4,eig5,normal_eig0,normal_eig1,"
          "normal_eig2,degenerate,imu_samples,imu_gap,max_imu_step_s,has_point_times,map_points,prep_ms,"
          "downsample_ms,update_ms,insert_ms,dense_ms,quality,quality_reasons,degenerate_dims,matched_fraction,"
          "correction_mahalanobis,stationary,map_inserted,position_sigma_m,visual_inliers,visual_used\n";
    os << std::setprecision(12);
    for (const auto& s : scans) {
      os << s.index << ',' << toSeconds(s.stamp) << ',' << toSeconds(s.end_time) << ',' << toString(s.status) << ','
         << s.raw_points << ',' << s.range_points << ',' << s.update_points << ',' << s.matched_points << ','
         << s.iterations << ',' << int(s.converged) << ',' << s.residual_rms_m << ',' << s.time_ms << ','
         << s.cpu_ms;
      for (double e : s.info_eigenvalues) os << ',' << e;
      for (double e : s.normal_eigenvalues) os << ',' << e;
      os << ',' << int(s.degenerate) << ',' << s.imu_samples << ',' << int(s.imu_gap) << ',' << s.max_imu_step_s
         << ',' << int(s.has_point_times) << ',' << s.map_points << ',' << s.prep_ms << ',' << s.downsample_ms
         << ',' << s.update_ms << ',' << s.insert_ms << ',' << s.dense_ms << ',' << toString(s.quality) << ','
         << qualityReasonsString(s.quality_reasons) << ',' << s.degenerate_dims << ',' << s.matched_fraction << ','
         << s.correction_mahalanobis << ',' << int(s.stationary) << ',' << int(s.map_inserted) << ','
         << s.position_sigma_m << ',' << s.visual_inliers << ',' << int(s.visual_used) << '\n';
    }
  });
}

nlohmann::json toJson(const ScanStats& s) {
  return {{"index", s.index},
          {"stamp_s", toSeconds(s.stamp)},
          {"end_time_s", toSeconds(s.end_time)},
          {"status", toString(s.status)},
          {"raw_points", s.raw_points},
          {"range_points", s.range_points},
          {"update_points", s.update_points},
          {"matched_points", s.matched_points},
          {"iterations", s.iterations},
          {"converged", s.converged},
          {"residual_rms_m", s.residual_rms_m},
          {"time_ms", s.time_ms},
          {"cpu_ms", s.cpu_ms},
          {"step_ms", {{"prep", s.prep_ms}, {"downsample", s.downsample_ms}, {"update", s.update_ms},
                       {"insert", s.insert_ms}, {"dense", s.dense_ms}}},
          {"info_eigenvalues", s.info_eigenvalues},
          {"normal_eigenvalues", s.normal_eigenvalues},
          {"degenerate", s.degenerate},
          {"imu_samples", s.imu_samples},
          {"imu_gap", s.imu_gap},
          {"max_imu_step_s", s.max_imu_step_s},
          {"has_point_times", s.has_point_times},
          {"map_points", s.map_points},
          {"quality", toString(s.quality)},
          {"quality_reasons", qualityReasonsString(s.quality_reasons)},
          {"degenerate_dims", s.degenerate_dims},
          {"matched_fraction", s.matched_fraction},
          {"correction_mahalanobis", s.correction_mahalanobis},
          {"position_sigma_m", s.position_sigma_m},
          {"stationary", s.stationary},
          {"map_inserted", s.map_inserted},
          {"visual_inliers", s.visual_inliers},
          {"visual_used", s.visual_used}};
}

nlohmann::json qualityJson(const RunReport& r) {
  nlohmann::json iv = nlohmann::json::array();
  for (const auto& b : r.bad_intervals)
    iv.push_back({{"t_begin_s", b.t_begin_s},
                  {"t_end_s", b.t_end_s},
                  {"rel_begin_s", b.rel_begin_s},
                  {"rel_end_s", b.rel_end_s},
                  {"first_scan", b.first_scan},
                  {"last_scan", b.last_scan},
                  {"scans", b.scans},
                  {"worst", toString(b.worst)},
                  {"reasons", qualityReasonsString(b.reasons)}});
  const bool ok = r.scans_suspect == 0 && r.scans_lost == 0 && r.scans_no_update == 0;
  return {{"ok", ok},
          {"scans", {{"good", r.scans_good},
                     {"degenerate", r.scans_quality_degenerate},
                     {"suspect", r.scans_suspect},
                     {"lost", r.scans_lost}}},
          {"scans_not_inserted", r.scans_not_inserted},
          {"init", {{"still_s", r.init.still_s}, {"used_s", r.init.used_s}, {"moving", r.init.moving}}},
          {"bad_intervals", iv}};
}

nlohmann::json visualJson(const RunReport& r) {
  const VisualAidStats& v = r.visual;
  return {{"camera_given", r.camera_given},
          {"images", v.images},
          {"images_without_scan", v.images_no_scan},
          {"matched_images", v.matched_images},
          {"anchored_images", v.anchored_images},
          {"map_depth_images", v.map_depth_images},
          {"map_depth_points", v.map_depth_points},
          {"surface_depth_images", v.surface_depth_images},
          {"surface_depth_points", v.surface_depth_points},
          {"shift_fallbacks", v.shift_fallbacks},
          {"mean_inliers", v.mean_inliers},
          {"updates", v.updates}};
}

nlohmann::json toJson(const RunReport& r) {
  const auto& i = r.init;
  return {{"init",
           {{"ok", i.ok},
            {"samples", i.samples},
            {"acc_scale", i.acc_scale},
            {"acc_was_in_g", i.acc_was_in_g},
            {"moving", i.moving},
            {"mean_acc_norm", i.mean_acc_norm},
            {"gravity", {i.gravity.x(), i.gravity.y(), i.gravity.z()}},
            {"gyro_bias", {i.gyro_bias.x(), i.gyro_bias.y(), i.gyro_bias.z()}},
            {"gyro_std", i.gyro_std},
            {"acc_std", i.acc_std},
            {"acc_bias", {i.acc_bias.x(), i.acc_bias.y(), i.acc_bias.z()}},
            {"still_s", i.still_s},
            {"motion_detected", i.motion_detected},
            {"used_s", i.used_s}}},
          {"scans_in", r.scans_in},
          {"scans_updated", r.scans_updated},
          {"scans_degenerate", r.scans_degenerate},
          {"scans_no_update", r.scans_no_update},
          {"skipped_before_imu", r.skipped_before_imu},
          {"skipped_after_imu", r.skipped_after_imu},
          {"skipped_out_of_order", r.skipped_out_of_order},
          {"skipped_empty", r.skipped_empty},
          {"imu_gaps", r.imu_gaps},
          {"max_imu_gap_s", r.max_imu_gap_s},
          {"imu_out_of_order", r.imu_out_of_order},
          {"scans_without_point_times", r.scans_without_point_times},
          {"skipped_outside_trajectory", r.skipped_outside_trajectory},
          {"points_outside_trajectory", r.points_outside_trajectory},
          {"local_map_evictions", r.local_map_evictions},
          {"quality", qualityJson(r)},
          {"camera_aid", visualJson(r)},
          {"smoothing", {{"smoothed", r.smoothed},
                         {"max_correction_m", r.max_smoothing_correction_m},
                         {"max_correction_rel_s", r.max_smoothing_correction_rel_s}}},
          {"warnings", r.warnings},
          {"total_time_s", r.total_time_s},
          {"total_cpu_s", r.total_cpu_s},
          {"data_duration_s", r.data_duration_s}};
}

void writeScanStatsJson(const std::string& path, const OdometryResult& result) {
  nlohmann::json j;
  j["summary"] = toJson(result.report);
  j["scans"] = nlohmann::json::array();
  for (const auto& s : result.scans) j["scans"].push_back(toJson(s));
  writeFileAtomically(path, j.dump(1) + "\n");
}

io::PointCloud denseCloud(const OdometryResult& r) {
  io::PointCloud c;
  const auto& d = r.dense;
  c.xyz = d.p_world;
  c.setField("intensity", std::vector<double>(d.intensity.begin(), d.intensity.end()), io::ScalarType::kFloat32);
  c.setField("time", d.time_s, io::ScalarType::kFloat64);
  c.setField("scan", std::vector<double>(r.dense_scan.begin(), r.dense_scan.end()), io::ScalarType::kUInt32);
  return c;
}

DenseMapWriter::DenseMapWriter(std::string path, std::string ext) : path_(std::move(path)), ext_(std::move(ext)) {
  if (ext_ != "pcd" && ext_ != "ply")
    throw std::invalid_argument("DenseMapWriter: format must be pcd or ply, got '" + ext_ + "'");
  body_path_ = path_ + ".body.tmp";
  body_ = std::fopen(body_path_.c_str(), "wb");
  if (!body_) throw std::runtime_error("cannot write " + body_path_);
}

DenseMapWriter::~DenseMapWriter() {
  if (body_) {
    std::fclose(body_);
    std::remove(body_path_.c_str());
  }
}

void DenseMapWriter::add(const DensePoints& d, std::uint32_t scan) {
  if (!body_) throw std::logic_error("DenseMapWriter::add after close()");
  constexpr std::size_t kRow = 12 + 4 + 4 + 8;  // xyz, intensity, scan, time (io's alphabetical order)
  std::vector<unsigned char> buf(kRow * d.p_world.size());
  for (std::size_t i = 0; i < d.p_world.size(); ++i) {
    unsigned char* r = buf.data() + i * kRow;
    std::memcpy(r, d.p_world[i].data(), 12);
    std::memcpy(r + 12, &d.intensity[i], 4);
    std::memcpy(r + 16, &scan, 4);
    std::memcpy(r + 20, &d.time_s[i], 8);
  }
  if (std::fwrite(buf.data(), 1, buf.size(), body_) != buf.size())
    throw std::runtime_error("write failed: " + body_path_ + " (" + std::strerror(errno) + ")");
  count_ += d.p_world.size();
}

std::size_t DenseMapWriter::close() {
  if (!body_) return count_;
  std::fclose(body_);
  body_ = nullptr;
  const std::string n = std::to_string(count_);
  std::string header;
  if (ext_ == "pcd") {
    header = "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity scan time\n"
             "SIZE 4 4 4 4 4 8\nTYPE F F F F U F\nCOUNT 1 1 1 1 1 1\nWIDTH " + n +
             "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + n + "\nDATA binary\n";
  } else {
    header = "ply\nformat binary_little_endian 1.0\ncomment written by crackscan\nelement vertex " + n +
             "\nproperty float x\nproperty float y\nproperty float z\nproperty float intensity\n"
             "property uint scan\nproperty double time\nend_header\n";
  }
  std::FILE* in = std::fopen(body_path_.c_str(), "rb");
  if (!in) throw std::runtime_error("cannot read back " + body_path_);
  writeFileAtomically(path_, [&](std::ostream& os) {
    os << header;
    std::vector<char> buf(1 << 20);
    std::size_t got;
    while ((got = std::fread(buf.data(), 1, buf.size(), in)) > 0) os.write(buf.data(), static_cast<std::streamsize>(got));
  });
  std::fclose(in);
  std::remove(body_path_.c_str());
  return count_;
}

OutputFiles writeOdometryOutputs(const std::string& dir, const OdometryResult& result, const std::string& map_ext,
                                 const std::string& dense_written) {
  if (map_ext != "pcd" && map_ext != "ply")
    throw std::invalid_argument("writeOdometryOutputs: map format must be pcd or ply, got '" + map_ext + "'");
  ensureDirectory(dir);
  OutputFiles f;
  f.trajectory_imu = dir + "/trajectory_imu.tum";
  f.trajectory_lidar = dir + "/trajectory_lidar.tum";
  f.stats_csv = dir + "/scans.csv";
  f.stats_json = dir + "/scans.json";
  io::writeTum(f.trajectory_imu, result.imu_trajectory);
  io::writeTum(f.trajectory_lidar, result.lidar_trajectory);
  writeScanStatsCsv(f.stats_csv, result.scans);
  writeScanStatsJson(f.stats_json, result);
  if (!dense_written.empty()) {
    f.dense_map = dense_written;
  } else if (!result.dense.p_world.empty()) {
    f.dense_map = dir + "/map_dense." + map_ext;
    const io::PointCloud c = denseCloud(result);
    if (map_ext == "pcd")
      io::writePcd(f.dense_map, c, io::PcdFormat::kBinary);
    else
      io::writePly(f.dense_map, c, io::PlyFormat::kBinaryLittleEndian);
  }
  return f;
}

}  // namespace crackscan::lio
