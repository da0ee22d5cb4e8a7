#pragma once
// Camera poses at image times and keyframe selection.
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/pose.h"
#include "fusion/options.h"

namespace crackscan::fusion {

/// What a trajectory file holds.
enum class TrajectoryFrame {
  kImu,     ///< T_world_imu in the IMU clock (odometry output, gt_body.tum)
  kCamera,  ///< T_world_camera in the camera clock (gt_camera.tum): no offset, no extrinsics
};
std::string toString(TrajectoryFrame f);
TrajectoryFrame trajectoryFrameFromString(const std::string& s);  ///< "imu" or "camera"

/// T_world_camera at an image stamp (camera clock): kImu interpolates T_world_imu (Slerp + linear)
/// at t_imu = t_image + camera_time_offset and applies T_imu_lidar * T_lidar_camera. nullopt when
/// the time lies outside the trajectory (the reference code crashed or used a wrong pose there).
std::optional<Pose> cameraPoseAtImage(const Trajectory& trajectory, TrajectoryFrame frame, const Calibration& calib,
                                      TimeNs t_image);

/// Time in the trajectory's clock at which cameraPoseAtImage samples it.
TimeNs trajectoryTimeOfImage(TrajectoryFrame frame, const Calibration& calib, TimeNs t_image);

struct KeyframeDecision {
  bool keyframe = false;
  std::string reason;      ///< "first", "translation", "rotation", "overlap", "no-points", "near-duplicate"
  double translation_m = 0;  ///< from the last keyframe
  double rotation_deg = 0;
  double overlap = 0;      ///< fraction of its frustum samples also in the last keyframe's frustum
};

/// Online keyframe selection over time-ordered images (decisions depend only on earlier
/// keyframes, so a recording can be streamed).
class KeyframeSelector {
 public:
  KeyframeSelector(const std::vector<Eigen::Vector3f>& cloud, const CameraModel& camera, const KeyframeOptions& options,
                   const FusionOptions& frustum);
  /// Decides and, for a keyframe, makes it the reference for the next decisions.
  KeyframeDecision consider(const Pose& T_world_camera);

 private:
  std::vector<std::uint8_t> inFrustum(const Pose& T_world_camera) const;
  std::vector<Eigen::Vector3f> samples_;
  CameraModel camera_;
  KeyframeOptions opt_;
  FusionOptions frustum_;
  bool have_last_ = false;
  Pose last_ = Pose::Identity();
  std::vector<std::uint8_t> last_in_;
};

}  // namespace crackscan::fusion
