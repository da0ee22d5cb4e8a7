#pragma once
// Internal: pieces shared by the bag and folder readers/writers. Not part of the io API.
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <map>
#include <queue>
#include <string>
#include <vector>

#include "core/sensor_data.h"
#include "io/recording.h"

namespace crackscan::io::detail {

constexpr double kStandardGravity = 9.80665;  ///< [m/s^2] (CGPM 1901)

/// Collects warnings into a ReadReport, keeping the first few per category verbatim and
/// summarising the rest, so a bag with 10^5 bad messages gives a readable report.
class Reporter {
 public:
  explicit Reporter(ReadReport* report, std::size_t per_category = 10)
      : report_(report), limit_(per_category) {}
  void warn(const std::string& category, const std::string& message);
  /// Appends "... N more" lines; call once at the end.
  void finish();
  ReadReport& report() { return *report_; }

 private:
  ReadReport* report_;
  std::size_t limit_;
  std::map<std::string, std::size_t> counts_;
};

/// Delivers items of one kind in stamp order although they arrive roughly ordered (bag time),
/// holding at most `window` of stamps; exact duplicates of a delivered stamp are dropped, and
/// items older than the last delivered one (late by more than the window) are dropped too.
/// Each drop is counted in *skipped and reported with its stamp.
class StampOrderer {
 public:
  using Deliver = std::function<void()>;
  StampOrderer(std::string what, TimeNs window, std::size_t* skipped, Reporter* reporter)
      : what_(std::move(what)), window_(window), skipped_(skipped), reporter_(reporter) {}
  void push(TimeNs stamp, Deliver deliver);
  void flush();
  std::size_t delivered() const { return delivered_; }
  bool empty() const { return heap_.empty(); }
  TimeNs nextStamp() const { return heap_.top().stamp; }  ///< only when !empty()
  void deliverNext() { popOne(); }

 private:
  struct Item {
    TimeNs stamp;
    std::uint64_t seq;
    Deliver deliver;
    bool operator>(const Item& o) const { return stamp != o.stamp ? stamp > o.stamp : seq > o.seq; }
  };
  void popOne();
  std::string what_;
  TimeNs window_;
  std::size_t* skipped_;
  Reporter* reporter_;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> heap_;
  std::uint64_t seq_ = 0;
  TimeNs max_stamp_ = 0;
  bool have_last_ = false;
  TimeNs last_ = 0;
  bool reversed_warned_ = false;
  std::size_t delivered_ = 0;
};

/// Flushes several orderers together, in the time order of their items (a folder recording's
/// kinds are read one after the other; the odometry's camera aid needs the images among the scans).
void flushInTimeOrder(std::initializer_list<StampOrderer*> orderers);

/// ROS image encodings (sensor_msgs/image_encodings.h names).
/// cv::Mat type -> encoding ("" = auto: mono8, bgr8, mono16, bgr16). Throws naming the stamp
/// when the Mat's type cannot be stored with the requested encoding.
std::string encodingFor(const cv::Mat& image, const std::string& requested, TimeNs stamp);
/// Packs an image into the bytes of `encoding` (converting BGR->RGB where needed).
void packImage(const cv::Mat& image, const std::string& encoding, std::vector<std::uint8_t>* data,
               std::uint32_t* step);
/// Decodes raw image bytes; returns an empty Mat and sets *why for unknown encodings or sizes.
cv::Mat unpackImage(const std::string& encoding, std::uint32_t width, std::uint32_t height,
                    std::uint32_t step, bool big_endian, const std::uint8_t* data, std::size_t size,
                    std::string* why);

/// "jpg"/"jpeg" -> ".jpg", "png" -> ".png"; throws for others.
std::string imageExtension(const std::string& format);
/// Compresses with OpenCV; throws naming the stamp when the format cannot hold the image
/// (16-bit into JPEG).
std::vector<std::uint8_t> compressImage(const cv::Mat& image, const std::string& ext, int jpeg_quality,
                                        TimeNs stamp);

/// Header/camera stamp rules for ROS time (uint32 sec, nsec): throws for negative stamps.
void checkRosStamp(TimeNs t, const std::string& what);

struct DecodeStats;
/// Books a decoded scan's NaN count and time-convention warnings; `source` names topic or file.
void reportScan(Reporter* reporter, const std::string& source, const LidarScan& scan,
                const DecodeStats& stats);
/// Decodes JPEG/PNG bytes (colour to BGR, alpha dropped); empty and *why set when they cannot be
/// decoded, or when a JPEG lacks its end-of-image marker: libjpeg decodes a cut-off JPEG without
/// error and fills the missing rows with grey, which would pass for a valid image.
cv::Mat decodeCompressed(const std::uint8_t* data, std::size_t size, std::string* why);
/// Applies ReadOptions::imu_acc_in_g and replaces an all-zero/invalid orientation by identity.
void finishImu(ImuSample* s, const ReadOptions& options);

/// Streaming readers (bag.cc, folder.cc); they deliver each kind in stamp order through orderers.
ReadReport streamBag(const std::string& path, const RecordingHandlers& handlers,
                     const ReadOptions& options, TimeNs reorder_window);
ReadReport streamFolder(const std::string& dir, const RecordingHandlers& handlers,
                        const ReadOptions& options);

}  // namespace crackscan::io::detail
