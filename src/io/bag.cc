// ROS1 bags (format 2.0) through Debian's librosbag_storage. All ROS types stay in this file.
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <ros/exception.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/PointCloud2.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <map>
#include <set>
#include <stdexcept>

#include "core/atomic_file.h"
#include "io/detail.h"
#include "io/lidar_layout.h"
#include "io/recording.h"
#include "io/recording_impl.h"

// A message type that deserialises only the std_msgs/Header at the start of any stamped message,
// so images can be ordered by header stamp without decoding (or holding) their pixels.
namespace crackscan::io::detail {
struct HeaderOnly {
  std_msgs::Header header;
};
}  // namespace crackscan::io::detail

namespace ros::message_traits {
template <>
struct MD5Sum<crackscan::io::detail::HeaderOnly> {
  static const char* value() { return "*"; }
  static const char* value(const crackscan::io::detail::HeaderOnly&) { return "*"; }
};
template <>
struct DataType<crackscan::io::detail::HeaderOnly> {
  static const char* value() { return "*"; }
  static const char* value(const crackscan::io::detail::HeaderOnly&) { return "*"; }
};
template <>
struct Definition<crackscan::io::detail::HeaderOnly> {
  static const char* value() { return ""; }
  static const char* value(const crackscan::io::detail::HeaderOnly&) { return ""; }
};
}  // namespace ros::message_traits

namespace ros::serialization {
template <>
struct Serializer<crackscan::io::detail::HeaderOnly> {
  template <typename Stream>
  inline static void read(Stream& stream, crackscan::io::detail::HeaderOnly& m) {
    stream.next(m.header);  // the rest of the message is left unread
  }
};
}  // namespace ros::serialization

namespace crackscan::io {

namespace fs = std::filesystem;
using detail::formatStampSeconds9;

namespace {

ros::Time toRos(TimeNs t) {
  ros::Time r;
  r.fromNSec(static_cast<std::uint64_t>(t));
  return r;
}
TimeNs fromRos(const ros::Time& t) { return fromSecNsec(t.sec, t.nsec); }

// rosbag refuses message times below ros::TIME_MIN (1 ns); simulated data may start at 0.
ros::Time bagTime(TimeNs t) { return toRos(std::max<TimeNs>(t, 1)); }

/// The header of a stream's next message: sequence number `seq` (then counted on), stamp t.
std_msgs::Header nextHeader(std::uint32_t& seq, TimeNs t, const std::string& frame_id) {
  std_msgs::Header h;
  h.seq = seq++;
  h.stamp = toRos(t);
  h.frame_id = frame_id;
  return h;
}

std::uint8_t rosDatatype(ScalarType t) {
  using sensor_msgs::PointField;
  switch (t) {
    case ScalarType::kInt8: return PointField::INT8;
    case ScalarType::kUInt8: return PointField::UINT8;
    case ScalarType::kInt16: return PointField::INT16;
    case ScalarType::kUInt16: return PointField::UINT16;
    case ScalarType::kInt32: return PointField::INT32;
    case ScalarType::kUInt32: return PointField::UINT32;
    case ScalarType::kFloat32: return PointField::FLOAT32;
    case ScalarType::kFloat64: return PointField::FLOAT64;
  }
  return PointField::FLOAT32;
}

bool fromRosDatatype(std::uint8_t d, ScalarType* t) {
  using sensor_msgs::PointField;
  switch (d) {
    case PointField::INT8: *t = ScalarType::kInt8; return true;
    case PointField::UINT8: *t = ScalarType::kUInt8; return true;
    case PointField::INT16: *t = ScalarType::kInt16; return true;
    case PointField::UINT16: *t = ScalarType::kUInt16; return true;
    case PointField::INT32: *t = ScalarType::kInt32; return true;
    case PointField::UINT32: *t = ScalarType::kUInt32; return true;
    case PointField::FLOAT32: *t = ScalarType::kFloat32; return true;
    case PointField::FLOAT64: *t = ScalarType::kFloat64; return true;
    default: return false;
  }
}

std::string imageTopicFor(const WriteOptions& o) {
  const std::string& t = o.topics.image;
  const bool ends = t.size() >= 11 && t.compare(t.size() - 11, 11, "/compressed") == 0;
  if (o.compress_images) return ends ? t : t + "/compressed";
  return t;
}

class BagWriter final : public RecordingWriter {
 public:
  BagWriter(const std::string& path, const WriteOptions& options)
      : path_(path), tmp_(path + ".tmp." + std::to_string(::getpid())), options_(options) {
    if (options.compress_images) ext_ = detail::imageExtension(options.image_format);
    if (fs::path(path).has_parent_path()) ensureDirectory(fs::path(path).parent_path().string());
    try {
      bag_.open(tmp_, rosbag::bagmode::Write);
      bag_.setCompression(rosbag::compression::Uncompressed);
    } catch (const rosbag::BagException& e) {
      throw std::runtime_error(path + ": cannot open bag for writing: " + e.what());
    }
    image_topic_ = imageTopicFor(options);
  }
  ~BagWriter() override {
    if (closed_) return;
    try {
      bag_.close();
    } catch (...) {
    }
    std::error_code ec;
    fs::remove(tmp_, ec);
  }

