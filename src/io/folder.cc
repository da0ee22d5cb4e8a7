// The reference extractor's folder layout (reference-code-facts.md): images/<s.6 decimals>.jpg,
// lidar/<ns>.pcd (binary, all fields, non-finite points dropped), imu.csv.
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "core/atomic_file.h"
#include "core/profile.h"
#include "io/detail.h"
#include "io/lidar_layout.h"
#include "io/pcd.h"
#include "io/recording.h"
#include "io/recording_impl.h"

namespace crackscan::io {

namespace fs = std::filesystem;
using detail::formatStampSeconds9;

namespace {

// The extractor's columns, in its order.
std::vector<std::string> imuColumns() {
  std::vector<std::string> c = {"bag_time", "bag_time_nanoseconds", "stamp", "stamp_nanoseconds",
                                "seq", "frame_id", "orientation_x", "orientation_y",
                                "orientation_z", "orientation_w"};
  auto cov = [&](const std::string& p) {
    for (int i = 0; i < 9; ++i) c.push_back(p + "_covariance_0" + std::to_string(i));
  };
  cov("orientation");
  for (const char* a : {"x", "y", "z"}) c.push_back(std::string("angular_velocity_") + a);
  cov("angular_velocity");
  for (const char* a : {"x", "y", "z"}) c.push_back(std::string("linear_acceleration_") + a);
  cov("linear_acceleration");
  return c;
}

std::string csvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::vector<std::string> splitCsv(const std::string& line) {
  std::vector<std::string> out(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') out.back() += '"', ++i;
      else if (c == '"') quoted = false;
      else out.back() += c;
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      out.emplace_back();
    } else if (c != '\r') {
      out.back() += c;
    }
  }
  for (auto& f : out) {  // tolerate "a, b" spacing
    const auto b = f.find_first_not_of(' ');
    const auto e = f.find_last_not_of(' ');
    f = b == std::string::npos ? std::string() : f.substr(b, e - b + 1);
  }
  return out;
}

class FolderWriter final : public RecordingWriter {
 public:
  FolderWriter(const std::string& dir, const WriteOptions& options)
      : dir_(fs::path(dir).lexically_normal().string()), options_(options) {
    if (!dir_.empty() && dir_.back() == '/') dir_.pop_back();
    tmp_ = dir_ + ".tmp." + std::to_string(::getpid());
    ext_ = detail::imageExtension(options.image_format);
    std::error_code ec;
    fs::remove_all(tmp_, ec);
    ensureDirectory(tmp_ + "/images");
    ensureDirectory(tmp_ + "/lidar");
    imu_.open(tmp_ + "/imu.csv", std::ios::binary | std::ios::trunc);
    if (!imu_) throw std::runtime_error(tmp_ + "/imu.csv: cannot open for writing");
    const auto cols = imuColumns();
    for (std::size_t i = 0; i < cols.size(); ++i) imu_ << (i ? "," : "") << cols[i];
    imu_ << "\n";
  }
  ~FolderWriter() override {
    if (closed_) return;
    imu_.close();
    std::error_code ec;
    fs::remove_all(tmp_, ec);
  }

  void write(const LidarScan& scan) override {
    check();
    LidarScan finite;
    finite.stamp = scan.stamp;
    finite.has_point_times = scan.has_point_times;
    finite.points.reserve(scan.points.size());
    for (const auto& p : scan.points)  // the extractor drops non-finite points
      if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) finite.points.push_back(p);
    const std::string file = tmp_ + "/lidar/" + std::to_string(scan.stamp) + ".pcd";
    unique(file, scan.stamp);
    writePcd(file, detail::scanToCloud(finite, options_.lidar_layout), PcdFormat::kBinary);
  }

