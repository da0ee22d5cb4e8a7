#include "lio/state.h"

#include <cmath>

namespace crackscan::lio {

Mat3 rightJacobianSO3(const Vec3& w) {
  const double a = w.norm();
  const Mat3 W = skew(w);
  if (a < 1e-8) return Mat3::Identity() - 0.5 * W;
  return Mat3::Identity() - (1 - std::cos(a)) / (a * a) * W + (a - std::sin(a)) / (a * a * a) * W * W;
}

Mat3 rightJacobianInvSO3(const Vec3& w) {
  const double a = w.norm();
  const Mat3 W = skew(w);
  if (a < 1e-8) return Mat3::Identity() + 0.5 * W;
  return Mat3::Identity() + 0.5 * W +
         (1 / (a * a) - (1 + std::cos(a)) / (2 * a * std::sin(a))) * W * W;
}

NavState NavState::boxplus(const Eigen::VectorXd& dx) const {
  NavState y = *this;
  y.R = R * expSO3(dx.segment<3>(kRot));
  y.p += dx.segment<3>(kPos);
  y.v += dx.segment<3>(kVel);
  y.bg += dx.segment<3>(kBg);
  y.ba += dx.segment<3>(kBa);
  y.g += dx.segment<3>(kGrav);
  if (dx.size() >= kFullDim) {
    y.R_il = R_il * expSO3(dx.segment<3>(kExtRot));
    y.t_il += dx.segment<3>(kExtPos);
  }
  // Re-orthonormalise against accumulated round-off.
  y.R = Quat(y.R).normalized().toRotationMatrix();
  return y;
}

Eigen::VectorXd NavState::boxminus(const NavState& y, int dim) const {
  Eigen::VectorXd d(dim);
  d.segment<3>(kRot) = logSO3(y.R.transpose() * R);
  d.segment<3>(kPos) = p - y.p;
  d.segment<3>(kVel) = v - y.v;
  d.segment<3>(kBg) = bg - y.bg;
  d.segment<3>(kBa) = ba - y.ba;
  d.segment<3>(kGrav) = g - y.g;
  if (dim >= kFullDim) {
    d.segment<3>(kExtRot) = logSO3(y.R_il.transpose() * R_il);
    d.segment<3>(kExtPos) = t_il - y.t_il;
  }
  return d;
}

bool imuStill(const ImuSample* first, std::size_t n, double acc_scale, const LioOptions& o, double* gyro_std,
              double* acc_std) {
  if (n < 2) return false;
  Vec3 gm = Vec3::Zero(), am = Vec3::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    gm += first[i].gyro;
    am += first[i].acc * acc_scale;
  }
  gm /= static_cast<double>(n);
  am /= static_cast<double>(n);
  double gv = 0, av = 0;
  for (std::size_t i = 0; i < n; ++i) {
    gv += (first[i].gyro - gm).squaredNorm();
    av += (first[i].acc * acc_scale - am).squaredNorm();
  }
  const double gs = std::sqrt(gv / (3.0 * static_cast<double>(n))), as = std::sqrt(av / (3.0 * static_cast<double>(n)));
  if (gyro_std) *gyro_std = gs;
  if (acc_std) *acc_std = as;
  return gs < o.init_still_gyro_std_rad_s && as < o.init_still_acc_std_m_s2;
}

