#pragma once
// Plain sensor-data records shared by io, sim and the stages. No framework types here except
// cv::Mat for images.
#include <opencv2/core.hpp>
#include <cstdint>
#include <string>
#include <vector>

#include "core/pose.h"

namespace crackscan {

/// One LiDAR return in the LiDAR frame.
struct LidarPoint {
  float x = 0, y = 0, z = 0;  ///< [m] LiDAR frame
  float intensity = 0;        ///< sensor units (0-255 for Hesai)
  float time_offset = 0;      ///< [s] relative to the scan's header stamp (may be negative)
  std::uint16_t ring = 0;     ///< laser channel
};

/// One sweep. `stamp` is the header stamp; a point's absolute time is stamp + time_offset.
struct LidarScan {
  TimeNs stamp = 0;
  std::vector<LidarPoint> points;
  bool has_point_times = true;  ///< false when the source layout had no per-point time
};

/// One IMU sample in the IMU frame (SI units; accelerometers reporting in g are converted by io).
struct ImuSample {
  TimeNs t = 0;
  Vec3 gyro = Vec3::Zero();  ///< [rad/s]
  Vec3 acc = Vec3::Zero();   ///< [m/s^2] specific force
  Quat orientation = Quat::Identity();  ///< as reported (optional; identity if unknown)
};

/// One camera image in the camera's time base (before the camera-to-IMU offset is applied).
struct ImageFrame {
  TimeNs stamp = 0;
  cv::Mat image;  ///< 8UC1, 8UC3 (BGR) or 16UC1/16UC3
};

}  // namespace crackscan
