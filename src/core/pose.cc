#include "core/pose.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace crackscan {

Pose makePose(const Quat& q, const Vec3& t) {
  Pose T = Pose::Identity();
  T.linear() = q.normalized().toRotationMatrix();
  T.translation() = t;
  return T;
}

Pose makePose(const Mat3& R, const Vec3& t) {
  Pose T = Pose::Identity();
  T.linear() = R;
  T.translation() = t;
  return T;
}

Mat3 skew(const Vec3& v) {
  Mat3 S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

Mat3 expSO3(const Vec3& w) {
  const double angle = w.norm();
  if (angle < 1e-12) return Mat3::Identity() + skew(w);
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

Vec3 logSO3(const Mat3& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.axis() * aa.angle();
}

Pose interpolatePose(const Pose& a, const Pose& b, double alpha) {
  const Quat qa(a.linear()), qb(b.linear());
  const Quat q = qa.slerp(alpha, qb);
  const Vec3 t = (1.0 - alpha) * a.translation() + alpha * b.translation();
  return makePose(q, t);
}

Trajectory::Trajectory(std::vector<StampedPose> poses) : poses_(std::move(poses)) {
  for (std::size_t i = 1; i < poses_.size(); ++i) {
    if (poses_[i].t <= poses_[i - 1].t) {
      throw std::invalid_argument("Trajectory: stamps not strictly increasing at index " +
                                  std::to_string(i) + " (t=" + std::to_string(poses_[i].t) +
                                  " ns after " + std::to_string(poses_[i - 1].t) + " ns)");
    }
  }
}

TimeNs Trajectory::startTime() const {
  if (poses_.empty()) throw std::out_of_range("Trajectory: empty");
  return poses_.front().t;
}

TimeNs Trajectory::endTime() const {
  if (poses_.empty()) throw std::out_of_range("Trajectory: empty");
  return poses_.back().t;
}

bool Trajectory::contains(TimeNs t) const {
  return !poses_.empty() && t >= poses_.front().t && t <= poses_.back().t;
}

std::optional<Pose> Trajectory::tryAt(TimeNs t) const {
  if (!contains(t)) return std::nullopt;
  auto it = std::lower_bound(poses_.begin(), poses_.end(), t,
                             [](const StampedPose& p, TimeNs tt) { return p.t < tt; });
  if (it->t == t) return it->T;
  const auto& b = *it;
  const auto& a = *(it - 1);
  const double alpha = static_cast<double>(t - a.t) / static_cast<double>(b.t - a.t);
  return interpolatePose(a.T, b.T, alpha);
}

Pose Trajectory::at(TimeNs t) const {
  auto p = tryAt(t);
  if (!p) {
    throw std::out_of_range(
        "Trajectory: time " + formatStampSeconds6(t) + " s outside the range [" +
        (poses_.empty() ? std::string("empty")
                        : formatStampSeconds6(poses_.front().t) + ", " +
                              formatStampSeconds6(poses_.back().t)) +
        "] s");
  }
  return *p;
}

void Trajectory::push_back(const StampedPose& p) {
  if (!poses_.empty() && p.t <= poses_.back().t) {
    throw std::invalid_argument("Trajectory: stamp " + std::to_string(p.t) +
                                " ns not after the last one " + std::to_string(poses_.back().t));
  }
  poses_.push_back(p);
}

}  // namespace crackscan