ImuInitResult initializeImu(const std::vector<ImuSample>& samples, const LioOptions& o) {
  ImuInitResult r;
  if (samples.empty()) {
    r.error = "no IMU samples";
    return r;
  }
  const TimeNs t0 = samples.front().t;
  const TimeNs t_search = t0 + fromSeconds(o.init_max_duration_s);
  std::size_t avail = 0;
  while (avail < samples.size() && samples[avail].t <= t_search) ++avail;
  // Input units are unknown until the mean is seen (m/s^2 or g): the acc thresholds are applied
  // after a first scale guess from the first window's mean norm.
  const TimeNs win = fromSeconds(o.init_window_s);
  std::size_t w0 = 0;
  while (w0 < avail && samples[w0].t < t0 + win) ++w0;
  double scale_guess = 1.0;
  if (w0 >= 2) {
    Vec3 am = Vec3::Zero();
    for (std::size_t i = 0; i < w0; ++i) am += samples[i].acc;
    const double nrm = (am / static_cast<double>(w0)).norm();
    if (nrm > 0.5 && nrm < 2.0 && o.detect_acc_in_g) scale_guess = 9.80665;
  }
  // Sliding windows [i, j) of init_window_s, stepping one sample; prefix sums keep it O(n).
  std::size_t still_end = 0;  // samples [0, still_end) are still
  r.motion_detected = false;
  if (w0 >= 2 && samples[avail - 1].t >= t0 + win) {
    std::vector<Vec3> sg(avail + 1, Vec3::Zero()), sa(avail + 1, Vec3::Zero());
    std::vector<double> sg2(avail + 1, 0), sa2(avail + 1, 0);
    for (std::size_t i = 0; i < avail; ++i) {
      const Vec3 a = samples[i].acc * scale_guess;
      sg[i + 1] = sg[i] + samples[i].gyro;
      sa[i + 1] = sa[i] + a;
      sg2[i + 1] = sg2[i] + samples[i].gyro.squaredNorm();
      sa2[i + 1] = sa2[i] + a.squaredNorm();
    }
    const Vec3 g_ref = sg[w0] / static_cast<double>(w0), a_ref = sa[w0] / static_cast<double>(w0);
    std::size_t j = w0;
    still_end = avail;
    for (std::size_t i = 0; i < avail; ++i) {
      while (j < avail && samples[j].t < samples[i].t + win) ++j;
      if (samples[j - 1].t - samples[i].t < 0.9 * o.init_window_s && j == avail) break;  // last partial window
      const double n = static_cast<double>(j - i);
      const Vec3 gm = (sg[j] - sg[i]) / n, am = (sa[j] - sa[i]) / n;
      const double gstd = std::sqrt(std::max(0.0, (sg2[j] - sg2[i]) / n - gm.squaredNorm()) / 3.0);
      const double astd = std::sqrt(std::max(0.0, (sa2[j] - sa2[i]) / n - am.squaredNorm()) / 3.0);
      const bool still = gstd < o.init_still_gyro_std_rad_s && astd < o.init_still_acc_std_m_s2 &&
                         (gm - g_ref).norm() < o.init_still_gyro_std_rad_s &&
                         (am - a_ref).norm() < o.init_still_acc_std_m_s2;
      if (!still) {
        still_end = i;
        r.motion_detected = true;
        break;
      }
    }
  }
  r.still_s = still_end > 0 ? toSeconds(samples[still_end - 1].t - t0) : 0.0;
  std::size_t n = still_end;
  if (r.still_s < o.init_duration_s - 1e-9) {
    // Moving start (or too little still data): the first init_duration_s, flagged.
    r.moving = true;
    const TimeNs t_end = t0 + fromSeconds(o.init_duration_s);
    n = 0;
    while (n < samples.size() && samples[n].t <= t_end) ++n;
  }
  r.samples = n;
  if (static_cast<int>(n) < o.init_min_samples) {
    r.error = "only " + std::to_string(n) + " IMU samples in the first " +
              std::to_string(o.init_duration_s) + " s (need " + std::to_string(o.init_min_samples) + ")";
    return r;
  }
  r.used_s = toSeconds(samples[n - 1].t - t0);
  Vec3 acc_sum = Vec3::Zero(), gyr_sum = Vec3::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    acc_sum += samples[i].acc;
    gyr_sum += samples[i].gyro;
  }
  const Vec3 acc_mean = acc_sum / static_cast<double>(n);
  r.gyro_bias = gyr_sum / static_cast<double>(n);
  r.mean_acc_norm = acc_mean.norm();
  if (!(r.mean_acc_norm > 1e-3)) {
    r.error = "mean static acceleration is zero";
    return r;
  }
  // An IMU reporting in g shows |acc| ~ 1 at rest; in m/s^2 it shows ~9.8.
  if (o.detect_acc_in_g && r.mean_acc_norm > 0.5 && r.mean_acc_norm < 2.0) {
    r.acc_was_in_g = true;
    r.acc_scale = 9.80665;
  }
  if (o.normalize_acc) r.acc_scale = o.gravity_m_s2 / r.mean_acc_norm;
  double gvar = 0, avar = 0;
  for (std::size_t i = 0; i < n; ++i) {
    gvar += (samples[i].gyro - r.gyro_bias).squaredNorm();
    avar += (samples[i].acc * r.acc_scale - acc_mean * r.acc_scale).squaredNorm();
  }
  r.gyro_std = std::sqrt(gvar / static_cast<double>(n));
  r.acc_std = std::sqrt(avar / static_cast<double>(n));
  r.moving = r.moving || r.gyro_std > o.init_static_gyro_rad_s || r.gyro_bias.norm() > 5 * o.init_static_gyro_rad_s;
  // At rest the specific force is -g in the IMU frame; the first IMU frame is the world frame.
  // A bias across gravity cannot be told from a tilt; along gravity it shows as a wrong |acc|,
  // which normalize_acc absorbs into the scale (otherwise it is the observable bias part).
  r.gravity = -acc_mean.normalized() * o.gravity_m_s2;
  if (!o.normalize_acc) r.acc_bias = acc_mean.normalized() * (r.acc_scale * r.mean_acc_norm - o.gravity_m_s2);
  r.ok = true;
  return r;
}

