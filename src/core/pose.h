#pragma once
// SE(3) poses and trajectories.
//
// Frame convention (everywhere in crackscan): T_a_b is the rigid transform that maps the
// coordinates of a point in frame b into frame a:  p_a = T_a_b * p_b.  Composition chains
// names: T_world_camera = T_world_imu * T_imu_lidar * T_lidar_camera.
#include <Eigen/Geometry>
#include <optional>
#include <stdexcept>
#include <vector>

#include "core/time.h"

namespace crackscan {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;
using Pose = Eigen::Isometry3d;

Pose makePose(const Quat& q, const Vec3& t);
Pose makePose(const Mat3& R, const Vec3& t);

/// SO(3) exponential / logarithm (axis-angle vector in rad).
Mat3 expSO3(const Vec3& w);
Vec3 logSO3(const Mat3& R);
Mat3 skew(const Vec3& v);

/// Interpolates between two poses: Slerp on rotation, linear on translation; alpha in [0, 1].
Pose interpolatePose(const Pose& a, const Pose& b, double alpha);

struct StampedPose {
  TimeNs t = 0;
  Pose T = Pose::Identity();
};

/// A time-sorted sequence of poses T_ref_body; interpolation refuses times outside its range.
class Trajectory {
 public:
  Trajectory() = default;
  /// Throws std::invalid_argument when the stamps are not strictly increasing (names the index).
  explicit Trajectory(std::vector<StampedPose> poses);

  bool empty() const { return poses_.empty(); }
  std::size_t size() const { return poses_.size(); }
  const std::vector<StampedPose>& poses() const { return poses_; }
  TimeNs startTime() const;
  TimeNs endTime() const;
  bool contains(TimeNs t) const;

  /// Interpolated pose at t; throws std::out_of_range naming t and the range when outside.
  Pose at(TimeNs t) const;
  /// Same, but std::nullopt outside the range (for loops that skip and count).
  std::optional<Pose> tryAt(TimeNs t) const;

  /// Appends a pose; throws std::invalid_argument when t is not after the last stamp.
  void push_back(const StampedPose& p);

 private:
  std::vector<StampedPose> poses_;
};

}  // namespace crackscan
