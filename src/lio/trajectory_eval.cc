#include "lio/trajectory_eval.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace crackscan::lio {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

double rotAngleDeg(const Mat3& R) { return Eigen::AngleAxisd(R).angle() * kRadToDeg; }

AteStats ate(const std::vector<Pose>& est, const std::vector<Pose>& gt, const Pose& T) {
  AteStats s;
  s.n = est.size();
  std::vector<double> e(est.size());
  double se2 = 0, sr2 = 0;
  for (std::size_t i = 0; i < est.size(); ++i) {
    const Pose a = T * est[i];
    e[i] = (a.translation() - gt[i].translation()).norm();
    const double r = rotAngleDeg(gt[i].linear().transpose() * a.linear());
    se2 += e[i] * e[i];
    sr2 += r * r;
    s.mean_m += e[i];
    s.max_m = std::max(s.max_m, e[i]);
  }
  if (s.n == 0) return s;
  s.rmse_m = std::sqrt(se2 / s.n);
  s.rot_rmse_deg = std::sqrt(sr2 / s.n);
  s.mean_m /= s.n;
  std::sort(e.begin(), e.end());
  s.median_m = s.n % 2 ? e[s.n / 2] : 0.5 * (e[s.n / 2 - 1] + e[s.n / 2]);
  return s;
}

}  // namespace

Pose umeyamaSE3(const std::vector<Vec3>& src, const std::vector<Vec3>& dst) {
  if (src.size() != dst.size())
    throw std::invalid_argument("umeyamaSE3: " + std::to_string(src.size()) + " source vs " +
                                std::to_string(dst.size()) + " target points");
  Pose T = Pose::Identity();
  if (src.empty()) return T;
  const double n = static_cast<double>(src.size());
  Vec3 ms = Vec3::Zero(), md = Vec3::Zero();
  for (std::size_t i = 0; i < src.size(); ++i) {
    ms += src[i];
    md += dst[i];
  }
  ms /= n;
  md /= n;
  if (src.size() < 3) {
    T.translation() = md - ms;
    return T;
  }
  Mat3 S = Mat3::Zero();
  for (std::size_t i = 0; i < src.size(); ++i) S += (dst[i] - md) * (src[i] - ms).transpose();
  S /= n;
  Eigen::JacobiSVD<Mat3> svd(S, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 D = Mat3::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) D(2, 2) = -1;
  const Mat3 R = svd.matrixU() * D * svd.matrixV().transpose();
  T.linear() = R;
  T.translation() = md - R * ms;
  return T;
}

TrajectoryEvalResult evaluateTrajectory(const Trajectory& est, const Trajectory& gt,
                                        const TrajectoryEvalOptions& o) {
  TrajectoryEvalResult r;
  std::vector<Pose> E, G;
  for (const auto& sp : est.poses()) {
    auto g = gt.tryAt(sp.t);
    if (!g) {
      ++r.unmatched;
      continue;
    }
    E.push_back(sp.T);
    G.push_back(*g);
  }
  r.matched = E.size();
  if (E.size() < 2)
    throw std::invalid_argument("evaluateTrajectory: only " + std::to_string(E.size()) +
                                " estimate pose(s) fall inside the ground truth's time range");
  std::vector<Vec3> pe(E.size()), pg(G.size());
  for (std::size_t i = 0; i < E.size(); ++i) {
    pe[i] = E[i].translation();
    pg[i] = G[i].translation();
  }
  r.T_gt_est = umeyamaSE3(pe, pg);
  r.ate_aligned = ate(E, G, r.T_gt_est);
  r.ate_raw = ate(E, G, Pose::Identity());

  // RPE over path-length windows (KITTI-style, per metre travelled).
  std::vector<double> s(G.size(), 0.0);
  for (std::size_t i = 1; i < G.size(); ++i) s[i] = s[i - 1] + (pg[i] - pg[i - 1]).norm();
  r.gt_length_m = s.back();
  r.rpe.delta_m = o.rpe_delta_m;
  double se2 = 0, pct = 0, rot = 0;
  std::size_t j = 0;
  for (std::size_t i = 0; i < G.size(); ++i) {
    j = std::max(j, i + 1);
    while (j < G.size() && s[j] - s[i] < o.rpe_delta_m) ++j;
    if (j >= G.size()) break;
    const double len = s[j] - s[i];
    const Pose dG = G[i].inverse() * G[j];
    const Pose dE = E[i].inverse() * E[j];
    const Pose err = dG.inverse() * dE;
    const double et = err.translation().norm();
    se2 += et * et;
    pct += 100.0 * et / len;
    rot += rotAngleDeg(err.linear()) / len;
    ++r.rpe.pairs;
  }
  if (r.rpe.pairs) {
    const double m = static_cast<double>(r.rpe.pairs);
    r.rpe.trans_rmse_m = std::sqrt(se2 / m);
    r.rpe.trans_percent = pct / m;
    r.rpe.rot_deg_per_m = rot / m;
  }
  return r;
}

Pose relateFrames(const Trajectory& est, const Trajectory& gt, const std::string& align) {
  if (align == "se3") return evaluateTrajectory(est, gt).T_gt_est;
  if (align != "first") throw std::invalid_argument("align must be first or se3, got '" + align + "'");
  if (est.empty()) throw std::invalid_argument("relateFrames: the estimate is empty");
  const auto T = gt.tryAt(est.startTime());
  if (!T) throw std::invalid_argument("relateFrames: the estimate's first pose lies outside the ground truth");
  return *T * est.poses().front().T.inverse();
}

}  // namespace crackscan::lio