void propagateMean(NavState& x, const Vec3& gyro, const Vec3& acc, double dt) {
  const Vec3 w = gyro - x.bg;
  // The specific force is rotated with the mid-interval attitude (second order in dt).
  const Vec3 a_world = x.R * expSO3(0.5 * w * dt) * (acc - x.ba) + x.g;
  x.p += x.v * dt + 0.5 * a_world * dt * dt;
  x.v += a_world * dt;
  x.R = x.R * expSO3(w * dt);
}

Eigen::Matrix<double, kBaseDim, kBaseDim> transitionMatrix(const NavState& x, const Vec3& gyro,
                                                            const Vec3& acc, double dt) {
  const Vec3 w = gyro - x.bg;
  const Vec3 a = acc - x.ba;
  const Mat3 half = expSO3(0.5 * w * dt);
  const Mat3 Rm = x.R * half;  // mid-interval attitude used for the specific force
  // Error-state transition (FAST-LIO eq. 7, right perturbation, mid-point attitude):
  // dtheta' = Exp(-w dt) dtheta - Jr(w dt) dt dbg
  // da_w    = -Rm [a]x (Exp(-w dt/2) dtheta - Jr(w dt/2) dt/2 dbg) - Rm dba + dg
  // dp'     = dp + dt dv + dt^2/2 da_w,   dv' = dv + dt da_w
  const Mat3 Da_dtheta = -Rm * skew(a) * half.transpose();
  const Mat3 Da_dbg = Rm * skew(a) * rightJacobianSO3(0.5 * w * dt) * (0.5 * dt);
  Eigen::Matrix<double, kBaseDim, kBaseDim> F = Eigen::Matrix<double, kBaseDim, kBaseDim>::Identity();
  F.block<3, 3>(kRot, kRot) = expSO3(-w * dt);
  F.block<3, 3>(kRot, kBg) = -rightJacobianSO3(w * dt) * dt;
  F.block<3, 3>(kPos, kVel) = Mat3::Identity() * dt;
  const double h2 = 0.5 * dt * dt;
  F.block<3, 3>(kPos, kRot) = h2 * Da_dtheta;
  F.block<3, 3>(kPos, kBg) = h2 * Da_dbg;
  F.block<3, 3>(kPos, kBa) = -h2 * Rm;
  F.block<3, 3>(kPos, kGrav) = h2 * Mat3::Identity();
  F.block<3, 3>(kVel, kRot) = dt * Da_dtheta;
  F.block<3, 3>(kVel, kBg) = dt * Da_dbg;
  F.block<3, 3>(kVel, kBa) = -dt * Rm;
  F.block<3, 3>(kVel, kGrav) = dt * Mat3::Identity();
  return F;
}

void propagate(NavState& x, Eigen::MatrixXd& P, const Vec3& gyro, const Vec3& acc, double dt,
               const LioOptions& o, Eigen::Matrix<double, kBaseDim, kBaseDim>* F_out) {
  const int n = static_cast<int>(P.rows());
  using Mat18 = Eigen::Matrix<double, kBaseDim, kBaseDim>;
  const Mat18 F = transitionMatrix(x, gyro, acc, dt);
  // The extrinsic (if estimated) is constant: F = diag(F18, I).
  Eigen::MatrixXd Pn = P;
  const Mat18 A = P.topLeftCorner(kBaseDim, kBaseDim);
  Pn.topLeftCorner(kBaseDim, kBaseDim) = F * A * F.transpose();
  if (n > kBaseDim) {
    Pn.topRightCorner(kBaseDim, n - kBaseDim) = F * P.topRightCorner(kBaseDim, n - kBaseDim);
    Pn.bottomLeftCorner(n - kBaseDim, kBaseDim) = Pn.topRightCorner(kBaseDim, n - kBaseDim).transpose();
  }
  // Discrete noise of white-noise densities over dt: sigma^2 * dt.
  const double qg = o.gyro_noise * o.gyro_noise * dt, qa = o.acc_noise * o.acc_noise * dt;
  const double qbg = o.gyro_bias_walk * o.gyro_bias_walk * dt, qba = o.acc_bias_walk * o.acc_bias_walk * dt;
  for (int i = 0; i < 3; ++i) {
    Pn(kRot + i, kRot + i) += qg;
    Pn(kVel + i, kVel + i) += qa;
    Pn(kPos + i, kPos + i) += 0.25 * dt * dt * qa;
    Pn(kBg + i, kBg + i) += qbg;
    Pn(kBa + i, kBa + i) += qba;
  }
  P = 0.5 * (Pn + Pn.transpose());
  if (F_out) *F_out = F;
  propagateMean(x, gyro, acc, dt);
}

}  // namespace crackscan::lio
