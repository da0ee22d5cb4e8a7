#include "lio/smoother.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <stdexcept>
#include <string>

namespace crackscan::lio {

SmoothingResult smoothSteps(const std::vector<FilterStep>& steps) {
  SmoothingResult r;
  if (steps.empty()) return r;
  const Eigen::Index n = steps.front().P_posterior.rows();
  for (std::size_t k = 0; k < steps.size(); ++k) {
    const FilterStep& s = steps[k];
    if (s.P_prior.rows() != n || s.P_prior.cols() != n || s.P_posterior.rows() != n || s.P_posterior.cols() != n ||
        s.Phi.rows() != n || s.Phi.cols() != n)
      throw std::invalid_argument("smoothSteps: step " + std::to_string(k) + " has covariances or transition of another size than " +
                                  std::to_string(n));
  }
  const int dim = static_cast<int>(n);
  r.states.resize(steps.size());
  r.states.back() = steps.back().posterior;
  for (std::size_t k = steps.size() - 1; k-- > 0;) {
    const FilterStep& next = steps[k + 1];
    const Eigen::VectorXd d = r.states[k + 1].boxminus(next.prior, dim);
    // G = P+ Phi^T (P-)^-1, i.e. G^T = (P-)^-1 Phi P+ (both covariances symmetric).
    const Eigen::MatrixXd Gt = next.P_prior.ldlt().solve(next.Phi * steps[k].P_posterior);
    NavState xs = steps[k].posterior.boxplus(Gt.transpose() * d);
    xs.g = xs.g.normalized() * steps[k].posterior.g.norm();  // the filter keeps |g| fixed
    r.states[k] = xs;
  }
  for (std::size_t k = 0; k < steps.size(); ++k) {
    const double c = (r.states[k].p - steps[k].posterior.p).norm();
    if (c > r.max_correction_m) {
      r.max_correction_m = c;
      r.max_correction_t = steps[k].t;
    }
  }
  return r;
}

Trajectory applyCorrections(const Trajectory& imu_rate, const std::vector<StampedPose>& filtered,
                            const std::vector<StampedPose>& smoothed) {
  if (filtered.size() != smoothed.size())
    throw std::invalid_argument("applyCorrections: " + std::to_string(filtered.size()) + " filtered but " +
                                std::to_string(smoothed.size()) + " smoothed scan-end poses");
  if (filtered.empty()) return imu_rate;
  std::vector<Pose> delta(filtered.size());
  for (std::size_t k = 0; k < filtered.size(); ++k) delta[k] = smoothed[k].T * filtered[k].T.inverse();
  std::vector<StampedPose> out;
  out.reserve(imu_rate.size());
  std::size_t k = 0;  // first scan end at or after the pose's time
  for (const StampedPose& p : imu_rate.poses()) {
    while (k < filtered.size() && filtered[k].t < p.t) ++k;
    Pose D;
    if (k == 0) {
      D = delta.front();
    } else if (k == filtered.size()) {
      D = delta.back();
    } else {
      const double span = static_cast<double>(filtered[k].t - filtered[k - 1].t);
      const double a = span > 0 ? static_cast<double>(p.t - filtered[k - 1].t) / span : 1.0;
      D = interpolatePose(delta[k - 1], delta[k], std::clamp(a, 0.0, 1.0));
    }
    out.push_back({p.t, D * p.T});
  }
  return Trajectory(std::move(out));
}

}  // namespace crackscan::lio
