#include "lio/state.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <random>

#include "lio/synthetic.h"

namespace crackscan::lio {
namespace {

NavState randomState(std::mt19937_64& rng) {
  std::normal_distribution<double> nd;
  auto v3 = [&](double s) { return Vec3(s * nd(rng), s * nd(rng), s * nd(rng)); };
  NavState x;
  x.R = expSO3(v3(1.0));
  x.p = v3(2);
  x.v = v3(1);
  x.bg = v3(0.01);
  x.ba = v3(0.1);
  x.g = Vec3(0.3, -0.2, -9.8);
  x.R_il = expSO3(v3(0.5));
  x.t_il = v3(0.1);
  return x;
}

TEST(State, RightJacobianInverse) {
  for (const Vec3& w : {Vec3(0.1, -0.4, 0.2), Vec3(1e-10, 0, 0), Vec3(2.0, 0.5, -1.0)}) {
    EXPECT_TRUE((rightJacobianSO3(w) * rightJacobianInvSO3(w)).isIdentity(1e-9)) << w.transpose();
  }
  // Exp(w + dw) ~ Exp(w) Exp(Jr(w) dw)
  const Vec3 w(0.3, -0.7, 0.5), dw(1e-6, -2e-6, 3e-6);
  const Mat3 lhs = expSO3(w + dw), rhs = expSO3(w) * expSO3(rightJacobianSO3(w) * dw);
  EXPECT_LT((lhs - rhs).norm(), 1e-11);
}

TEST(State, BoxplusBoxminusRoundTrip) {
  std::mt19937_64 rng(3);
  const NavState x = randomState(rng);
  Eigen::VectorXd dx = Eigen::VectorXd::Random(kFullDim) * 0.3;
  const NavState y = x.boxplus(dx);
  EXPECT_TRUE(y.boxminus(x, kFullDim).isApprox(dx, 1e-9));
  EXPECT_TRUE(x.boxminus(x, kBaseDim).isZero(1e-12));
}

// F must describe how a small error propagates: propagate(x [+] d) [-] propagate(x) ~ F d.
TEST(State, TransitionMatrixMatchesFiniteDifferences) {
  std::mt19937_64 rng(4);
  const NavState x = randomState(rng);
  const Vec3 gyro(0.3, -0.5, 0.2), acc(0.5, 9.6, -1.0);
  const double dt = 0.005;
  const auto F = transitionMatrix(x, gyro, acc, dt);
  NavState x1 = x;
  propagateMean(x1, gyro, acc, dt);
  const double eps = 1e-6;
  for (int j = 0; j < kBaseDim; ++j) {
    Eigen::VectorXd d = Eigen::VectorXd::Zero(kBaseDim);
    d(j) = eps;
    NavState xp = x.boxplus(d);
    propagateMean(xp, gyro, acc, dt);
    const Eigen::VectorXd col = xp.boxminus(x1, kBaseDim) / eps;
    EXPECT_TRUE(col.isApprox(F.col(j), 1e-4) || (col - F.col(j)).norm() < 1e-6)
        << "column " << j << "\nnumeric " << col.transpose() << "\nanalytic " << F.col(j).transpose();
  }
}

TEST(State, NoiseFreeImuPropagationEqualsTruth) {
  synthetic::MotionSpec ms;
  ms.duration_s = 6.0;
  const synthetic::Motion motion(ms);
  synthetic::RigSpec rig;
  std::mt19937_64 rng(5);
  const auto imu = synthetic::simulateImu(motion, rig, rng);
  const double t_start = 1.5;  // already moving
  NavState x;
  const Pose T0 = motion.T_world_imu(t_start);
  x.R = T0.linear();
  x.p = T0.translation();
  x.v = motion.velocity(t_start);
  x.g = Vec3(0, 0, -rig.gravity);
  LioOptions o;
  Eigen::MatrixXd P = Eigen::MatrixXd::Identity(kBaseDim, kBaseDim) * 1e-6;
  const std::size_t k0 = static_cast<std::size_t>(t_start * rig.imu_rate_hz + 0.5);
  const std::size_t k1 = imu.size() - 1;
  for (std::size_t k = k0; k < k1; ++k) {
    const double dt = toSeconds(imu[k + 1].t - imu[k].t);
    propagate(x, P, 0.5 * (imu[k].gyro + imu[k + 1].gyro), 0.5 * (imu[k].acc + imu[k + 1].acc), dt, o);
  }
  const double t_end = toSeconds(imu[k1].t - rig.t0);
  const Pose T1 = motion.T_world_imu(t_end);
  const double pos_err = (x.p - T1.translation()).norm();
  const double rot_err = logSO3(T1.linear().transpose() * x.R).norm() * 180 / 3.14159265358979;
  RecordProperty("pos_err_m", std::to_string(pos_err));
  EXPECT_LT(pos_err, 1e-3) << "after " << t_end - t_start << " s";
  EXPECT_LT(rot_err, 0.01);
  EXPECT_LT((x.v - motion.velocity(t_end)).norm(), 1e-3);
  // The covariance stays symmetric positive definite.
  EXPECT_TRUE(P.isApprox(P.transpose()));
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(P).eigenvalues()(0), 0.0);
}

TEST(ImuInit, StaticStartGivesGravityAndGyroBias) {
  synthetic::MotionSpec ms;
  ms.duration_s = 2.0;
  ms.static_s = 1.5;
  const synthetic::Motion motion(ms);
  synthetic::RigSpec rig;
  rig.gyro_bias = Vec3(0.01, -0.02, 0.005);
  std::mt19937_64 rng(6);
  const auto imu = synthetic::simulateImu(motion, rig, rng);
  LioOptions o;
  o.init_duration_s = 1.0;
  const ImuInitResult r = initializeImu(imu, o);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_FALSE(r.acc_was_in_g);
  EXPECT_FALSE(r.moving);
  // The detected still interval (about 1.5 s) is averaged, not only init_duration_s.
  EXPECT_GT(r.still_s, 1.2);
  EXPECT_LE(r.still_s, 1.5 + 1e-9);
  EXPECT_TRUE(r.motion_detected);
  EXPECT_LT((r.gyro_bias - rig.gyro_bias).norm(), 1e-5);
  // Gravity in the first IMU frame: R0^T (0, 0, -g).
  const Vec3 g_imu = motion.T_world_imu(0).linear().transpose() * Vec3(0, 0, -rig.gravity);
  EXPECT_LT((r.gravity - g_imu).norm(), 1e-6);
  EXPECT_NEAR(r.acc_scale, 1.0, 1e-9);
}

TEST(ImuInit, DetectsAccelerationInG) {
  std::vector<ImuSample> imu;
  for (int i = 0; i < 200; ++i) {
    ImuSample s;
    s.t = i * 5'000'000LL;
    s.acc = Vec3(0, 0.1, 0.995);
    imu.push_back(s);
  }
  LioOptions o;
  ImuInitResult r = initializeImu(imu, o);
  ASSERT_TRUE(r.ok);
  EXPECT_TRUE(r.acc_was_in_g);
  EXPECT_NEAR(r.acc_scale * Vec3(0, 0.1, 0.995).norm(), o.gravity_m_s2, 1e-9);
  o.normalize_acc = false;
  r = initializeImu(imu, o);
  EXPECT_TRUE(r.acc_was_in_g);
  EXPECT_DOUBLE_EQ(r.acc_scale, 9.80665);
}

TEST(ImuInit, TooFewSamples) {
  LioOptions o;
  EXPECT_FALSE(initializeImu({}, o).ok);
  std::vector<ImuSample> imu(3);
  for (int i = 0; i < 3; ++i) imu[static_cast<std::size_t>(i)].t = i;
  const auto r = initializeImu(imu, o);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("IMU samples"), std::string::npos);
}

