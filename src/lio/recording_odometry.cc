#include "lio/recording_odometry.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/profile.h"
#include "lio/trajectory_map.h"

namespace crackscan::lio {
namespace {

/// Adds the counts and warnings of one reading pass (each pass reads other kinds).
void mergeReport(io::ReadReport& into, const io::ReadReport& pass) {
  into.scans += pass.scans;
  into.imu_samples += pass.imu_samples;
  into.images += pass.images;
  into.skipped_scans += pass.skipped_scans;
  into.skipped_imu += pass.skipped_imu;
  into.skipped_images += pass.skipped_images;
  into.dropped_nan_points += pass.dropped_nan_points;
  for (const auto& w : pass.warnings)
    if (std::find(into.warnings.begin(), into.warnings.end(), w) == into.warnings.end()) into.warnings.push_back(w);
}

/// Progress in scans for a stream whose length is known only in time: the span [t0, t1] of the
/// IMU (or the handed-in trajectory) divided by the scan period seen so far.
class ScanProgress {
 public:
  ScanProgress(const ProgressCallback& cb, TimeNs t0, TimeNs t1) : cb_(cb), t0_(t0), t1_(t1) {}
  void scan(TimeNs stamp, std::size_t done) {
    if (!cb_) return;
    if (done == 1) first_ = stamp;
    // The scan period seen so far (10 Hz until two scans have come).
    const double period = done > 1 && stamp > first_ ? toSeconds(stamp - first_) / static_cast<double>(done - 1) : 0.1;
    const std::size_t total =
        std::max(done, t1_ > t0_ ? static_cast<std::size_t>(std::lround(toSeconds(t1_ - t0_) / period)) : done);
    cb_(done, total);
  }
  void finish(std::size_t done) const {
    if (cb_) cb_(done, done);
  }

 private:
  const ProgressCallback& cb_;
  TimeNs t0_, t1_, first_ = 0;
};

}  // namespace

RecordingOdometry runRecordingOdometry(const std::string& recording, const Pose& T_imu_lidar,
                                       const RecordingOdometryOptions& o, const ProgressCallback& progress) {
  o.lio.check();
  io::ReadOptions ro;
  ro.read_images = false;
  ro.imu_acc_in_g = o.imu_acc_in_g;
  RecordingOdometry r;
  r.handed_in = !o.trajectory.empty();

  // Pass 1: the IMU, all of it (about 1 MB a minute), so that the initialisation looks for the
  // longest still interval over the same samples as a batch run.
  std::vector<ImuSample> imu;
  if (!r.handed_in) {
    ScopedStep step("odometry/read IMU");
    io::RecordingHandlers h;
    h.on_imu = [&](const ImuSample& s) { imu.push_back(s); };
    mergeReport(r.read, io::streamRecording(recording, h, ro));
  }
  // Pass 2: the scans one at a time through the filter (or the handed-in trajectory); only the
  // filter's state and, without a dense sink, the dense points are held.
  std::size_t scans = 0;
  io::RecordingHandlers h;
  if (!r.handed_in && imu.empty()) {
    h.on_scan = [&](const LidarScan&) { ++scans; };  // only to name the right missing input
    mergeReport(r.read, io::streamRecording(recording, h, ro));
    if (scans == 0) throw std::runtime_error(recording + ": no LiDAR scans (topic " + ro.topics.lidar + ")");
    throw std::runtime_error(recording + ": no IMU samples (topic " + ro.topics.imu + "); the odometry needs them");
  }
  const TimeNs t0 = r.handed_in ? o.trajectory.startTime() : imu.front().t;
  const TimeNs t1 = r.handed_in ? o.trajectory.endTime() : imu.back().t;
  ScanProgress bar(progress, t0, t1);
  ScopedStep step("odometry/read scans + filter");
  auto streamScans = [&](auto& run) {
    h.on_scan = [&](const LidarScan& s) {
      run.addScan(s);
      bar.scan(s.stamp, ++scans);
    };
    mergeReport(r.read, io::streamRecording(recording, h, ro));
    if (scans == 0) throw std::runtime_error(recording + ": no LiDAR scans (topic " + ro.topics.lidar + ")");
    r.odometry = run.finish();
  };
  if (r.handed_in) {
    TrajectoryMapRun run(o.trajectory, T_imu_lidar, o.lio, o.dense_sink);
    streamScans(run);
  } else {
    // With smoothing, the map is built afterwards with OdometryResult::map_trajectory (a third
    // pass over the file): the points streamed by the filter would miss the smoothing.
    const bool map_after = o.lio.smooth && o.lio.keep_dense_points;
    LioOptions filter_options = o.lio;
    if (map_after) filter_options.keep_dense_points = false;
    OdometryRun run(filter_options, T_imu_lidar, map_after ? DenseSink{} : o.dense_sink);
    if (o.camera && o.lio.visual_aid) {
      run.setCamera(o.camera->camera, o.camera->T_imu_camera(), o.camera->camera_time_offset);
      ro.read_images = true;
      ro.images_optional = true;  // a LiDAR-IMU recording runs without the aid
      h.on_image = [&](const ImageFrame& f) { run.addImage(f); };
    }
    for (const auto& s : imu) run.addImu(s);
    imu = {};
    streamScans(run);
    if (map_after && !r.odometry.map_trajectory.empty()) {
      ScopedStep map_step("odometry/map with the smoothed trajectory");
      TrajectoryMapRun mapper(r.odometry.map_trajectory, run.T_imu_lidar(), o.lio, o.dense_sink);
      h.on_image = nullptr;
      ro.read_images = false;
      h.on_scan = [&](const LidarScan& s) { mapper.addScan(s); };
      mergeReport(r.read, io::streamRecording(recording, h, ro));
      OdometryResult mapped = mapper.finish();
      r.odometry.dense = std::move(mapped.dense);
      r.odometry.dense_scan = std::move(mapped.dense_scan);
    }
  }
  bar.finish(scans);
  return r;
}

}  // namespace crackscan::lio