  void write(const LidarScan& scan) override {
    detail::checkRosStamp(scan.stamp, path_ + ": " + options_.topics.lidar);
    sensor_msgs::PointCloud2 m;
    m.header = nextHeader(seq_lidar_, scan.stamp, options_.lidar_frame);
    const auto layout = detail::layoutFor(options_.lidar_layout);
    for (const auto& f : layout.fields) {
      if (!scan.has_point_times && (f.name == "timestamp" || f.name == "time" || f.name == "t")) continue;
      sensor_msgs::PointField pf;
      pf.name = f.name;
      pf.offset = f.offset;
      pf.datatype = rosDatatype(f.type);
      pf.count = 1;
      m.fields.push_back(pf);
    }
    m.height = 1;
    m.width = static_cast<std::uint32_t>(scan.points.size());
    m.is_bigendian = false;
    m.point_step = layout.point_step;
    m.row_step = m.point_step * m.width;
    m.data = detail::packScan(scan, options_.lidar_layout);
    m.is_dense = true;
    for (const auto& p : scan.points)
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) m.is_dense = false;
    put(options_.topics.lidar, scan.stamp, m);
  }

  void write(const ImuSample& s) override {
    detail::checkRosStamp(s.t, path_ + ": " + options_.topics.imu);
    sensor_msgs::Imu m;
    m.header = nextHeader(seq_imu_, s.t, options_.imu_frame);
    m.orientation.x = s.orientation.x();
    m.orientation.y = s.orientation.y();
    m.orientation.z = s.orientation.z();
    m.orientation.w = s.orientation.w();
    m.angular_velocity.x = s.gyro.x();
    m.angular_velocity.y = s.gyro.y();
    m.angular_velocity.z = s.gyro.z();
    m.linear_acceleration.x = s.acc.x();
    m.linear_acceleration.y = s.acc.y();
    m.linear_acceleration.z = s.acc.z();
    put(options_.topics.imu, s.t, m);  // covariances 0 = "unknown" (sensor_msgs/Imu comment)
  }

  void write(const ImageFrame& f) override {
    detail::checkRosStamp(f.stamp, path_ + ": " + image_topic_);
    if (f.image.empty())
      throw std::invalid_argument(path_ + ": empty image at stamp " + formatStampSeconds9(f.stamp));
    if (options_.compress_images) {
      sensor_msgs::CompressedImage m;
      m.header = nextHeader(seq_image_, f.stamp, options_.camera_frame);
      m.format = ext_ == ".png" ? "png" : "jpeg";
      m.data = detail::compressImage(f.image, ext_, options_.jpeg_quality, f.stamp);
      put(image_topic_, f.stamp, m);
    } else {
      sensor_msgs::Image m;
      m.header = nextHeader(seq_image_, f.stamp, options_.camera_frame);
      m.encoding = detail::encodingFor(f.image, options_.image_encoding, f.stamp);
      m.height = static_cast<std::uint32_t>(f.image.rows);
      m.width = static_cast<std::uint32_t>(f.image.cols);
      m.is_bigendian = false;
      detail::packImage(f.image, m.encoding, &m.data, &m.step);
      put(image_topic_, f.stamp, m);
    }
  }

