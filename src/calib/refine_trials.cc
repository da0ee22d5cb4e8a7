#include "calib/refine_trials.h"

#include <algorithm>

namespace crackscan::calib {

TrialsRefinement refineByTrials(const NidCalibrator& calibrator, const Pose& T_guess, int trials, double rot_deg,
                                double trans_m, std::uint64_t seed, const std::optional<Pose>& T_truth) {
  TrialsRefinement out;
  out.trials = runPerturbationTrials(calibrator, T_guess, trials, rot_deg, trans_m, seed);
  if (T_truth)
    for (const auto& t : out.trials.trials) {
      out.rotation_error_deg.push_back(rotationDifferenceDeg(t.T_lidar_camera, *T_truth));
      out.translation_error_m.push_back(translationDifferenceM(t.T_lidar_camera, *T_truth));
    }
  // The last trial equal to the medoid (several trials can land on the same pose).
  LidarCameraResult& r = out.result;
  for (const auto& t : out.trials.trials)
    if (t.T_lidar_camera.isApprox(out.trials.T_median)) r = t;
  r.T_initial = T_guess;
  r.nid_initial = calibrator.evaluate(T_guess).nid;
  r.rotation_change_deg = rotationDifferenceDeg(T_guess, r.T_lidar_camera);
  r.translation_change_m = translationDifferenceM(T_guess, r.T_lidar_camera);
  return out;
}

double upperMedian(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

void addTrialsJson(const TrialsRefinement& t, nlohmann::json& j) {
  const bool truth = !t.rotation_error_deg.empty();
  nlohmann::json jt = nlohmann::json::array();
  for (std::size_t i = 0; i < t.trials.trials.size(); ++i) {
    const auto& tr = t.trials.trials[i];
    nlohmann::json e = {{"nid_start", tr.nid_initial}, {"nid_final", tr.nid_final},
                        {"rotation_to_medoid_deg", rotationDifferenceDeg(tr.T_lidar_camera, t.trials.T_median)},
                        {"translation_to_medoid_m", translationDifferenceM(tr.T_lidar_camera, t.trials.T_median)},
                        {"evaluations", tr.evaluations}};
    if (truth) {
      e["rotation_error_deg"] = t.rotation_error_deg[i];
      e["translation_error_m"] = t.translation_error_m[i];
    }
    jt.push_back(e);
  }
  j["trials"] = jt;
  j["max_pairwise_rotation_deg"] = t.trials.max_pairwise_rotation_deg;
  j["max_pairwise_translation_m"] = t.trials.max_pairwise_translation_m;
  if (truth) {
    const auto& er = t.rotation_error_deg;
    const auto& et = t.translation_error_m;
    j["rotation_error_deg"] = {{"median", upperMedian(er)}, {"worst", *std::max_element(er.begin(), er.end())}};
    j["translation_error_m"] = {{"median", upperMedian(et)}, {"worst", *std::max_element(et.begin(), et.end())}};
  }
}

}  // namespace crackscan::calib
