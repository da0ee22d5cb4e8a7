#pragma once
// State, IMU initialisation and forward propagation of the error-state Kalman filter
// (FAST-LIO, Xu & Zhang 2021, section IV-B; FAST-LIO2, Xu et al. 2022, section IV).
//
// State x = (R, p, v, b_g, b_a, g [, R_il, t_il]) with R = R_world_imu and (R_il, t_il) = T_imu_lidar.
// The error state uses right perturbations on SO(3): R = R_hat * Exp(dtheta). Gravity lives in
// R^3 and its norm is re-imposed after every update (it is known from the initialisation).
#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/pose.h"
#include "core/sensor_data.h"
#include "lio/options.h"

namespace crackscan::lio {

/// Error-state layout.
enum StateIndex : int { kRot = 0, kPos = 3, kVel = 6, kBg = 9, kBa = 12, kGrav = 15, kExtRot = 18, kExtPos = 21 };
constexpr int kBaseDim = 18;
constexpr int kFullDim = 24;

struct NavState {
  Mat3 R = Mat3::Identity();  ///< R_world_imu
  Vec3 p = Vec3::Zero();      ///< [m] IMU position in the world
  Vec3 v = Vec3::Zero();      ///< [m/s] world
  Vec3 bg = Vec3::Zero();     ///< [rad/s] gyro bias
  Vec3 ba = Vec3::Zero();     ///< [m/s^2] accelerometer bias
  Vec3 g = Vec3(0, 0, -9.81); ///< [m/s^2] gravity in the world
  Mat3 R_il = Mat3::Identity();  ///< T_imu_lidar rotation
  Vec3 t_il = Vec3::Zero();      ///< [m] T_imu_lidar translation

  Pose T_world_imu() const { return makePose(R, p); }
  Pose T_imu_lidar() const { return makePose(R_il, t_il); }
  /// x boxplus dx (FAST-LIO eq. 1); dx has 18 or 24 entries.
  NavState boxplus(const Eigen::VectorXd& dx) const;
  /// x boxminus y, the error-state vector from y to x (size `dim`).
  Eigen::VectorXd boxminus(const NavState& y, int dim) const;
};

/// Right Jacobian of SO(3) and its inverse.
Mat3 rightJacobianSO3(const Vec3& w);
Mat3 rightJacobianInvSO3(const Vec3& w);

struct ImuInitResult {
  bool ok = false;
  std::string error;            ///< why not ok
  std::size_t samples = 0;
  double acc_scale = 1.0;       ///< applied to every accelerometer sample afterwards
  bool acc_was_in_g = false;    ///< |mean acc| ~ 1: the IMU reports in g (warning)
  bool moving = false;          ///< the start did not look static (warning)
  double mean_acc_norm = 0;     ///< [input units] before scaling
  Vec3 gravity = Vec3::Zero();  ///< [m/s^2] in the first IMU frame (= world)
  Vec3 gyro_bias = Vec3::Zero();///< [rad/s]
  double gyro_std = 0;          ///< [rad/s]
  double acc_std = 0;           ///< [m/s^2] after scaling
  Vec3 acc_bias = Vec3::Zero(); ///< [m/s^2] the observable part: along gravity, without normalize_acc only
  double still_s = 0;           ///< [s] still interval detected at the start (0: none)
  bool motion_detected = false; ///< the still interval ended inside the searched data (motion onset seen)
  double used_s = 0;            ///< [s] span of the samples averaged
};

/// Still test of a run of IMU samples: per-axis standard deviations (RMS over the axes) of gyro and
/// acc below init_still_gyro_std_rad_s / init_still_acc_std_m_s2 (acc multiplied by acc_scale).
bool imuStill(const ImuSample* first, std::size_t n, double acc_scale, const LioOptions& options,
              double* gyro_std = nullptr, double* acc_std = nullptr);

/// Static initialisation (FAST-LIO2 section IV-B), with the still interval detected instead of
/// assumed: in the first init_max_duration_s of samples, sliding windows of init_window_s are
/// still while their gyro/acc standard deviations stay below init_still_*_std and their means stay
/// within the same bounds of the first window's (a slow tilt or a smooth start moves the mean
/// first). The samples before the first window that is not still are averaged: mean acc gives the
/// gravity direction (and, with normalize_acc, the accelerometer scale), mean gyro the gyro bias.
/// A still interval shorter than init_duration_s is a moving start: the first init_duration_s are
/// averaged and `moving` is set (the filter then widens its priors).
ImuInitResult initializeImu(const std::vector<ImuSample>& samples, const LioOptions& options);

/// Forward propagation over dt [s] with constant input (gyro, acc) in the IMU frame:
/// x <- x boxplus (dt f(x, u)) and P <- F P F^T + Q (FAST-LIO eq. 3, 7-8).
/// With F_out, the step's error-state transition (the 18 x 18 IMU part) is written there.
void propagate(NavState& x, Eigen::MatrixXd& P, const Vec3& gyro, const Vec3& acc, double dt,
               const LioOptions& options, Eigen::Matrix<double, 18, 18>* F_out = nullptr);
/// Error-state transition F of one step (the 18 x 18 IMU part; the extrinsic is constant).
Eigen::Matrix<double, kBaseDim, kBaseDim> transitionMatrix(const NavState& x, const Vec3& gyro,
                                                            const Vec3& acc, double dt);
/// Mean only (used by the tests and by undistortion).
void propagateMean(NavState& x, const Vec3& gyro, const Vec3& acc, double dt);

}  // namespace crackscan::lio
