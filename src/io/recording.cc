#include "io/recording.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "core/profile.h"
#include "io/detail.h"
#include "io/lidar_layout.h"
#include "io/recording_impl.h"

namespace crackscan::io {

namespace fs = std::filesystem;

namespace detail {

void Reporter::warn(const std::string& category, const std::string& message) {
  if (++counts_[category] <= limit_) report_->warnings.push_back(message);
}

void Reporter::finish() {
  for (const auto& [cat, n] : counts_)
    if (n > limit_)
      report_->warnings.push_back("... and " + std::to_string(n - limit_) + " more '" + cat +
                                  "' warnings");
  counts_.clear();
}

void StampOrderer::push(TimeNs stamp, Deliver deliver) {
  if (have_last_ && stamp <= last_) {
    ++*skipped_;
    if (stamp == last_)
      reporter_->warn(what_ + " duplicate", what_ + ": duplicate stamp " + formatStampSeconds9(stamp) +
                                                " dropped");
    else
      reporter_->warn(what_ + " late", what_ + ": stamp " + formatStampSeconds9(stamp) +
                                           " arrived after " + formatStampSeconds9(last_) +
                                           " was delivered (out of order by more than the reorder "
                                           "window); dropped");
    return;
  }
  if (heap_.empty() && !have_last_) max_stamp_ = stamp;
  if (stamp < max_stamp_ && !reversed_warned_) {
    reversed_warned_ = true;
    char back[32];
    std::snprintf(back, sizeof back, "%.3f", toSeconds(max_stamp_ - stamp));
    reporter_->warn(what_ + " order", what_ + ": stamps not monotonic (" + formatStampSeconds9(stamp) +
                                          " after " + formatStampSeconds9(max_stamp_) + ", " + back +
                                          " s back); sorted");
  }
  max_stamp_ = std::max(max_stamp_, stamp);
  heap_.push({stamp, seq_++, std::move(deliver)});
  // Stamps far apart (a corrupt recording) must not overflow the difference.
  TimeNs lag = 0;
  while (!heap_.empty() && (__builtin_sub_overflow(max_stamp_, heap_.top().stamp, &lag) || lag > window_)) popOne();
}

void StampOrderer::popOne() {
  Item it = heap_.top();
  heap_.pop();
  if (have_last_ && it.stamp == last_) {
    ++*skipped_;
    reporter_->warn(what_ + " duplicate", what_ + ": duplicate stamp " + formatStampSeconds9(it.stamp) +
                                              " dropped");
    return;
  }
  have_last_ = true;
  last_ = it.stamp;
  ++delivered_;
  it.deliver();
}

void StampOrderer::flush() {
  while (!heap_.empty()) popOne();
}

void flushInTimeOrder(std::initializer_list<StampOrderer*> orderers) {
  for (;;) {
    StampOrderer* next = nullptr;
    for (StampOrderer* o : orderers)
      if (!o->empty() && (!next || o->nextStamp() < next->nextStamp())) next = o;
    if (!next) return;
    next->deliverNext();
  }
}

std::string encodingFor(const cv::Mat& image, const std::string& requested, TimeNs stamp) {
  const int t = image.type();
  std::string enc = requested;
  if (enc.empty()) {
    if (t == CV_8UC1) enc = "mono8";
    else if (t == CV_8UC3) enc = "bgr8";
    else if (t == CV_16UC1) enc = "mono16";
    else if (t == CV_16UC3) enc = "bgr16";
  }
  const bool ok = ((enc == "mono8" || enc == "8UC1") && t == CV_8UC1) ||
                  ((enc == "bgr8" || enc == "rgb8" || enc == "8UC3") && t == CV_8UC3) ||
                  ((enc == "mono16" || enc == "16UC1") && t == CV_16UC1) ||
                  ((enc == "bgr16" || enc == "rgb16" || enc == "16UC3") && t == CV_16UC3);
  if (!ok)
    throw std::invalid_argument("image at stamp " + formatStampSeconds9(stamp) + ": cv::Mat type " +
                                std::to_string(t) + " (" + std::to_string(image.channels()) +
                                " channels) cannot be written as encoding '" + requested + "'");
  return enc;
}

void packImage(const cv::Mat& image, const std::string& encoding, std::vector<std::uint8_t>* data,
               std::uint32_t* step) {
  cv::Mat src;  // a fresh Mat: converting into a shallow copy would alter the caller's image
  if (encoding == "rgb8" || encoding == "rgb16") cv::cvtColor(image, src, cv::COLOR_BGR2RGB);
  else src = image;
  const std::size_t row = src.cols * src.elemSize();
  *step = static_cast<std::uint32_t>(row);
  data->resize(row * src.rows);
  if (src.isContinuous()) {
    std::memcpy(data->data(), src.data, data->size());
  } else {
    for (int r = 0; r < src.rows; ++r) std::memcpy(data->data() + r * row, src.ptr(r), row);
  }
}

cv::Mat unpackImage(const std::string& encoding, std::uint32_t width, std::uint32_t height,
                    std::uint32_t step, bool big_endian, const std::uint8_t* data, std::size_t size,
                    std::string* why) {
  int type = -1;
  bool rgb = false, drop_alpha = false;
  if (encoding == "mono8" || encoding == "8UC1") type = CV_8UC1;
  else if (encoding == "bgr8" || encoding == "8UC3") type = CV_8UC3;
  else if (encoding == "rgb8") type = CV_8UC3, rgb = true;
  else if (encoding == "bgra8") type = CV_8UC4, drop_alpha = true;
  else if (encoding == "rgba8") type = CV_8UC4, drop_alpha = true, rgb = true;
  else if (encoding == "mono16" || encoding == "16UC1") type = CV_16UC1;
  else if (encoding == "bgr16" || encoding == "16UC3") type = CV_16UC3;
  else if (encoding == "rgb16") type = CV_16UC3, rgb = true;
  if (type < 0) {
    *why = "unsupported encoding '" + encoding + "'";
    return {};
  }
  const std::size_t row = static_cast<std::size_t>(width) * CV_ELEM_SIZE(type);
  if (width == 0 || height == 0 || step < row || size < static_cast<std::size_t>(step) * height) {
    *why = "image data inconsistent with " + std::to_string(width) + "x" + std::to_string(height) +
           " " + encoding + " (step " + std::to_string(step) + ", " + std::to_string(size) + " bytes)";
    return {};
  }
  cv::Mat wrapped(static_cast<int>(height), static_cast<int>(width), type,
                  const_cast<std::uint8_t*>(data), step);
  cv::Mat out = wrapped.clone();
  if (big_endian && CV_ELEM_SIZE1(type) == 2) {
    for (int r = 0; r < out.rows; ++r) {
      auto* p = out.ptr<std::uint16_t>(r);
      for (int i = 0; i < out.cols * out.channels(); ++i) p[i] = static_cast<std::uint16_t>((p[i] >> 8) | (p[i] << 8));
    }
  }
  if (drop_alpha) cv::cvtColor(out, out, rgb ? cv::COLOR_RGBA2BGR : cv::COLOR_BGRA2BGR);
  else if (rgb) cv::cvtColor(out, out, cv::COLOR_RGB2BGR);
  return out;
}

std::string imageExtension(const std::string& format) {
  const std::string f = lower(format);
  if (f == "jpg" || f == "jpeg" || f == ".jpg") return ".jpg";
  if (f == "png" || f == ".png") return ".png";
  throw std::invalid_argument("image_format '" + format + "': expected jpg or png");
}

std::vector<std::uint8_t> compressImage(const cv::Mat& image, const std::string& ext, int jpeg_quality,
                                        TimeNs stamp) {
  if (ext == ".jpg" && image.depth() != CV_8U)
    throw std::invalid_argument("image at stamp " + formatStampSeconds9(stamp) +
                                ": 16-bit images cannot be stored as JPEG; use image_format png");
  std::vector<std::uint8_t> buf;
  std::vector<int> params;
  if (ext == ".jpg") params = {cv::IMWRITE_JPEG_QUALITY, jpeg_quality};
  else params = {cv::IMWRITE_PNG_COMPRESSION, 1};  // fast; PNG is lossless at any level
  if (!cv::imencode(ext, image, buf, params))
    throw std::runtime_error("image at stamp " + formatStampSeconds9(stamp) + ": OpenCV cannot encode " + ext);
  return buf;
}

void reportScan(Reporter* reporter, const std::string& source, const LidarScan& scan,
                const DecodeStats& stats) {
  reporter->report().dropped_nan_points += stats.dropped_nan;
  const std::string at = source + ": scan at " + formatStampSeconds9(scan.stamp);
  if (stats.dropped_nan > 0)
    reporter->warn(source + " nan", at + ": dropped " + std::to_string(stats.dropped_nan) +
                                        " points with non-finite position or time");
  if (scan.points.empty())
    reporter->warn(source + " empty", at + ": no points (an empty sweep; the odometry predicts over it with the IMU)");
  if (stats.time_kind == PointTimeKind::kNone)
    reporter->warn(source + " no time", at + ": no per-point time field (timestamp, time or t); "
                                             "has_point_times = false, motion cannot be undistorted");
  if (stats.offsets_beyond_1s > 0)
    reporter->warn(source + " time range",
                   at + ": " + std::to_string(stats.offsets_beyond_1s) + " points have |time - stamp| > 1 s "
                   "in field '" + stats.time_field + "' (wrong time convention?)");
}

cv::Mat decodeCompressed(const std::uint8_t* data, std::size_t size, std::string* why) {
  ScopedStep step("read/decode image");
  const bool jpeg = size >= 2 && data[0] == 0xFF && data[1] == 0xD8;
  if (jpeg) {
    std::size_t n = size;
    while (n > 2 && data[n - 1] == 0) --n;  // some writers pad
    if (n < 4 || data[n - 2] != 0xFF || data[n - 1] != 0xD9) {
      *why = "JPEG data cut off (no end-of-image marker, " + std::to_string(size) + " bytes)";
      return {};
    }
  }
  cv::Mat m;
  try {
    m = cv::imdecode(cv::Mat(1, static_cast<int>(size), CV_8UC1, const_cast<std::uint8_t*>(data)), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    m.release();
  }
  if (m.empty()) {
    *why = std::string("cannot decode ") + (jpeg ? "JPEG" : size >= 4 && data[1] == 'P' ? "PNG" : "image") + " data (" +
           std::to_string(size) + " bytes)";
    return {};
  }
  if (m.channels() == 4) cv::cvtColor(m, m, cv::COLOR_BGRA2BGR);
  return m;
}

void finishImu(ImuSample* s, const ReadOptions& options) {
  if (options.imu_acc_in_g) s->acc *= kStandardGravity;
  const double n = s->orientation.norm();
  if (!(n > 1e-6) || !std::isfinite(n)) s->orientation = Quat::Identity();
  else s->orientation.coeffs() /= n;
}

void checkRosStamp(TimeNs t, const std::string& what) {
  if (t < 0 || t / kNsPerSecond > 0xffffffffLL)
    throw std::invalid_argument(what + ": stamp " + formatStampSeconds9(t) +
                                " is outside ROS time (0 .. 2^32 s)");
}

}  // namespace detail

ReadReport streamRecording(const std::string& path, const RecordingHandlers& handlers,
                           const ReadOptions& options) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return detail::streamFolder(path, handlers, options);
  if (!fs::exists(path, ec)) throw std::runtime_error(path + ": no such file or directory");
  return detail::streamBag(path, handlers, options, 2 * kNsPerSecond);
}

Recording readRecording(const std::string& path, const ReadOptions& options) {
  Recording rec;
  RecordingHandlers h;
  h.on_scan = [&](const LidarScan& s) { rec.scans.push_back(s); };
  h.on_imu = [&](const ImuSample& s) { rec.imu.push_back(s); };
  h.on_image = [&](const ImageFrame& f) { rec.images.push_back(f); };
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    rec.report = detail::streamFolder(path, h, options);
  } else {
    if (!fs::exists(path, ec)) throw std::runtime_error(path + ": no such file or directory");
    // In memory there is no reason to bound the reordering: sort everything.
    rec.report = detail::streamBag(path, h, options, std::numeric_limits<TimeNs>::max() / 4);
  }
  return rec;
}

}  // namespace crackscan::io