  void close() override {
    if (closed_) throw std::logic_error(path_ + ": bag writer closed twice");
    try {
      bag_.close();
    } catch (const rosbag::BagException& e) {
      throw std::runtime_error(path_ + ": cannot finish bag: " + e.what());
    }
    std::error_code ec;
    fs::rename(tmp_, path_, ec);
    if (ec) {
      fs::remove(tmp_, ec);
      throw std::runtime_error(path_ + ": cannot rename temporary bag: " + ec.message());
    }
    closed_ = true;
  }

 private:
  template <typename M>
  void put(const std::string& topic, TimeNs t, const M& m) {
    if (closed_) throw std::logic_error(path_ + ": write after close");
    try {
      if (options_.monotonic_record_time) t = latest_ = std::max(latest_, t);
      bag_.write(topic, bagTime(t), m);
    } catch (const rosbag::BagException& e) {
      throw std::runtime_error(path_ + ": writing " + topic + " at " + formatStampSeconds9(t) + ": " + e.what());
    }
  }

  std::string path_, tmp_;
  WriteOptions options_;
  std::string ext_, image_topic_;
  rosbag::Bag bag_;
  bool closed_ = false;
  std::uint32_t seq_lidar_ = 0, seq_imu_ = 0, seq_image_ = 0;
  TimeNs latest_ = 0;  ///< monotonic_record_time
};

}  // namespace

std::unique_ptr<RecordingWriter> openBagWriter(const std::string& path, const WriteOptions& options) {
  return std::make_unique<BagWriter>(path, options);
}

void writeBag(const std::string& path, const Recording& recording, const WriteOptions& options) {
  BagWriter w(path, options);
  // Interleave by time so the bag's chunks are time-local like a real recording.
  std::size_t i = 0, j = 0, k = 0;
  const auto& S = recording.scans;
  const auto& I = recording.imu;
  const auto& F = recording.images;
  constexpr TimeNs kEnd = std::numeric_limits<TimeNs>::max();
  while (i < S.size() || j < I.size() || k < F.size()) {
    const TimeNs ts = i < S.size() ? S[i].stamp : kEnd;
    const TimeNs ti = j < I.size() ? I[j].t : kEnd;
    const TimeNs tf = k < F.size() ? F[k].stamp : kEnd;
    if (ti <= ts && ti <= tf) w.write(I[j++]);
    else if (ts <= tf) w.write(S[i++]);
    else w.write(F[k++]);
  }
  w.close();
}