// Still detection on a noisy IMU: 1.2 s at rest, then motion; and a start without rest.
TEST(ImuInit, DetectsStillIntervalAndMovingStart) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> ng(0, 0.0024), na(0, 0.028);  // paper-rig noise per sample at 200 Hz
  std::vector<ImuSample> imu;
  const Vec3 bg(0.003, -0.002, 0.001);
  for (int i = 0; i < 600; ++i) {
    const double t = i / 200.0;
    ImuSample s;
    s.t = static_cast<TimeNs>(i) * 5'000'000LL;
    const double wave = t > 1.2 ? std::sin(6.0 * (t - 1.2)) : 0.0;
    s.gyro = bg + Vec3(ng(rng), ng(rng), ng(rng)) + Vec3(0, 0, 0.3 * wave);
    s.acc = Vec3(0, 0, 9.81) + Vec3(na(rng), na(rng), na(rng)) + Vec3(0.8 * wave, 0, 0);
    imu.push_back(s);
  }
  LioOptions o;
  ImuInitResult r = initializeImu(imu, o);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_FALSE(r.moving);
  EXPECT_TRUE(r.motion_detected);
  // The still part ends where the first window holding motion begins: up to one window early.
  EXPECT_GT(r.still_s, 1.2 - o.init_window_s - 0.05);
  EXPECT_LE(r.still_s, 1.2);
  EXPECT_LT((r.gyro_bias - bg).norm(), 5e-4);
  // Moving from the start: fallback to init_duration_s, flagged.
  std::vector<ImuSample> moving(imu.begin() + 260, imu.end());
  r = initializeImu(moving, o);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_TRUE(r.moving);
  EXPECT_LT(r.still_s, o.init_duration_s);
  EXPECT_NEAR(r.used_s, o.init_duration_s, 0.01);
}

}  // namespace
}  // namespace crackscan::lio
