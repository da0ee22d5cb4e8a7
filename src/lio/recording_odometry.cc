#include "lio/recording_odometry.h"

#include <stdexcept>

#include "lio/trajectory_map.h"

namespace crackscan::lio {

RecordingOdometry runRecordingOdometry(const std::string& recording, const Pose& T_imu_lidar,
                                       const RecordingOdometryOptions& o, const ProgressCallback& progress) {
  o.lio.check();
  io::ReadOptions ro;
  ro.read_images = false;
  ro.imu_acc_in_g = o.imu_acc_in_g;
  const io::Recording rec = io::readRecording(recording, ro);
  RecordingOdometry r;
  r.read = rec.report;
  r.handed_in = !o.trajectory.empty();
  if (rec.scans.empty()) throw std::runtime_error(recording + ": no LiDAR scans (topic " + ro.topics.lidar + ")");
  if (!r.handed_in && rec.imu.empty())
    throw std::runtime_error(recording + ": no IMU samples (topic " + ro.topics.imu + "); the odometry needs them");
  r.odometry = r.handed_in ? mapWithTrajectory(rec.scans, o.trajectory, T_imu_lidar, o.lio, progress)
                           : runOdometry(rec.scans, rec.imu, T_imu_lidar, o.lio, progress);
  return r;
}

}  // namespace crackscan::lio
