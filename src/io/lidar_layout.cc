#include "io/lidar_layout.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "io/detail.h"

namespace crackscan::io::detail {

using Layout = WriteOptions::LidarLayout;

PointLayout layoutFor(Layout layout) {
  using S = ScalarType;
  switch (layout) {
    case Layout::kHesai:  // HesaiLidar ROS driver PointXYZIT: timestamp is absolute seconds
      return {{{"x", S::kFloat32, 0}, {"y", S::kFloat32, 4}, {"z", S::kFloat32, 8},
               {"intensity", S::kFloat32, 12}, {"timestamp", S::kFloat64, 16}, {"ring", S::kUInt16, 24}},
              32};
    case Layout::kVelodyne:  // velodyne_pointcloud PointXYZIRT: time relative to the stamp [s]
      return {{{"x", S::kFloat32, 0}, {"y", S::kFloat32, 4}, {"z", S::kFloat32, 8},
               {"intensity", S::kFloat32, 12}, {"ring", S::kUInt16, 16}, {"time", S::kFloat32, 20}},
              24};
    case Layout::kOuster:  // ouster_ros: t relative to the stamp [ns]
      return {{{"x", S::kFloat32, 0}, {"y", S::kFloat32, 4}, {"z", S::kFloat32, 8},
               {"intensity", S::kFloat32, 12}, {"t", S::kUInt32, 16}, {"ring", S::kUInt16, 20}},
              24};
  }
  return {};
}

std::string toString(Layout layout) {
  switch (layout) {
    case Layout::kHesai: return "hesai";
    case Layout::kVelodyne: return "velodyne";
    case Layout::kOuster: return "ouster";
  }
  return "?";
}

namespace {
double timeValue(const LidarPoint& p, TimeNs stamp, Layout layout, const std::string& what) {
  switch (layout) {
    case Layout::kHesai: {
      // Absolute seconds: integer part and fraction added separately to keep ~1e-7 s precision.
      const double sec = static_cast<double>(stamp / kNsPerSecond);
      const double frac = static_cast<double>(stamp % kNsPerSecond) * 1e-9;
      return sec + (frac + static_cast<double>(p.time_offset));
    }
    case Layout::kVelodyne: return p.time_offset;
    case Layout::kOuster: {
      if (p.time_offset < 0)
        throw std::invalid_argument(what + ": Ouster layout stores point time as uint32 ns after "
                                    "the stamp; a point has negative time offset " +
                                    std::to_string(p.time_offset) + " s");
      return std::nearbyint(static_cast<double>(p.time_offset) * 1e9);
    }
  }
  return 0;
}
}  // namespace

std::vector<std::uint8_t> packScan(const LidarScan& scan, Layout layout) {
  const PointLayout L = layoutFor(layout);
  std::vector<std::uint8_t> out(scan.points.size() * L.point_step, 0);
  const std::string what = "scan at stamp " + formatStampSeconds9(scan.stamp);
  const FieldSpec& tf = L.fields[layout == Layout::kVelodyne ? 5 : 4];
  const FieldSpec& rf = L.fields[layout == Layout::kVelodyne ? 4 : 5];
  for (std::size_t i = 0; i < scan.points.size(); ++i) {
    const LidarPoint& p = scan.points[i];
    std::uint8_t* r = out.data() + i * L.point_step;
    std::memcpy(r + 0, &p.x, 4);
    std::memcpy(r + 4, &p.y, 4);
    std::memcpy(r + 8, &p.z, 4);
    std::memcpy(r + 12, &p.intensity, 4);
    writeScalar(r + tf.offset, tf.type, timeValue(p, scan.stamp, layout, what));
    std::memcpy(r + rf.offset, &p.ring, 2);
  }
  return out;
}

PointCloud scanToCloud(const LidarScan& scan, Layout layout) {
  const std::string what = "scan at stamp " + formatStampSeconds9(scan.stamp);
  PointCloud c;
  const std::size_t n = scan.points.size();
  c.xyz.resize(n);
  std::vector<double> inten(n), ring(n), time(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& p = scan.points[i];
    c.xyz[i] = Eigen::Vector3f(p.x, p.y, p.z);
    inten[i] = p.intensity;
    ring[i] = p.ring;
    time[i] = timeValue(p, scan.stamp, layout, what);
  }
  const PointLayout L = layoutFor(layout);
  const FieldSpec& tf = L.fields[layout == Layout::kVelodyne ? 5 : 4];
  c.setField("intensity", std::move(inten), ScalarType::kFloat32);
  c.setField("ring", std::move(ring), ScalarType::kUInt16);
  if (scan.has_point_times) c.setField(tf.name, std::move(time), tf.type);
  return c;
}

PointTimeKind pickTimeField(const std::vector<std::string>& names, std::string* field) {
  auto has = [&](const char* n) { return std::find(names.begin(), names.end(), n) != names.end(); };
  if (has("timestamp")) {
    *field = "timestamp";
    return PointTimeKind::kAbsoluteSeconds;
  }
  if (has("time")) {
    *field = "time";
    return PointTimeKind::kRelativeSeconds;
  }
  if (has("t")) {
    *field = "t";
    return PointTimeKind::kRelativeNs;
  }
  field->clear();
  return PointTimeKind::kNone;
}

namespace {

// get(col, i): value of column col (0 x, 1 y, 2 z, 3 intensity, 4 ring, 5 time) at point i.
template <typename Get>
LidarScan decodeImpl(std::size_t n, const bool (&have)[6], Get get, TimeNs stamp, DecodeStats* st) {
  LidarScan scan;
  scan.stamp = stamp;
  scan.has_point_times = st->time_kind != PointTimeKind::kNone;
  scan.points.reserve(n);
  const double sec = static_cast<double>(stamp / kNsPerSecond);
  const double frac = static_cast<double>(stamp % kNsPerSecond) * 1e-9;
  for (std::size_t i = 0; i < n; ++i) {
    LidarPoint p;
    p.x = static_cast<float>(get(0, i));
    p.y = static_cast<float>(get(1, i));
    p.z = static_cast<float>(get(2, i));
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
      ++st->dropped_nan;
      continue;
    }
    if (have[3]) p.intensity = static_cast<float>(get(3, i));
    if (have[4]) {
      const double r = get(4, i);
      p.ring = static_cast<std::uint16_t>(std::clamp(r == r ? r : 0.0, 0.0, 65535.0));
    }
    double dt = 0;
    switch (st->time_kind) {
      case PointTimeKind::kAbsoluteSeconds: dt = (get(5, i) - sec) - frac; break;
      case PointTimeKind::kRelativeSeconds: dt = get(5, i); break;
      case PointTimeKind::kRelativeNs: dt = get(5, i) * 1e-9; break;
      case PointTimeKind::kNone: break;
    }
    if (!std::isfinite(dt)) {  // a point without a usable time is as bad as a NaN position
      ++st->dropped_nan;
      continue;
    }
    if (std::abs(dt) > 1.0) ++st->offsets_beyond_1s;
    p.time_offset = static_cast<float>(dt);
    scan.points.push_back(p);
  }
  return scan;
}

}  // namespace

