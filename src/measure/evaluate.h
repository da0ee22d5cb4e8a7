#pragma once
// Evaluation of a crack inventory against the simulator's ground truth (the GT folder written by
// `crackscan simulate`: stations.json / stations.csv, cracks.json): the paper's table 6 (id,
// calculated, reference, AE, RE, ME), matched by station position.
#include <nlohmann/json.hpp>

#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/pose.h"
#include "measure/inventory.h"

namespace crackscan::measure {

/// A reference station (simulator stations.json / stations.csv).
struct GtStation {
  int id = 0;
  int crack_id = 0;
  std::string crack;
  double s_mm = 0;
  Vec3 p_world = Vec3::Zero();
  Vec3 n_world = Vec3::UnitZ();
  double width_mm = 0;
};
/// A true crack centre line (simulator cracks.json).
struct GtCrack {
  int id = 0;
  std::string name;
  std::vector<Vec3> polyline;
  std::vector<double> width_mm;  ///< per vertex
  double length_mm = 0;
};
/// A crack look-alike (cracks.json "distractors": joint, pen line, shadow, marker) or an edge of
/// an object box (object.json), for telling where false stations come from.
struct GtFeature {
  std::string name;  ///< e.g. "J1" or "slab edge"
  std::string type;  ///< joint | pen | shadow | marker | edge
  std::vector<Vec3> polyline;  ///< [m] world; one point for a marker
  double width_mm = 0;         ///< line width, or marker diameter
};
struct GroundTruth {
  std::vector<GtStation> stations;
  std::vector<GtCrack> cracks;
  std::vector<GtFeature> features;  ///< optional (older folders have none)
};
/// Reads stations.json (else stations.csv) and cracks.json from the folder, and the distractors
/// (cracks.json) and object box edges (object.json) when present; throws naming the file.
GroundTruth readGroundTruth(const std::string& gt_dir);

/// When a keyframe images a reference station well enough to measure it (stationsInView). The
/// thresholds are the measurement's (StationOptions), so "in view" means "measurable in principle".
struct InViewOptions {
  double max_incidence_deg = 75.0;       ///< [deg] station normal vs direction to the camera (StationOptions::max_view_angle_deg)
  double max_footprint_mm_per_px = 0.5;  ///< [mm/px] across the crack on the surface (StationOptions::max_footprint_mm_per_px)
  double min_depth_m = 0.05;             ///< [m] nearer points (or behind the camera) are not imaged
  double border_px = 2.0;                ///< [px] the projection must lie this far inside the image
  /// [mm] a surface hit this much before the station still counts as the station's own surface
  /// (the crack groove, the draped polyline a little off a face next to an edge).
  double occlusion_tolerance_mm = 5.0;
  void check() const;
};

/// First surface hit along a ray: distance [m] from `origin` along the unit `direction`, searched
/// up to `max_t` [m]; nullopt when nothing is hit (the pipeline ray-casts the simulated scene).
using RaycastFn = std::function<std::optional<double>(const Vec3& origin, const Vec3& direction, double max_t)>;

/// Per reference station: whether some view images it, and why not otherwise.
struct InViewResult {
  std::vector<bool> in_view;        ///< per station, in the order given
  std::vector<int> views;           ///< per station: keyframes that image it
  /// Per station: "in-view", or the test failed by the view that came closest: "out-of-frame"
  /// (behind the camera or outside the image), "facing-away" (incidence), "too-coarse"
  /// (footprint), "occluded" (a surface in front of it). "no-views" when there are none.
  std::vector<std::string> reason;
  std::size_t stations_in_view = 0;
};

/// Which reference stations the keyframes image: inside the image of `camera` (the keyframes'
/// scaled intrinsics), facing the camera, fine enough a footprint across the crack (the crack
/// direction comes from the neighbouring stations of the same crack), and not occluded (`raycast`
/// along the ray from the camera; empty = no occlusion test). `T_world_camera` are the TRUE poses
/// at the keyframe stamps. Throws std::invalid_argument for bad options or a camera without size.
InViewResult stationsInView(const std::vector<GtStation>& stations, const std::vector<Pose>& T_world_camera,
                            const CameraModel& camera, const InViewOptions& options = {},
                            const RaycastFn& raycast = {});

struct EvaluationOptions {
  /// [mm] a reference station is matched to the nearest measured station within this (3D); with
  /// 10 mm spacing the nearest station is at most 5 mm along the crack.
  double match_radius_mm = 6.0;
  /// Per reference station (GroundTruth::stations order): imaged by some keyframe (stationsInView).
  /// Non-empty: it decides "in view" and `camera` is not used.
  std::vector<bool> in_view;
  /// Optional camera model of the inventory's views (width 0 = unknown): a reference station is "in
  /// view" when it projects into some view's image at most max_view_angle_deg off its normal
  /// (estimated poses, no occlusion; `crackscan measure --gt`).
  CameraModel camera;
  double max_view_angle_deg = 80.0;
  /// [mm] upper bounds of the width classes of the breakdown (the last class is open): < 0.2 mm
  /// hairline, 0.2-0.5, 0.5-1, >= 1 mm.
  std::vector<double> width_class_edges_mm = {0.2, 0.5, 1.0};
  void check() const;
};

/// One row of table 6.
struct EvaluationRow {
  int gt_id = 0;
  std::string crack;               ///< reference crack name
  double reference_mm = 0;         ///< true width
  bool matched = false;            ///< a measured station lies within match_radius_mm
  bool measured = false;           ///< matched and that station has a width
  int station_id = -1, crack_id = -1;
  double calculated_mm = 0;        ///< measured width (NaN when not measured)
  double uncertainty_mm = 0;
  double ae_mm = 0;                ///< |calculated - reference|
  double re = 0;                   ///< AE / reference
  double distance_mm = 0;          ///< [mm] reference station to matched station
  std::string status;              ///< the matched station's status, or "unmatched"
  bool in_view = true;             ///< seen by some view (true when unknown)
};

/// Reference stations of one width class (true station width in [lo_mm, hi_mm)).
struct WidthClassEvaluation {
  double lo_mm = 0, hi_mm = std::numeric_limits<double>::infinity();
  std::size_t reference = 0, in_view = 0, measured_in_view = 0;
  double share_measured = 0;        ///< measured_in_view / in_view
  std::size_t measured = 0;         ///< measured rows (in view or not) of the error figures
  double mean_abs_error_mm = 0, mean_rel_error = 0;
};

/// One reference crack: was it found by the inventory?
struct CrackEvaluation {
  std::string name;
  double max_width_mm = 0;          ///< largest true width along it
  std::size_t reference = 0, in_view = 0;  ///< its reference stations, and those in view
  std::size_t matched = 0, measured = 0;   ///< of its reference stations
  bool found = false;               ///< some inventory station lies on it (matched, measured or not)
};

struct EvaluationResult {
  std::vector<EvaluationRow> rows;
  std::size_t reference_stations = 0, matched = 0, measured = 0;
  /// Reference stations seen by at least one view (EvaluationOptions::in_view or ::camera; all of
  /// them without either), and those of them measured.
  std::size_t reference_in_view = 0, measured_in_view = 0;
  double share_measured = 0;        ///< measured_in_view / reference_in_view (a recording sees part of the object)
  double share_measured_all = 0;    ///< measured / reference_stations (the figure before in-view counting)
  double share_measured_in_view = 0;  ///< = share_measured (older name)
  double mean_abs_error_mm = 0;     ///< over measured rows (the paper's MAE: 0.09 mm)
  double mean_rel_error = 0;        ///< over measured rows (paper: 14.4 %)
  double max_error_mm = 0;          ///< ME
  double median_abs_error_mm = 0;
  double mean_abs_error_mask_mm = 0, mean_abs_error_profile_mm = 0;  ///< both estimators, same rows
  double mean_rel_error_mask = 0, mean_rel_error_profile = 0;
  /// Station position error: distance of every measured station to the nearest true centre line
  /// (cross-track, the localisation error) [mm]; and the matched along-crack distances.
  double mean_position_error_mm = 0, median_position_error_mm = 0, max_position_error_mm = 0;
  double mean_match_distance_mm = 0;
  std::size_t stations_total = 0;   ///< measured stations in the inventory
  std::size_t stations_off_crack = 0;  ///< measured stations farther than match_radius_mm from any true crack
  /// Off-crack stations by the nearest ground-truth feature within match_radius_mm of its outline
  /// ("J1 (joint)", "slab edge (edge)"), else "elsewhere"; most frequent first.
  std::vector<std::pair<std::string, std::size_t>> off_crack_causes;
  std::size_t cracks_reference = 0, cracks_found = 0;
  /// Per reference crack: the inventory cracks whose stations match it (a crack split in several
  /// instances lists several ids).
  std::vector<std::pair<std::string, std::vector<int>>> crack_matches;
  std::vector<CrackEvaluation> cracks;         ///< per reference crack, in GroundTruth::cracks order
  std::vector<WidthClassEvaluation> width_classes;
};

EvaluationResult evaluateInventory(const CrackInventory& inventory, const GroundTruth& gt,
                                   const EvaluationOptions& options = {});
/// The headline figures (summary.json "eval" of `crackscan measure --gt`).
nlohmann::json evaluationHeadlineJson(const EvaluationResult& result);

/// eval.json: summary and table 6 rows.
void writeEvaluationJson(const EvaluationResult& result, const std::string& path);

}  // namespace crackscan::measure
