#pragma once
// Evaluation of a `crackscan compare` result against the simulator's change truth (change.json of
// `crackscan simulate --epoch K`) and the two GT folders (docs/monitoring.md#evaluation). Each
// run's world is related to the scene frame by the SE(3) fit of its trajectory to the truth
// (lio/gt_frame.h); the true T_a_b follows, and the truth cracks are moved into A's frame.
#include <nlohmann/json.hpp>

#include <string>

namespace crackscan::monitor {

struct CompareEvalOptions {
  std::string align = "se3";          ///< run world -> scene frame: "se3" (trajectory fit) or "first"
  double on_crack_mm = 5.0;           ///< [mm] a station lies on a truth crack this close to its centre line
  double end_search_mm = 40.0;        ///< [mm] a truth end pairs with the nearest end of A's crack within this
  double grown_min_mm = 10.0;         ///< [mm] truth extensions above this must be found
  double length_tolerance_mm = 5.0;   ///< [mm] ... with the length within this
  double new_min_width_mm = 0.2;      ///< [mm] truth new cracks this wide must be listed new
  double near_mm = 10.0;              ///< [mm] a listed crack lies on a truth line when its points are this close
  double near_fraction = 0.5;         ///< [-] ... for at least this share of its points
  std::size_t registration_points = 20000;  ///< A's member points used for the registration error
  void check() const;
};

/// Reads changes.json from compare_dir, the truth file, the runs' trajectories and GT folders (as
/// named in changes.json, or gt_a / gt_b when given); returns the figures (format
/// crackscan-compare-eval/1). Throws std::runtime_error naming the missing file.
nlohmann::json evaluateCompare(const std::string& compare_dir, const std::string& truth_path, const std::string& gt_a,
                               const std::string& gt_b, const CompareEvalOptions& options);

}  // namespace crackscan::monitor