LidarScan decodeRows(const std::uint8_t* data, std::size_t n_points, std::size_t point_step,
                     const std::vector<FieldSpec>& fields, TimeNs stamp, const std::string& source,
                     DecodeStats* stats) {
  std::vector<std::string> names;
  for (const auto& f : fields) names.push_back(f.name);
  stats->time_kind = pickTimeField(names, &stats->time_field);
  const char* wanted[6] = {"x", "y", "z", "intensity", "ring", stats->time_field.c_str()};
  const FieldSpec* col[6] = {nullptr, nullptr, nullptr, nullptr, nullptr, nullptr};
  bool have[6] = {false, false, false, false, false, false};
  for (int c = 0; c < 6; ++c) {
    for (const auto& f : fields)
      if (f.name == wanted[c]) col[c] = &f;
    have[c] = col[c] != nullptr && (c != 5 || stats->time_kind != PointTimeKind::kNone);
    if (have[c] && col[c]->offset + scalarSize(col[c]->type) > point_step)
      throw std::runtime_error(source + ": field '" + col[c]->name + "' lies outside point_step " +
                               std::to_string(point_step));
  }
  for (int c = 0; c < 3; ++c)
    if (!have[c]) throw std::runtime_error(source + ": point cloud has no '" + wanted[c] + "' field");
  auto get = [&](int c, std::size_t i) {
    return readScalar(data + i * point_step + col[c]->offset, col[c]->type);
  };
  return decodeImpl(n_points, have, get, stamp, stats);
}

LidarScan decodeCloud(const PointCloud& cloud, TimeNs stamp, const std::string& source,
                      DecodeStats* stats) {
  std::vector<std::string> names;
  for (const auto& [n, v] : cloud.fields) names.push_back(n);
  stats->time_kind = pickTimeField(names, &stats->time_field);
  const std::vector<double>* col[6] = {nullptr, nullptr, nullptr,
                                       cloud.has("intensity") ? &cloud.field("intensity") : nullptr,
                                       cloud.has("ring") ? &cloud.field("ring") : nullptr,
                                       stats->time_kind != PointTimeKind::kNone
                                           ? &cloud.field(stats->time_field) : nullptr};
  const bool have[6] = {true, true, true, col[3] != nullptr, col[4] != nullptr, col[5] != nullptr};
  auto get = [&](int c, std::size_t i) -> double {
    if (c < 3) return cloud.xyz[i][c];
    return (*col[c])[i];
  };
  return decodeImpl(cloud.size(), have, get, stamp, stats);
}

}  // namespace crackscan::io::detail
