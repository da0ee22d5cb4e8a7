#pragma once
// Fixed-interval smoothing of the filter's trajectory: the Rauch-Tung-Striebel backward pass
// (Rauch, Tung & Striebel 1965; Sarkka 2013, eq. 8.2-8.3) in error-state form on the filter's
// manifold state. The filter is causal: a correction that arrives late (the camera engaging after
// a moving start, the LiDAR seeing the end of a wall) lands on one pose as a jump and leaves the
// poses before it where the IMU had drifted them. The backward pass carries each correction back
// through the IMU model to every earlier pose, so the trajectory the map is built from has no
// jump that the motion does not have.
#include <Eigen/Core>
#include <vector>

#include "core/pose.h"
#include "core/time.h"
#include "lio/state.h"

namespace crackscan::lio {

/// One filter step (a scan with a pose), as the backward pass needs it.
struct FilterStep {
  std::size_t scan = 0;   ///< scan index in the input
  TimeNs t = 0;           ///< the scan end (time of both states)
  NavState prior;         ///< after the propagation to t
  NavState posterior;     ///< after the update (= prior when there was none)
  Eigen::MatrixXd P_prior, P_posterior;
  /// Error-state transition from the previous step's posterior to this prior (the product of the
  /// IMU steps' F, identity on the extrinsic); identity for the first step.
  Eigen::MatrixXd Phi;
};

struct SmoothingResult {
  std::vector<NavState> states;   ///< smoothed state per step
  double max_correction_m = 0;    ///< [m] largest |p_smoothed - p_filtered|
  TimeNs max_correction_t = 0;    ///< at this step
};

/// RTS backward pass: x_s[K] = posterior[K]; x_s[k] = posterior[k] [+] G_k (x_s[k+1] [-]
/// prior[k+1]) with G_k = P_posterior[k] Phi[k+1]^T P_prior[k+1]^-1. Throws std::invalid_argument
/// when the steps' dimensions disagree (names the step).
SmoothingResult smoothSteps(const std::vector<FilterStep>& steps);

/// An IMU-rate trajectory moved with the smoothing: each pose gets the world-frame correction
/// T_s T_f^-1 of the scan ends around it, interpolated in time (held before the first and after
/// the last). `filtered` and `smoothed` are the scan-end poses (same stamps, increasing).
Trajectory applyCorrections(const Trajectory& imu_rate, const std::vector<StampedPose>& filtered,
                            const std::vector<StampedPose>& smoothed);

}  // namespace crackscan::lio
