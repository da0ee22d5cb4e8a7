#pragma once
// How well the crack maps place the cracks: the simulator's true crack polylines (moved into the
// run's world frame by the caller) are put on the same faces and unrolled the same way as the
// drawn cracks; per true crack and overall, the distance on the map from every drawn crack point
// to the true polyline, and the share of the true length that is drawn.
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "measure/crack_map.h"
#include "measure/evaluate.h"

namespace crackscan::measure {

struct CrackMapEvalOptions {
  double tolerance_mm = 2.0;      ///< [mm] a drawn point this close to the true crack on the map is "in place"
  double match_radius_mm = 10.0;  ///< [mm] a drawn point belongs to the nearest true crack within this (else: off every crack)
  double cover_radius_mm = 5.0;   ///< [mm] a true point with a drawn line this close counts as drawn
  double step_mm = 1.0;           ///< [mm] both lines are sampled at this spacing on the map
  void check() const;
};

/// Distances [mm]: median, 95th percentile, maximum (0 for no values).
struct DistanceStats {
  std::size_t n = 0;
  double median_mm = 0, p95_mm = 0, max_mm = 0;
  double share_within_tolerance = 0;  ///< of the n values, those <= tolerance_mm
};

struct CrackMapCrackEval {
  std::string name;                 ///< true crack
  double length_mm = 0;             ///< true length
  double length_on_faces_mm = 0;    ///< of it on a drawn face
  std::vector<std::string> faces;   ///< drawn faces it lies on
  std::vector<int> drawn_cracks;    ///< inventory ids whose drawn points belong to it
  DistanceStats distance;           ///< drawn points belonging to it -> its true polyline
  /// Its true points with a drawn line within cover_radius_mm -> the nearest drawn line (the
  /// drawn crack's offset seen from the truth; spurs and false branches beside it do not enter).
  DistanceStats true_to_drawn;
  double drawn_length_mm = 0;       ///< true length with a drawn line within cover_radius_mm
  double share_drawn = 0;           ///< drawn_length_mm / length_mm
  double share_drawn_within_tolerance = 0;  ///< true length with a drawn line within tolerance_mm, / length_mm
};

struct CrackMapEvaluation {
  std::vector<CrackMapCrackEval> cracks;  ///< in the order given
  DistanceStats distance;                 ///< all drawn points that belong to a true crack
  DistanceStats true_to_drawn;            ///< all true points with a drawn line within cover_radius_mm
  std::size_t drawn_points = 0;           ///< all drawn points (step_mm apart)
  double drawn_length_mm = 0;             ///< drawn crack length on the maps
  double off_crack_length_mm = 0;         ///< drawn length farther than match_radius_mm from every true crack
  double true_length_mm = 0, true_length_on_faces_mm = 0;
  double true_drawn_length_mm = 0;        ///< within cover_radius_mm of a drawn line
  double share_drawn = 0;                 ///< true_drawn_length_mm / true_length_mm
  double share_drawn_within_tolerance = 0;
  double tolerance_mm = 2.0, cover_radius_mm = 5.0, match_radius_mm = 10.0;
};

/// `truth` polylines in the run's world frame [m] (GroundTruth::cracks moved by T_world_gt).
/// A true point is put on a face as the drawn ones were (CrackMaps::assign_distance_mm,
/// outline_margin_mm).
CrackMapEvaluation evaluateCrackMaps(const CrackMaps& maps, const std::vector<GtCrack>& truth,
                                     const CrackMapEvalOptions& options = {});

nlohmann::json toJson(const CrackMapEvaluation& e);

}  // namespace crackscan::measure
