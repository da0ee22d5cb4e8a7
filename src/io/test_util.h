#pragma once
// Test helpers for io tests: a per-test temporary directory and synthetic sensor data.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <random>
#include <string>

#include "core/sensor_data.h"

namespace crackscan::io::testing {

/// A fresh directory under the system temp dir, removed at destruction.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string("crackscan_io_") + std::to_string(::getpid()) + "_" +
                       (info ? std::string(info->test_suite_name()) + "_" + info->name() : "x");
    for (char& c : name)
      if (c == '/') c = '_';
    path_ = std::filesystem::temp_directory_path() / name;
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }
  std::string str() const { return path_.string(); }

 private:
  std::filesystem::path path_;
};

constexpr TimeNs kT0 = 1'700'000'000LL * kNsPerSecond + 123'456'000;  ///< an epoch stamp (us-aligned)

inline LidarScan makeScan(TimeNs stamp, int n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-20.f, 20.f);
  LidarScan s;
  s.stamp = stamp;
  for (int i = 0; i < n; ++i) {
    LidarPoint p;
    p.x = u(rng);
    p.y = u(rng);
    p.z = u(rng);
    p.intensity = static_cast<float>(i % 256);
    p.time_offset = 0.1f * static_cast<float>(i) / static_cast<float>(n);  // [0, 0.1) s sweep
    p.ring = static_cast<std::uint16_t>(i % 32);
    s.points.push_back(p);
  }
  return s;
}

inline ImuSample makeImu(TimeNs t, int i) {
  ImuSample s;
  s.t = t;
  s.gyro = Vec3(0.01 * i, -0.02, 0.3 + 1e-3 * i);
  s.acc = Vec3(0.1, -0.2 * i, 9.81);
  s.orientation = Quat(Eigen::AngleAxisd(0.01 * i, Vec3(0, 0, 1)));
  return s;
}

inline cv::Mat makeImage(int type, int w, int h, std::uint32_t seed) {
  cv::Mat m(h, w, type);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, 0, CV_MAT_DEPTH(type) == CV_16U ? 65535 : 255);
  return m;
}

/// A smooth image (JPEG-friendly) for lossy round trips.
inline cv::Mat makeSmoothImage(int w, int h) {
  cv::Mat m(h, w, CV_8UC3);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c)
      m.at<cv::Vec3b>(r, c) = cv::Vec3b(static_cast<uchar>(c * 255 / w), static_cast<uchar>(r * 255 / h), 128);
  return m;
}

inline bool sameImage(const cv::Mat& a, const cv::Mat& b) {
  return a.type() == b.type() && a.size() == b.size() && cv::norm(a, b, cv::NORM_INF) == 0;
}

}  // namespace crackscan::io::testing
