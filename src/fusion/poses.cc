#include "fusion/poses.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "fusion/visibility.h"

namespace crackscan::fusion {

std::string toString(TrajectoryFrame f) { return f == TrajectoryFrame::kImu ? "imu" : "camera"; }

TrajectoryFrame trajectoryFrameFromString(const std::string& s) {
  if (s == "imu") return TrajectoryFrame::kImu;
  if (s == "camera") return TrajectoryFrame::kCamera;
  throw std::invalid_argument("trajectory frame '" + s + "': expected 'imu' or 'camera'");
}

TimeNs trajectoryTimeOfImage(TrajectoryFrame frame, const Calibration& calib, TimeNs t_image) {
  if (frame == TrajectoryFrame::kCamera) return t_image;
  return t_image + fromSeconds(calib.camera_time_offset);  // Kalibr: t_imu = t_cam + offset
}

std::optional<Pose> cameraPoseAtImage(const Trajectory& trajectory, TrajectoryFrame frame, const Calibration& calib,
                                      TimeNs t_image) {
  const auto T = trajectory.tryAt(trajectoryTimeOfImage(frame, calib, t_image));
  if (!T) return std::nullopt;
  if (frame == TrajectoryFrame::kCamera) return *T;
  return Pose(*T * calib.T_imu_camera());  // T_world_camera = T_world_imu T_imu_lidar T_lidar_camera
}

KeyframeSelector::KeyframeSelector(const std::vector<Eigen::Vector3f>& cloud, const CameraModel& camera,
                                   const KeyframeOptions& options, const FusionOptions& frustum)
    : camera_(camera), opt_(options), frustum_(frustum) {
  opt_.check();
  const std::size_t stride = std::max<std::size_t>(1, cloud.size() / std::max<std::size_t>(1, opt_.overlap_samples));
  for (std::size_t i = 0; i < cloud.size(); i += stride) samples_.push_back(cloud[i]);
}

std::vector<std::uint8_t> KeyframeSelector::inFrustum(const Pose& T_world_camera) const {
  std::vector<std::uint8_t> in(samples_.size(), 0);
  const FrustumPoints fp = frustumCull(samples_, T_world_camera, camera_, frustum_);
  for (auto i : fp.index) in[i] = 1;
  return in;
}

KeyframeDecision KeyframeSelector::consider(const Pose& T_world_camera) {
  KeyframeDecision d;
  std::vector<std::uint8_t> in = inFrustum(T_world_camera);
  const std::size_t n_in = static_cast<std::size_t>(std::count(in.begin(), in.end(), 1));
  if (!samples_.empty() && n_in == 0) {
    d.reason = "no-points";
    return d;
  }
  if (!opt_.enabled || !have_last_) {
    d.keyframe = true;
    d.reason = have_last_ ? "all" : "first";
  } else {
    const Pose delta = last_.inverse() * T_world_camera;
    d.translation_m = delta.translation().norm();
    d.rotation_deg = logSO3(delta.linear()).norm() * 180.0 / M_PI;
    std::size_t both = 0;
    for (std::size_t i = 0; i < in.size(); ++i) both += (in[i] && last_in_[i]) ? 1 : 0;
    d.overlap = n_in > 0 ? static_cast<double>(both) / static_cast<double>(n_in) : 0.0;
    if (d.translation_m >= opt_.min_translation_m) {
      d.keyframe = true;
      d.reason = "translation";
    } else if (d.rotation_deg >= opt_.min_rotation_deg) {
      d.keyframe = true;
      d.reason = "rotation";
    } else if (d.overlap < opt_.min_overlap) {
      d.keyframe = true;
      d.reason = "overlap";
    } else {
      d.reason = "near-duplicate";
    }
  }
  if (d.keyframe) {
    have_last_ = true;
    last_ = T_world_camera;
    last_in_ = std::move(in);
  }
  return d;
}

}  // namespace crackscan::fusion