namespace detail {

namespace {

std::string listTopics(const std::map<std::string, std::string>& types) {
  std::string s;
  for (const auto& [t, ty] : types) s += (s.empty() ? "" : ", ") + t + " [" + ty + "]";
  return s.empty() ? "(none)" : s;
}

bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

LidarScan decodeCloud2(const sensor_msgs::PointCloud2& m, const std::string& source, DecodeStats* st) {
  const TimeNs stamp = fromRos(m.header.stamp);
  const std::string at = source + ": scan at " + formatStampSeconds9(stamp);
  if (m.is_bigendian) throw std::runtime_error(at + ": big-endian PointCloud2 is not supported");
  std::vector<FieldSpec> fields;
  for (const auto& f : m.fields) {
    FieldSpec fs;
    fs.name = f.name;
    fs.offset = f.offset;
    if (!fromRosDatatype(f.datatype, &fs.type)) continue;  // unknown types: field ignored
    fields.push_back(fs);
  }
  const std::size_t row_bytes = static_cast<std::size_t>(m.point_step) * m.width;
  if (m.point_step == 0 || m.row_step < row_bytes ||
      m.data.size() < static_cast<std::size_t>(m.row_step) * m.height)
    throw std::runtime_error(at + ": data size " + std::to_string(m.data.size()) +
                             " inconsistent with width " + std::to_string(m.width) + ", height " +
                             std::to_string(m.height) + ", point_step " + std::to_string(m.point_step) +
                             ", row_step " + std::to_string(m.row_step));
  if (m.height <= 1)
    return decodeRows(m.data.data(), m.width * static_cast<std::size_t>(m.height), m.point_step,
                      fields, stamp, source, st);
  // Organised cloud: rows may be padded, decode row by row.
  LidarScan all;
  for (std::uint32_t r = 0; r < m.height; ++r) {
    LidarScan part = decodeRows(m.data.data() + static_cast<std::size_t>(r) * m.row_step, m.width,
                                m.point_step, fields, stamp, source, st);
    all.stamp = part.stamp;
    all.has_point_times = part.has_point_times;
    all.points.insert(all.points.end(), part.points.begin(), part.points.end());
  }
  return all;
}

/// librosbag trusts a bag's record lengths and offsets: a corrupt length makes it allocate up to
/// 4 GiB (and read past the record) before it notices. This walks the records of a format-2.0 bag
/// (wiki.ros.org/Bags/Format/2.0), and those inside uncompressed chunks,
/// checking every length and offset against the file first; it reads only record headers.
class BagStructureCheck {
 public:
  explicit BagStructureCheck(const std::string& path) : path_(path), f_(path, std::ios::binary) {}

  void run() {
    if (!f_) return;  // librosbag reports a missing or unreadable file
    f_.seekg(0, std::ios::end);
    size_ = static_cast<std::uint64_t>(f_.tellg());
    // librosbag accepts any "#ROS<name> V<major>.<minor>" line; a file without "#ROS" it refuses.
    const std::string head = readAt(0, std::min<std::uint64_t>(size_, 13));
    if (head.compare(0, 4, "#ROS") != 0) return;
    if (head != "#ROSBAG V2.0\n")
      throw std::runtime_error(path_ + ": ROS bag format '" + head.substr(0, head.find('\n')) +
                               "' is not supported (2.0 only)");
    // The first record is the bag header; index_pos 0 means the bag was never closed, which
    // librosbag reports itself (BagUnindexedException) without reading further.
    std::map<std::string, std::string> fields;
    std::uint32_t data_len = 0;
    record(13, size_, &fields, &data_len);
    if (op(fields, 13) != 0x03) throw corrupt(13, "the first record is not the bag header");
    const std::uint64_t index_pos = u64(fields, "index_pos", 13);
    if (index_pos == 0) return;
    // A closed bag without any message has its (empty) index at its very end.
    const auto chunks = fields.find("chunk_count");
    if (index_pos == size_ && chunks != fields.end() && chunks->second == std::string(4, '\0'))
      throw std::runtime_error(path_ + ": empty recording (the bag holds no messages and no topics)");
    if (index_pos >= size_)
      throw std::runtime_error(path_ + ": bag is truncated: its index starts at byte " + std::to_string(index_pos) +
                               " of a " + std::to_string(size_) + "-byte file");
    std::set<std::uint64_t> starts;
    std::vector<std::pair<std::uint64_t, std::uint64_t>> chunk_refs;  // (chunk_pos, where named)
    for (std::uint64_t pos = 13; pos < size_;) {
      starts.insert(pos);
      const std::uint64_t data_pos = record(pos, size_, &fields, &data_len);
      const int code = op(fields, pos);
      if (code == 0x05) chunk(pos, fields, data_pos, data_len);
      if (code == 0x04) indexData(pos, fields, data_pos, data_len);
      if (code == 0x06) chunk_refs.emplace_back(u64(fields, "chunk_pos", pos), pos);
      pos = data_pos + data_len;
    }
    if (!starts.count(index_pos))
      throw corrupt(13, "index_pos " + std::to_string(index_pos) + " is not the start of a record");
    for (const auto& [chunk_pos, at] : chunk_refs)
      if (!starts.count(chunk_pos))
        throw corrupt(at, "chunk_pos " + std::to_string(chunk_pos) + " is not the start of a record");
  }