  void write(const ImuSample& s) override {
    check();
    const std::string t9 = formatStampSeconds9(s.t);
    const std::string tn = std::to_string(s.t);
    auto num = [](double v) { return detail::formatValue(v, ScalarType::kFloat64); };
    std::string line = t9 + "," + tn + "," + t9 + "," + tn + "," + std::to_string(seq_++) + "," +
                       csvField(options_.imu_frame) + "," + num(s.orientation.x()) + "," +
                       num(s.orientation.y()) + "," + num(s.orientation.z()) + "," +
                       num(s.orientation.w());
    const std::string zeros9 = ",0,0,0,0,0,0,0,0,0";  // covariance unknown
    line += zeros9;
    for (int i = 0; i < 3; ++i) line += "," + num(s.gyro[i]);
    line += zeros9;
    for (int i = 0; i < 3; ++i) line += "," + num(s.acc[i]);
    line += zeros9 + "\n";
    imu_ << line;
    if (!imu_) throw std::runtime_error(tmp_ + "/imu.csv: write failed (" + std::strerror(errno) + ")");
  }

  void write(const ImageFrame& f) override {
    check();
    if (f.image.empty())
      throw std::invalid_argument(dir_ + ": empty image at stamp " + formatStampSeconds9(f.stamp));
    const std::string file = tmp_ + "/images/" + formatStampSeconds6(f.stamp) + ext_;
    unique(file, f.stamp);
    const auto bytes = detail::compressImage(f.image, ext_, options_.jpeg_quality, f.stamp);
    writeFileAtomically(file, std::string(bytes.begin(), bytes.end()));
  }

  void close() override {
    check();
    imu_.close();
    if (!imu_) throw std::runtime_error(tmp_ + "/imu.csv: write failed (" + std::strerror(errno) + ")");
    std::error_code ec;
    if (!fs::exists(dir_, ec)) {
      if (fs::path(dir_).has_parent_path()) ensureDirectory(fs::path(dir_).parent_path().string());
      fs::rename(tmp_, dir_, ec);
      if (ec) throw std::runtime_error(dir_ + ": cannot rename " + tmp_ + ": " + ec.message());
    } else {
      // The folder exists (e.g. the simulator put calibration.yaml there): replace our three
      // entries one by one; each rename is atomic, other files are kept.
      for (const char* entry : {"images", "lidar", "imu.csv"}) {
        const std::string dst = dir_ + "/" + entry;
        fs::remove_all(dst, ec);
        fs::rename(tmp_ + "/" + entry, dst, ec);
        if (ec) throw std::runtime_error(dst + ": cannot move into place: " + ec.message());
      }
      fs::remove_all(tmp_, ec);
    }
    closed_ = true;
  }

 private:
  void check() const {
    if (closed_) throw std::logic_error(dir_ + ": folder writer used after close");
  }
  void unique(const std::string& file, TimeNs stamp) const {
    std::error_code ec;
    if (fs::exists(file, ec))
      throw std::invalid_argument(file + ": two items map to this file name (stamp " +
                                  formatStampSeconds9(stamp) + ")");
  }

  std::string dir_, tmp_, ext_;
  WriteOptions options_;
  std::ofstream imu_;
  std::uint64_t seq_ = 0;
  bool closed_ = false;
};

bool parseIntName(const std::string& stem, TimeNs* out) {
  const auto r = std::from_chars(stem.data(), stem.data() + stem.size(), *out);
  return r.ec == std::errc() && r.ptr == stem.data() + stem.size();
}

std::string listDir(const std::string& dir) {
  std::string s;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    s += (s.empty() ? "" : ", ") + e.path().filename().string() + (e.is_directory() ? "/" : "");
  return s.empty() ? "(empty)" : s;
}

}  // namespace

std::unique_ptr<RecordingWriter> openFolderWriter(const std::string& dir, const WriteOptions& options) {
  return std::make_unique<FolderWriter>(dir, options);
}

void writeFolder(const std::string& dir, const Recording& recording, const WriteOptions& options) {
  FolderWriter w(dir, options);
  for (const auto& s : recording.scans) w.write(s);
  for (const auto& s : recording.imu) w.write(s);
  for (const auto& f : recording.images) w.write(f);
  w.close();
}

