#pragma once
// A recording: LiDAR scans, IMU samples and camera images, read from a ROS1 bag or from the
// reference extractor's folder layout, fully in memory or streamed.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/sensor_data.h"

namespace crackscan::io {

struct RecordingTopics {
  std::string lidar = "/Pandar/XT32_M2X/pandar";
  std::string imu = "/wit/imu";
  std::string image = "/hikrobot_camera/rgb";  ///< sensor_msgs/Image or, with "/compressed", CompressedImage
  std::string camera_info = "/hikrobot_camera/camera_info";
};

struct ReadOptions {
  RecordingTopics topics;
  bool read_images = true;
  /// With read_images: a recording without an image topic (or images/ folder) is read without
  /// images instead of refused (the odometry's camera aid uses them where they exist).
  bool images_optional = false;
  bool imu_acc_in_g = false;  ///< multiply accelerations by 9.80665
  /// Point time fields tried in order: Hesai "timestamp" (absolute s), Velodyne "time" (rel. s),
  /// Ouster "t" (rel. ns). See docs/formats.md.
};

/// What was skipped or repaired while reading; every entry names topic/file and stamp.
struct ReadReport {
  std::size_t scans = 0, imu_samples = 0, images = 0;
  std::size_t skipped_scans = 0, skipped_imu = 0, skipped_images = 0;
  std::size_t dropped_nan_points = 0;
  std::vector<std::string> warnings;
};

struct Recording {
  std::vector<LidarScan> scans;     ///< sorted by stamp
  std::vector<ImuSample> imu;       ///< sorted by t, duplicates removed
  std::vector<ImageFrame> images;   ///< sorted by stamp
  ReadReport report;
};

/// Reads a .bag file or a folder (lidar/ imu.csv images/) chosen by what `path` is.
/// Throws std::runtime_error for a missing file, a missing topic (naming it and listing those
/// present) or a truncated/unreadable bag.
Recording readRecording(const std::string& path, const ReadOptions& options = {});

struct WriteOptions {
  RecordingTopics topics;
  bool compress_images = false;  ///< CompressedImage (jpeg) instead of raw Image
  std::string image_format = "jpg";  ///< for compressed images and the folder layout
  enum class LidarLayout { kHesai, kVelodyne, kOuster } lidar_layout = LidarLayout::kHesai;
  /// Raw sensor_msgs/Image encoding: "" = from the cv::Mat type (mono8, bgr8, mono16, bgr16);
  /// or rgb8, rgb16, 16UC1 (the Mat stays BGR; io swaps channels). See docs/formats.md.
  std::string image_encoding;
  int jpeg_quality = 95;  ///< [0-100] for JPEG (CompressedImage and folder images)
  std::string lidar_frame = "lidar", imu_frame = "imu", camera_frame = "camera";  ///< header.frame_id
  /// Bags: record (receive) time = the latest header stamp written so far instead of the message's
  /// own stamp, like a recorder whose clock runs on while a sensor's stamps go back (tests of
  /// out-of-order stamps and clock jumps; readers use header stamps either way).
  bool monotonic_record_time = false;
};

/// Streaming writer (the simulator writes minutes of 12 MP images without holding them).
/// Output appears atomically at close(): it is written under a temporary name, then renamed.
class RecordingWriter {
 public:
  virtual ~RecordingWriter() = default;
  virtual void write(const LidarScan& scan) = 0;
  virtual void write(const ImuSample& sample) = 0;
  virtual void write(const ImageFrame& frame) = 0;
  virtual void close() = 0;  ///< finishes the file(s); a writer destroyed unclosed leaves nothing
};
std::unique_ptr<RecordingWriter> openBagWriter(const std::string& path, const WriteOptions& options = {});
std::unique_ptr<RecordingWriter> openFolderWriter(const std::string& dir, const WriteOptions& options = {});

/// Streaming reader: calls the handlers in time order per kind (images decoded one at a time).
/// Returns the report; bad items are skipped and counted, never fatal unless the whole source is bad.
/// Bags are reordered within a 2 s window of header stamps; an item later than that is dropped
/// and counted (readRecording sorts without a window). Kinds are interleaved roughly by time.
/// A kind whose handler is empty is not read at all (its counts in the report stay 0).
struct RecordingHandlers {
  std::function<void(const LidarScan&)> on_scan;
  std::function<void(const ImuSample&)> on_imu;
  std::function<void(const ImageFrame&)> on_image;
};
ReadReport streamRecording(const std::string& path, const RecordingHandlers& handlers,
                           const ReadOptions& options = {});

/// Writes a ROS1 bag (uncompressed chunks), atomically.
void writeBag(const std::string& path, const Recording& recording, const WriteOptions& options = {});
/// Writes the reference extractor's folder layout: images/<stamp s, 6 decimals>.<ext>,
/// lidar/<stamp ns>.pcd (binary), imu.csv with the extractor's columns.
void writeFolder(const std::string& dir, const Recording& recording, const WriteOptions& options = {});

}  // namespace crackscan::io