 private:
  std::runtime_error corrupt(std::uint64_t at, const std::string& why) const {
    return std::runtime_error(path_ + ": bag is truncated or corrupt at byte " + std::to_string(at) + ": " + why);
  }
  std::string readAt(std::uint64_t at, std::uint64_t n) {
    std::string b(static_cast<std::size_t>(n), '\0');
    f_.clear();
    f_.seekg(static_cast<std::streamoff>(at));
    f_.read(b.data(), static_cast<std::streamsize>(n));
    if (static_cast<std::uint64_t>(f_.gcount()) != n) throw corrupt(at, "read error");
    return b;
  }
  std::uint32_t u32At(std::uint64_t at) {
    const std::string b = readAt(at, 4);
    std::uint32_t v = 0;
    std::memcpy(&v, b.data(), 4);  // little endian, as the format and this host
    return v;
  }
  /// Reads the record at pos, which must end by `end`: its header fields and data length;
  /// returns where its data starts.
  std::uint64_t record(std::uint64_t pos, std::uint64_t end, std::map<std::string, std::string>* fields,
                       std::uint32_t* data_len) {
    if (end - pos < 4) throw corrupt(pos, "record length cut off");
    const std::uint32_t header_len = u32At(pos);
    if (header_len > end - pos - 4)
      throw corrupt(pos, "record header of " + std::to_string(header_len) + " bytes runs past its end");
    const std::string header = readAt(pos + 4, header_len);
    fields->clear();
    for (std::size_t i = 0; i < header.size();) {
      if (header.size() - i < 4) throw corrupt(pos, "header field length cut off");
      std::uint32_t len = 0;
      std::memcpy(&len, header.data() + i, 4);
      i += 4;
      if (len > header.size() - i) throw corrupt(pos, "header field of " + std::to_string(len) + " bytes runs past the header");
      const std::string field = header.substr(i, len);
      const auto eq = field.find('=');
      if (eq == std::string::npos) throw corrupt(pos, "header field without '='");
      (*fields)[field.substr(0, eq)] = field.substr(eq + 1);
      i += len;
    }
    const std::uint64_t len_pos = pos + 4 + header_len;
    if (end - len_pos < 4) throw corrupt(pos, "record data length cut off");
    *data_len = u32At(len_pos);
    if (*data_len > end - len_pos - 4)
      throw corrupt(pos, "record data of " + std::to_string(*data_len) + " bytes runs past its end");
    return len_pos + 4;
  }
  int op(const std::map<std::string, std::string>& fields, std::uint64_t at) const {
    const auto it = fields.find("op");
    if (it == fields.end() || it->second.size() != 1) throw corrupt(at, "record without a one-byte 'op' field");
    return static_cast<unsigned char>(it->second[0]);
  }
  /// A little-endian header field of exactly sizeof(T) bytes (as the format and this host).
  template <class T>
  T fixedField(const std::map<std::string, std::string>& fields, const char* name, std::uint64_t at) const {
    const auto it = fields.find(name);
    if (it == fields.end() || it->second.size() != sizeof(T))
      throw corrupt(at, std::string(sizeof(T) == 8 ? "record without an " : "record without a ") +
                            std::to_string(sizeof(T)) + "-byte '" + name + "' field");
    T v = 0;
    std::memcpy(&v, it->second.data(), sizeof(T));
    return v;
  }
  std::uint64_t u64(const std::map<std::string, std::string>& fields, const char* name, std::uint64_t at) const {
    return fixedField<std::uint64_t>(fields, name, at);
  }
  std::uint32_t u32(const std::map<std::string, std::string>& fields, const char* name, std::uint64_t at) const {
    return fixedField<std::uint32_t>(fields, name, at);
  }
  /// An index data record (op 0x04) lists the messages of the chunk before it by their offset in
  /// the chunk's uncompressed data; librosbag reads a record header at each offset without a bound
  /// check. In an uncompressed chunk each offset must be the start of a message record; in a
  /// compressed one (not decompressed here) it must at least leave room for a record header.
  void indexData(std::uint64_t pos, const std::map<std::string, std::string>& fields, std::uint64_t data_pos,
                 std::uint32_t data_len) {
    if (!have_chunk_) throw corrupt(pos, "index data before any chunk");
    if (u32(fields, "ver", pos) != 1) throw corrupt(pos, "index data version is not 1");
    const std::uint32_t count = u32(fields, "count", pos);
    if (static_cast<std::uint64_t>(count) * 12 != data_len)
      throw corrupt(pos, "index data of " + std::to_string(count) + " entries in " + std::to_string(data_len) + " bytes");
    const std::string entries = readAt(data_pos, data_len);
    for (std::uint32_t k = 0; k < count; ++k) {
      std::uint32_t offset = 0;
      std::memcpy(&offset, entries.data() + 12 * k + 8, 4);
      const bool ok = chunk_compressed_ ? static_cast<std::uint64_t>(offset) + 8 <= chunk_size_
                                        : chunk_messages_.count(offset) > 0;
      if (!ok)
        throw corrupt(pos, "index entry " + std::to_string(k) + " points at byte " + std::to_string(offset) +
                               " of its chunk, which is not the start of a message record");
    }
  }
  /// A chunk: librosbag allocates its stated uncompressed size; an uncompressed chunk's message
  /// and connection records are walked like the top level (and the message starts kept for the
  /// index data that follows).
  void chunk(std::uint64_t pos, const std::map<std::string, std::string>& fields, std::uint64_t data_pos,
             std::uint32_t data_len) {
    const auto c = fields.find("compression");
    if (c == fields.end()) throw corrupt(pos, "chunk without 'compression'");
    const std::uint32_t size = u32(fields, "size", pos);
    constexpr std::uint32_t kMaxChunk = 1u << 30;  // rosbag writes 768 KiB chunks
    if (size > kMaxChunk) throw corrupt(pos, "chunk of " + std::to_string(size) + " bytes (more than 1 GiB)");
    have_chunk_ = true;
    chunk_size_ = size;
    chunk_compressed_ = c->second != "none";
    chunk_messages_.clear();
    if (chunk_compressed_) return;
    if (size != data_len)
      throw corrupt(pos, "uncompressed chunk states " + std::to_string(size) + " bytes but holds " +
                             std::to_string(data_len));
    std::map<std::string, std::string> inner;
    std::uint32_t inner_len = 0;
    const std::uint64_t end = data_pos + data_len;
    for (std::uint64_t p = data_pos; p < end;) {
      const std::uint64_t d = record(p, end, &inner, &inner_len);
      if (op(inner, p) == 0x02) chunk_messages_.insert(static_cast<std::uint32_t>(p - data_pos));
      p = d + inner_len;
    }
  }

