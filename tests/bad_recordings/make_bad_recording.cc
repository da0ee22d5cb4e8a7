// Derives one bad recording of the catalogue (docs/results/reliability.md) from a good one:
//
//   bad_recording_make CASE IN.bag OUT
//
// IN is read whole (io::readRecording), changed as CASE says, and written to OUT (a bag, unless
// CASE says folder) in the order CASE gives; record (receive) time stays monotonic where header
// stamps go back, as with a real recorder. Byte-level cases (truncation, a missing index) are in
// run_catalogue.sh, except `no-index`, which needs the bag header's index_pos. `repeat-N` writes
// the recording N times back to back (a large bag for the memory limit).
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iostream>
#include <iterator>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "io/recording.h"

namespace {

using namespace crackscan;

constexpr TimeNs kSecond = 1000000000;

/// What is written, in write order.
struct Item {
  enum Kind { kScan, kImu, kImage } kind;
  std::size_t index;  ///< into the recording's vector of that kind
};

/// The good recording's items interleaved by stamp (as a recorder would write them).
std::vector<Item> byTime(const io::Recording& r) {
  std::vector<std::pair<TimeNs, Item>> v;
  for (std::size_t i = 0; i < r.scans.size(); ++i) v.push_back({r.scans[i].stamp, {Item::kScan, i}});
  for (std::size_t i = 0; i < r.imu.size(); ++i) v.push_back({r.imu[i].t, {Item::kImu, i}});
  for (std::size_t i = 0; i < r.images.size(); ++i) v.push_back({r.images[i].stamp, {Item::kImage, i}});
  std::stable_sort(v.begin(), v.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<Item> out;
  for (const auto& p : v) out.push_back(p.second);
  return out;
}

void write(io::RecordingWriter& w, const io::Recording& r, const std::vector<Item>& order) {
  for (const Item& it : order) {
    if (it.kind == Item::kScan) w.write(r.scans[it.index]);
    else if (it.kind == Item::kImu) w.write(r.imu[it.index]);
    else w.write(r.images[it.index]);
  }
  w.close();
}

TimeNs middle(const io::Recording& r) { return (r.scans.front().stamp + r.scans.back().stamp) / 2; }

/// Shifts every stamp at or after `from` by `dt` (a clock jump of all sensors).
void shiftFrom(io::Recording* r, TimeNs from, TimeNs dt) {
  for (auto& s : r->scans)
    if (s.stamp >= from) s.stamp += dt;
  for (auto& s : r->imu)
    if (s.t >= from) s.t += dt;
  for (auto& f : r->images)
    if (f.stamp >= from) f.stamp += dt;
}

/// A bag without its index, as left by a recorder that was killed: cut at index_pos and mark it
/// unindexed (index_pos = 0 in the bag header).
void removeIndex(const std::string& in, const std::string& out) {
  std::ifstream f(in, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const std::string key = "index_pos=";
  const auto at = bytes.find(key);
  if (at == std::string::npos || at > 4096) throw std::runtime_error(in + ": no index_pos in the bag header");
  std::uint64_t pos = 0;
  std::memcpy(&pos, bytes.data() + at + key.size(), 8);
  if (pos == 0 || pos > bytes.size()) throw std::runtime_error(in + ": bag has no index to remove");
  bytes.resize(pos);
  std::memset(bytes.data() + at + key.size(), 0, 8);
  std::ofstream o(out, std::ios::binary | std::ios::trunc);
  o.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!o) throw std::runtime_error(out + ": write failed");
}

int run(const std::string& kase, const std::string& in, const std::string& out) {
  if (kase == "no-index") {
    removeIndex(in, out);
    return 0;
  }
  io::Recording r = io::readRecording(in);
  if (r.scans.size() < 20 || r.imu.size() < 100 || r.images.size() < 4)
    throw std::runtime_error(in + ": too short for the catalogue (20 scans, 100 IMU samples, 4 images)");
  io::WriteOptions wo;
  wo.monotonic_record_time = true;
  std::vector<Item> order;
  const TimeNs mid = middle(r);
  bool folder = false;

  if (kase == "copy") {
  } else if (kase == "lidar-topic") {
    wo.topics.lidar = "/velodyne_points";  // another driver's topic
  } else if (kase == "imu-wrong-type") {
    // sensor_msgs/Image on the IMU topic, the IMU elsewhere.
    wo.topics.imu = "/imu/data";
    wo.topics.image = "/wit/imu";
  } else if (kase == "no-imu") {
    r.imu.clear();
  } else if (kase == "no-images") {
    r.images.clear();
  } else if (kase == "no-lidar") {
    r.scans.clear();
  } else if (kase == "empty") {
    r.scans.clear(), r.imu.clear(), r.images.clear();
  } else if (kase == "nan-points") {
    // Every second scan: 3 % NaN x, 1 % +Inf z, 1 % NaN point time.
    for (std::size_t k = 0; k < r.scans.size(); k += 2)
      for (std::size_t i = 0; i < r.scans[k].points.size(); ++i) {
        auto& p = r.scans[k].points[i];
        if (i % 100 < 3) p.x = std::numeric_limits<float>::quiet_NaN();
        else if (i % 100 == 3) p.z = std::numeric_limits<float>::infinity();
        else if (i % 100 == 4) p.time_offset = std::numeric_limits<float>::quiet_NaN();
      }
  } else if (kase == "zero-points") {
    // 10 % of the points of every scan at the origin (a driver's "no return").
    for (auto& s : r.scans)
      for (std::size_t i = 0; i < s.points.size(); i += 10) s.points[i].x = s.points[i].y = s.points[i].z = 0;
  } else if (kase == "empty-sweep") {
    const std::size_t k = r.scans.size() / 2;
    r.scans[k].points.clear();
  } else if (kase == "duplicate-stamps") {
    order = byTime(r);
    std::vector<Item> dup;
    std::size_t nscan = 0, nimu = 0, nimg = 0;
    for (const Item& it : order) {
      dup.push_back(it);
      const bool again = (it.kind == Item::kScan && nscan++ % 4 == 1) || (it.kind == Item::kImu && nimu++ % 7 == 3) ||
                         (it.kind == Item::kImage && nimg++ == 1);
      if (again) dup.push_back(it);
    }
    order = dup;
  } else if (kase == "out-of-order") {
    // Pairs of scans and of IMU samples swapped in receive order (every 5th scan, every 10th IMU).
    order = byTime(r);
    std::map<Item::Kind, std::vector<std::size_t>> pos;
    for (std::size_t i = 0; i < order.size(); ++i) pos[order[i].kind].push_back(i);
    for (std::size_t j = 1; j + 1 < pos[Item::kScan].size(); j += 5)
      std::swap(order[pos[Item::kScan][j]], order[pos[Item::kScan][j + 1]]);
    for (std::size_t j = 1; j + 1 < pos[Item::kImu].size(); j += 10)
      std::swap(order[pos[Item::kImu][j]], order[pos[Item::kImu][j + 1]]);
  } else if (kase == "jump-forward") {
    shiftFrom(&r, mid, 2 * kSecond);
  } else if (kase == "jump-backward") {
    // Written in the order recorded (receive time runs on) with the later stamps 2 s back.
    order = byTime(r);
    shiftFrom(&r, mid, -2 * kSecond);
  } else if (kase == "imu-gap") {
    // 0.5 s without IMU in the middle (and a short one of 50 ms after it).
    std::vector<ImuSample> kept;
    for (const auto& s : r.imu)
      if (!(s.t >= mid && s.t < mid + kSecond / 2) && !(s.t >= mid + 7 * kSecond / 10 && s.t < mid + 3 * kSecond / 4))
        kept.push_back(s);
    r.imu = kept;
  } else if (kase == "imu-in-g") {
    for (auto& s : r.imu) s.acc /= 9.80665;
  } else if (kase == "image-size") {
    // Another camera mode: 4:3 crop of the frame, not a scale of the calibration's size.
    for (auto& f : r.images) f.image = f.image(cv::Rect(0, 0, f.image.cols * 3 / 4, f.image.rows)).clone();
  } else if (kase == "image-half") {
    for (auto& f : r.images) cv::resize(f.image, f.image, cv::Size(f.image.cols / 2, f.image.rows / 2), 0, 0, cv::INTER_AREA);
  } else if (kase == "dropped-frames") {
    // Every second image of the second half missing.
    std::vector<ImageFrame> kept;
    for (std::size_t i = 0; i < r.images.size(); ++i)
      if (r.images[i].stamp < mid || i % 2 == 0) kept.push_back(r.images[i]);
    r.images = kept;
  } else if (kase == "jpeg" || kase == "png") {
    wo.compress_images = true;
    wo.image_format = kase == "jpeg" ? "jpg" : "png";
  } else if (kase == "folder" || kase == "folder-png") {
    folder = true;
    if (kase == "folder-png") wo.image_format = "png";
  } else if (kase.rfind("repeat-", 0) == 0) {
    // A long recording for the memory limit (docs/results/reliability.md): the good one N times
    // back to back, each copy 0.1 s after the last (the rig jumps back to the start each time).
    const int n = std::stoi(kase.substr(7));
    if (n < 1) throw std::invalid_argument("repeat-N: N must be >= 1");
    const TimeNs span = std::max(r.imu.back().t, r.scans.back().stamp) - std::min(r.imu.front().t, r.scans.front().stamp) +
                        kSecond / 10;
    const std::vector<Item> once = byTime(r);
    auto w = io::openBagWriter(out, wo);
    for (int k = 0; k < n; ++k) {
      for (const Item& it : once) {
        if (it.kind == Item::kScan) {
          LidarScan s = r.scans[it.index];
          s.stamp += k * span;
          w->write(s);
        } else if (it.kind == Item::kImu) {
          ImuSample s = r.imu[it.index];
          s.t += k * span;
          w->write(s);
        } else {
          ImageFrame f = r.images[it.index];
          f.stamp += k * span;
          w->write(f);
        }
      }
    }
    w->close();
    return 0;
  } else {
    std::cerr << "unknown case '" << kase << "'\n";
    return 2;
  }
  if (order.empty()) order = byTime(r);
  auto w = folder ? io::openFolderWriter(out, wo) : io::openBagWriter(out, wo);
  write(*w, r, order);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: bad_recording_make CASE IN.bag OUT\n";
    return 2;
  }
  try {
    return run(argv[1], argv[2], argv[3]);
  } catch (const std::exception& e) {
    std::cerr << "bad_recording_make: " << e.what() << "\n";
    return 1;
  }
}
