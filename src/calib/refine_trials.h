#pragma once
// `calib lidar-camera --trials N`: refine from N random perturbations of the guess and report the
// medoid trial (the one closest to all others), with the NID and the change measured at the guess.
#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <vector>

#include "calib/lidar_camera.h"

namespace crackscan::calib {

struct TrialsRefinement {
  TrialsResult trials;       ///< every trial, the medoid, pairwise agreement
  LidarCameraResult result;  ///< the medoid trial; T_initial, nid_initial and the changes refer to the guess
  /// Per trial, against the true T_lidar_camera (empty without truth).
  std::vector<double> rotation_error_deg, translation_error_m;
};

/// runPerturbationTrials around T_guess, then the medoid as the result. Throws as runPerturbationTrials.
TrialsRefinement refineByTrials(const NidCalibrator& calibrator, const Pose& T_guess, int trials, double rot_deg,
                                double trans_m, std::uint64_t seed, const std::optional<Pose>& T_truth = {});

/// Upper median v[n/2] of the sorted values (0 when empty).
double upperMedian(std::vector<double> v);

/// Report members: "trials" (per trial: NID start/final, distance to the medoid, evaluations, errors
/// against the truth), "max_pairwise_*", and with truth "rotation_error_deg" / "translation_error_m"
/// {median, worst}.
void addTrialsJson(const TrialsRefinement& t, nlohmann::json& report);

}  // namespace crackscan::calib