  std::string path_;
  std::ifstream f_;
  std::uint64_t size_ = 0;
  bool have_chunk_ = false, chunk_compressed_ = false;  ///< the last chunk read
  std::uint32_t chunk_size_ = 0;                        ///< its uncompressed size
  std::set<std::uint32_t> chunk_messages_;              ///< its message records' offsets (uncompressed)
};

}  // namespace

void checkBagStructure(const std::string& path) { BagStructureCheck(path).run(); }

ReadReport streamBag(const std::string& path, const RecordingHandlers& handlers,
                     const ReadOptions& options, TimeNs reorder_window) {
  ReadReport report;
  Reporter rep(&report);
  checkBagStructure(path);
  rosbag::Bag bag;
  try {
    bag.open(path, rosbag::bagmode::Read);
  } catch (const rosbag::BagUnindexedException&) {
    throw std::runtime_error(path + ": bag is truncated or was not closed (no index); repair it with "
                                    "`rosbag reindex` (which keeps the original as <name>.orig.bag)");
  } catch (const rosbag::BagException& e) {
    throw std::runtime_error(path + ": cannot read bag (truncated or not a ROS1 bag?): " + e.what());
  }

  std::map<std::string, std::string> types;
  try {
    rosbag::View all(bag);
    for (const rosbag::ConnectionInfo* c : all.getConnections()) types[c->topic] = c->datatype;
  } catch (const rosbag::BagException& e) {
    throw std::runtime_error(path + ": cannot read bag index: " + e.what());
  }
  auto require = [&](const std::string& topic, const std::vector<std::string>& ok) {
    const auto it = types.find(topic);
    if (it == types.end())
      throw std::runtime_error(path + ": topic " + topic + " not found; topics present: " + listTopics(types));
    if (std::find(ok.begin(), ok.end(), it->second) == ok.end())
      throw std::runtime_error(path + ": topic " + topic + " has type " + it->second + ", expected " + ok[0]);
  };
  const ReadOptions& o = options;
  require(o.topics.lidar, {"sensor_msgs/PointCloud2"});
  require(o.topics.imu, {"sensor_msgs/Imu"});
  std::string image_topic = o.topics.image;
  if (o.read_images) {
    // The rig records both /rgb and /rgb/compressed; accept whichever exists.
    if (!types.count(image_topic)) {
      const std::string alt = endsWith(image_topic, "/compressed")
                                  ? image_topic.substr(0, image_topic.size() - 11)
                                  : image_topic + "/compressed";
      // The usual layout of a rig that records only one of the two: not worth a warning (inspect
      // lists the topic read).
      if (types.count(alt)) image_topic = alt;
    }
    if (o.images_optional && !types.count(image_topic))
      image_topic.clear();  // no images: read the rest
    else
      require(image_topic, {"sensor_msgs/Image", "sensor_msgs/CompressedImage"});
  }
  // A kind without a handler is not read (the keyframe and fusion passes want only the images).
  std::vector<std::string> topics;
  if (handlers.on_scan) topics.push_back(o.topics.lidar);
  if (handlers.on_imu) topics.push_back(o.topics.imu);
  const bool with_images = o.read_images && !image_topic.empty();
  if (with_images && handlers.on_image) topics.push_back(image_topic);
  const bool compressed = with_images && types[image_topic] == "sensor_msgs/CompressedImage";

  StampOrderer scans(o.topics.lidar, reorder_window, &report.skipped_scans, &rep);
  StampOrderer imus(o.topics.imu, reorder_window, &report.skipped_imu, &rep);
  StampOrderer images(image_topic, reorder_window, &report.skipped_images, &rep);

  auto decodeImageUnchecked = [&, image_topic](const rosbag::MessageInstance& mi) {
    ImageFrame fr;
    std::string why;
    if (compressed) {
      const auto m = mi.instantiate<sensor_msgs::CompressedImage>();
      if (!m) return;
      fr.stamp = fromRos(m->header.stamp);
      const std::string fmt = lower(m->format);
      if (fmt.find("compresseddepth") != std::string::npos) {
        why = "compressedDepth format '" + m->format + "' is not supported";
      } else if (fmt.find("jpeg") == std::string::npos && fmt.find("jpg") == std::string::npos &&
                 fmt.find("png") == std::string::npos) {
        why = "unknown CompressedImage format '" + m->format + "'";
      } else {
        fr.image = decodeCompressed(m->data.data(), m->data.size(), &why);
        if (fr.image.empty()) why = m->format + ": " + why;
        // image_transport names the source encoding first ("rgb8; jpeg compressed bgr8"):
        // OpenCV decodes colour JPEG/PNG to BGR either way, so no swap is needed.
      }
    } else {
      const auto m = mi.instantiate<sensor_msgs::Image>();
      if (!m) return;
      fr.stamp = fromRos(m->header.stamp);
      fr.image = unpackImage(m->encoding, m->width, m->height, m->step, m->is_bigendian != 0,
                             m->data.data(), m->data.size(), &why);
    }
    if (fr.image.empty()) {
      ++report.skipped_images;
      rep.warn(image_topic + " decode", image_topic + ": image at " + formatStampSeconds9(fr.stamp) +
                                            ": " + why + "; skipped");
      return;
    }
    ++report.images;
    if (handlers.on_image) handlers.on_image(fr);
  };
  // One message that librosbag or its deserialiser cannot read is skipped, counted and named.
  auto unreadable = [&](const rosbag::MessageInstance& mi, const char* what) {
    const std::string& topic = mi.getTopic();
    std::size_t* counter = topic == o.topics.lidar ? &report.skipped_scans
                           : topic == o.topics.imu ? &report.skipped_imu
                                                   : &report.skipped_images;
    ++*counter;
    rep.warn(topic + " unreadable", path + ": " + topic + " message at bag time " +
                                        formatStampSeconds9(fromRos(mi.getTime())) + " unreadable (" + what +
                                        "); skipped");
  };
  auto decodeImage = [&, image_topic](const rosbag::MessageInstance& mi) {
    try {
      decodeImageUnchecked(mi);
    } catch (const rosbag::BagException& e) {
      unreadable(mi, e.what());
    } catch (const ros::Exception& e) {
      unreadable(mi, e.what());
    }
  };

  try {
    rosbag::View view(bag, rosbag::TopicQuery(topics));
    for (const rosbag::MessageInstance& mi : view) {
      const std::string& topic = mi.getTopic();
      try {
        if (topic == o.topics.lidar) {
          const auto m = mi.instantiate<sensor_msgs::PointCloud2>();
          if (!m) continue;
          DecodeStats st;
          LidarScan scan;
          try {
            scan = decodeCloud2(*m, topic, &st);
          } catch (const std::runtime_error& e) {
            ++report.skipped_scans;
            rep.warn(topic + " bad", std::string(e.what()) + "; skipped");
            continue;
          }
          auto shared = std::make_shared<LidarScan>(std::move(scan));
          scans.push(shared->stamp, [&, shared, st, topic] {
            reportScan(&rep, topic, *shared, st);
            ++report.scans;
            if (handlers.on_scan) handlers.on_scan(*shared);
          });
        } else if (topic == o.topics.imu) {
          const auto m = mi.instantiate<sensor_msgs::Imu>();
          if (!m) continue;
          ImuSample s;
          s.t = fromRos(m->header.stamp);
          s.gyro = Vec3(m->angular_velocity.x, m->angular_velocity.y, m->angular_velocity.z);
          s.acc = Vec3(m->linear_acceleration.x, m->linear_acceleration.y, m->linear_acceleration.z);
          // orientation_covariance[0] == -1 marks "no orientation" (sensor_msgs/Imu comment).
          if (m->orientation_covariance[0] != -1.0)
            s.orientation = Quat(m->orientation.w, m->orientation.x, m->orientation.y, m->orientation.z);
          if (!s.gyro.allFinite() || !s.acc.allFinite()) {
            ++report.skipped_imu;
            rep.warn(topic + " nan", topic + ": sample at " + formatStampSeconds9(s.t) +
                                         " has non-finite values; skipped");
            continue;
          }
          finishImu(&s, o);
          imus.push(s.t, [&, s] {
            ++report.imu_samples;
            if (handlers.on_imu) handlers.on_imu(s);
          });
        } else if (topic == image_topic) {
          // Order by header stamp without decoding; pixels are read when delivered.
          const auto h = mi.instantiate<HeaderOnly>();
          if (!h) continue;
          rosbag::MessageInstance keep = mi;
          images.push(fromRos(h->header.stamp), [&, keep] { decodeImage(keep); });
        }
      } catch (const rosbag::BagException& e) {
        unreadable(mi, e.what());
      } catch (const ros::Exception& e) {  // a message shorter than its type (StreamOverrunException)
        unreadable(mi, e.what());
      }
    }
    flushInTimeOrder({&scans, &imus, &images});
  } catch (const rosbag::BagException& e) {
    throw std::runtime_error(path + ": bag read failed (truncated?): " + e.what());
  }
  rep.finish();
  return report;
}

}  // namespace detail
}  // namespace crackscan::io