namespace detail {

ReadReport streamFolder(const std::string& dir, const RecordingHandlers& handlers,
                        const ReadOptions& options) {
  ReadReport report;
  Reporter rep(&report);
  const std::string lidar_dir = dir + "/lidar", images_dir = dir + "/images", imu_csv = dir + "/imu.csv";
  std::error_code ec;
  auto need = [&](const std::string& p, bool is_dir) {
    if (is_dir ? !fs::is_directory(p, ec) : !fs::is_regular_file(p, ec))
      throw std::runtime_error(dir + ": folder recording has no " + fs::path(p).filename().string() +
                               (is_dir ? "/" : "") + " (present: " + listDir(dir) + ")");
  };
  need(lidar_dir, true);
  need(imu_csv, false);
  const bool with_images = options.read_images && !(options.images_optional && !fs::is_directory(images_dir, ec));
  if (with_images) need(images_dir, true);

  constexpr TimeNs kAll = std::numeric_limits<TimeNs>::max() / 4;
  StampOrderer scans("lidar/", kAll, &report.skipped_scans, &rep);
  StampOrderer imus("imu.csv", kAll, &report.skipped_imu, &rep);
  StampOrderer images("images/", kAll, &report.skipped_images, &rep);

  // Directory order is arbitrary; sort so only real stamp problems are reported.
  // LiDAR files are named by the stamp in ns, images by the stamp in seconds (an ns name read as
  // seconds would overflow and scramble the order).
  auto sortedEntries = [](const std::string& d, bool ns_names) {
    std::vector<fs::path> v;
    for (const auto& e : fs::directory_iterator(d)) v.push_back(e.path());
    const auto stamp = [ns_names](const fs::path& p, TimeNs* t) {
      return ns_names ? parseIntName(p.stem().string(), t) : parseStampSeconds(p.stem().string(), t);
    };
    std::sort(v.begin(), v.end(), [&stamp](const fs::path& a, const fs::path& b) {
      TimeNs ta = 0, tb = 0;
      const bool pa = stamp(a, &ta), pb = stamp(b, &tb);
      if (pa != pb) return pa;
      return pa && ta != tb ? ta < tb : a < b;
    });
    return v;
  };

  // LiDAR: one PCD per scan, named by the stamp in ns. A kind without a handler is not read.
  for (const auto& e : handlers.on_scan ? sortedEntries(lidar_dir, true) : std::vector<fs::path>{}) {
    const std::string file = e.string();
    if (extensionOf(file) != "pcd") continue;
    TimeNs stamp = 0;
    // Negative stamps are refused like in bags (ROS time is unsigned); this also keeps every
    // stamp difference in the orderers within int64.
    if (!parseIntName(e.stem().string(), &stamp) || stamp < 0) {
      ++report.skipped_scans;
      rep.warn("lidar name", file + ": name is not a stamp in ns (>= 0); skipped");
      continue;
    }
    scans.push(stamp, [&, file, stamp] {
      PointCloud cloud;
      try {
        ScopedStep step("read/lidar pcd");
        cloud = readPcd(file);
      } catch (const std::exception& ex) {
        ++report.skipped_scans;
        rep.warn("lidar read", std::string(ex.what()) + "; skipped");
        return;
      }
      DecodeStats st;
      const LidarScan scan = decodeCloud(cloud, stamp, file, &st);
      reportScan(&rep, "lidar/", scan, st);
      ++report.scans;
      if (handlers.on_scan) handlers.on_scan(scan);
    });
  }

  // IMU: columns found by name, so column order and extra columns do not matter.
  if (handlers.on_imu) {
    std::ifstream f(imu_csv);
    std::string line;
    if (!std::getline(f, line)) throw std::runtime_error(imu_csv + ": empty (no header row)");
    const auto header = splitCsv(line);
    auto col = [&](const std::string& n) -> int {
      const auto it = std::find(header.begin(), header.end(), n);
      return it == header.end() ? -1 : static_cast<int>(it - header.begin());
    };
    const int c_stamp = col("stamp"), c_stamp_ns = col("stamp_nanoseconds");
    int c_gyro[3], c_acc[3], c_q[4];
    const char* ax[3] = {"x", "y", "z"};
    for (int i = 0; i < 3; ++i) {
      c_gyro[i] = col(std::string("angular_velocity_") + ax[i]);
      c_acc[i] = col(std::string("linear_acceleration_") + ax[i]);
      if (c_gyro[i] < 0 || c_acc[i] < 0)
        throw std::runtime_error(imu_csv + ": missing column angular_velocity_" + ax[i] +
                                 " or linear_acceleration_" + ax[i]);
    }
    const char* qn[4] = {"orientation_x", "orientation_y", "orientation_z", "orientation_w"};
    for (int i = 0; i < 4; ++i) c_q[i] = col(qn[i]);
    if (c_stamp < 0 && c_stamp_ns < 0)
      throw std::runtime_error(imu_csv + ": missing column stamp / stamp_nanoseconds");
    int line_no = 1;
    while (std::getline(f, line)) {
      ++line_no;
      if (line.empty() || line == "\r") continue;
      const auto v = splitCsv(line);
      const std::string where = imu_csv + ":" + std::to_string(line_no);
      auto num = [&](int c, double* out) {
        if (c < 0 || c >= static_cast<int>(v.size())) return false;
        const auto& s = v[c];
        const auto r = std::from_chars(s.data(), s.data() + s.size(), *out);
        return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(*out);
      };
      ImuSample s;
      bool ok = true;
      // stamp_nanoseconds is either the whole stamp in ns or (sec, nsec) split with `stamp`
      // holding whole seconds; see docs/formats.md.
      TimeNs t = 0, ns = 0;
      const bool have_s = c_stamp >= 0 && c_stamp < static_cast<int>(v.size()) &&
                          parseStampSeconds(v[c_stamp], &t);
      const bool have_ns = c_stamp_ns >= 0 && c_stamp_ns < static_cast<int>(v.size()) &&
                           parseIntName(v[c_stamp_ns], &ns);
      if (have_s && have_ns) {
        TimeNs diff = 0;  // t - ns, refused when it overflows (far apart: not "both whole")
        const bool both_whole = !__builtin_sub_overflow(t, ns, &diff) && diff > -1000 && diff < 1000;
        if (both_whole) s.t = ns;
        else if (t % kNsPerSecond == 0 && ns >= 0 && ns < kNsPerSecond) s.t = t + ns;  // sec + nsec
        else if (ns >= kNsPerSecond) s.t = ns;
        else s.t = t;
      } else if (have_ns) {
        s.t = ns;
      } else if (have_s) {
        s.t = t;
      } else {
        ok = false;
      }
      if (s.t < 0) ok = false;  // as for scans
      for (int i = 0; i < 3 && ok; ++i) ok = num(c_gyro[i], &s.gyro[i]) && num(c_acc[i], &s.acc[i]);
      double q[4] = {0, 0, 0, 1};
      if (ok && c_q[0] >= 0)
        for (int i = 0; i < 4 && ok; ++i) ok = num(c_q[i], &q[i]);
      if (!ok) {
        ++report.skipped_imu;
        rep.warn("imu row", where + ": malformed row (stamp, angular_velocity_*, linear_acceleration_*, "
                                    "orientation_*; stamps >= 0); skipped");
        continue;
      }
      s.orientation = Quat(q[3], q[0], q[1], q[2]);
      finishImu(&s, options);
      imus.push(s.t, [&, s] {
        ++report.imu_samples;
        if (handlers.on_imu) handlers.on_imu(s);
      });
    }
  }

  // Images: <seconds with 6 decimals>.jpg|png (stamp precision 1 us).
  if (with_images && handlers.on_image) {
    for (const auto& e : sortedEntries(images_dir, false)) {
      const std::string file = e.string();
      const std::string ext = extensionOf(file);
      if (ext != "jpg" && ext != "jpeg" && ext != "png") continue;
      TimeNs stamp = 0;
      if (!parseStampSeconds(e.stem().string(), &stamp) || stamp < 0) {
        ++report.skipped_images;
        rep.warn("image name", file + ": name is not a stamp in seconds (>= 0); skipped");
        continue;
      }
      images.push(stamp, [&, file, stamp] {
        ImageFrame fr;
        fr.stamp = stamp;
        std::ifstream in(file, std::ios::binary);
        const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        std::string why = "empty file";
        if (!bytes.empty()) fr.image = decodeCompressed(bytes.data(), bytes.size(), &why);
        if (fr.image.empty()) {
          ++report.skipped_images;
          rep.warn("image read", file + ": " + why + "; skipped");
          return;
        }
        ++report.images;
        if (handlers.on_image) handlers.on_image(fr);
      });
    }
  }
  flushInTimeOrder({&scans, &imus, &images});
  rep.finish();
  return report;
}

}  // namespace detail
}  // namespace crackscan::io
