#pragma once
// Figures of one bench scene (read from its simulation and pipeline run folders) and their
// aggregation over scenes (docs/benchmark.md lists every figure).
#include <nlohmann/json.hpp>

#include <cstddef>
#include <limits>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "bench_scenes/scenes.h"

namespace crackscan::bench {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Reference stations of one true-width class (eval.json "width_classes").
struct WidthClassFigures {
  double lo_mm = 0, hi_mm = std::numeric_limits<double>::infinity();
  std::size_t in_view = 0, measured_in_view = 0;  ///< reference stations in view, and measured
  std::size_t measured = 0;          ///< measured rows of the error figures
  double mae_mm = kNaN, mean_re = kNaN;
};

/// One scene: what ran, and its figures (NaN / 0 where the step did not get that far).
struct SceneResult {
  BenchScene scene;
  bool ok = false;                  ///< simulation and run finished, figures collected
  std::string failed_stage;         ///< "simulate", a pipeline stage, or "collect"
  std::string reason;               ///< last error line of the log, or the exit status
  std::string member = "unknown";   ///< slab | wall | pier | girder-web | tunnel | abutment | unknown
  double standoff_m = kNaN;         ///< [m] median camera-to-member distance along the optical axis
  double speed_m_s = kNaN;          ///< [m/s] mean camera speed while moving
  double duration_s = kNaN;         ///< [s] simulated
  double ate_mm = kNaN;             ///< [mm] ATE RMSE, SE(3)-aligned, odometry vs gt_body.tum
  /// The odometry's own verdict (timings.json odometry_quality): false when it flagged suspect or
  /// lost scans. A large ATE with odometry_ok true is a silent failure.
  bool odometry_ok = true;
  std::size_t odometry_suspect_scans = 0, odometry_lost_scans = 0;
  std::size_t reference_stations = 0;
  /// Reference stations at least 0.2 mm wide that some keyframe images, and those measured.
  std::size_t in_view = 0, measured_in_view = 0;
  double share_measured = kNaN;     ///< measured_in_view / in_view
  double share_measured_all = kNaN; ///< eval.json share over every reference station, for comparison
  std::size_t matched_measured = 0; ///< matched reference stations with a width (all widths)
  double mae_mm = kNaN, mean_re = kNaN;  ///< over those
  std::size_t stations_measured = 0, stations_off_crack = 0;  ///< measured stations, on no true crack
  /// Cracks with max width >= 0.3 mm, and hairlines (< 0.2 mm), that some keyframe sees; found = an
  /// inventory station lies on it.
  std::size_t wide_cracks = 0, wide_found = 0, hairline_cracks = 0, hairline_found = 0;
  std::vector<WidthClassFigures> classes;
  std::vector<std::pair<std::string, double>> stage_seconds;  ///< "simulate", then the pipeline's
  double total_seconds = 0;
  std::string thumbnail_jpeg;       ///< keyframe thumbnail (JPEG bytes), may be empty
};

double offCrackShare(const SceneResult& r);  ///< stations_off_crack / stations_measured (NaN for none)
double wideFoundShare(const SceneResult& r);
double hairlineRecall(const SceneResult& r);

/// Figures over scenes. Medians and the worst ATE are over the scenes that have the figure;
/// errors and counts are pooled over the stations / cracks of all scenes.
struct Aggregate {
  std::string name;                 ///< "all", "evaluation", "training", "preset"
  std::size_t scenes = 0, failed = 0;
  double median_ate_mm = kNaN, worst_ate_mm = kNaN;
  std::string worst_ate_scene;
  double median_share_measured = kNaN;
  std::size_t in_view = 0, measured_in_view = 0;
  double pooled_share_measured = kNaN;
  std::size_t matched_measured = 0;
  double pooled_mae_mm = kNaN, pooled_mean_re = kNaN;
  std::size_t stations_measured = 0, stations_off_crack = 0;
  double pooled_off_crack_share = kNaN;
  std::size_t wide_cracks = 0, wide_found = 0, hairline_cracks = 0, hairline_found = 0;
  std::vector<WidthClassFigures> classes;  ///< pooled
  std::map<std::string, std::size_t> members;  ///< finished scenes per member type
  std::vector<std::string> evaluation_scenes, other_scenes;  ///< ids by split
  /// True when this is an evaluation aggregate that holds scenes of no evaluation seed.
  bool non_evaluation_seeds = false;
  std::vector<std::string> warnings;
};

/// Aggregates `results` (failed ones count in `failed` only). `evaluation` marks an aggregate
/// reported as an evaluation figure: any scene in it without an evaluation seed (>= 1000) sets
/// non_evaluation_seeds and adds a warning naming them.
Aggregate aggregate(const std::vector<SceneResult>& results, const std::string& name, bool evaluation);

/// The bench's aggregates: "all" (an evaluation aggregate when it holds evaluation seeds), and,
/// where the list mixes splits, "evaluation" and "training" / "preset" on their own.
std::vector<Aggregate> aggregateBench(const std::vector<SceneResult>& results);

/// bench.json: options, scenes (figures or failure), aggregates, warnings.
nlohmann::json benchJson(const std::vector<SceneResult>& results, const std::vector<Aggregate>& aggregates,
                         const nlohmann::json& options = nlohmann::json::object());
/// bench.csv: one row per scene, header first.
std::string benchCsv(const std::vector<SceneResult>& results);
/// bench.html: self-contained page (thumbnails as base64 JPEG, plots as inline SVG).
std::string benchHtml(const std::vector<SceneResult>& results, const std::vector<Aggregate>& aggregates);
/// Writes bench.json, bench.csv and bench.html into `dir` atomically; returns their paths.
std::vector<std::string> writeBenchOutputs(const std::string& dir, const std::vector<SceneResult>& results,
                                           const std::vector<Aggregate>& aggregates,
                                           const nlohmann::json& options = nlohmann::json::object());

/// Reads the figures of a finished scene: `sim_dir` (crackscan simulate --out), `run_dir`
/// (crackscan run --out, with --gt). Throws std::runtime_error naming the missing or bad file.
void collectFigures(const std::string& sim_dir, const std::string& run_dir, SceneResult& result);

/// Where a failed run stopped: the first pipeline stage without a timings.json entry ("setup" when
/// none is and none started: options or inputs), and the reason: the log's last error line.
std::pair<std::string, std::string> failureFromRun(const std::string& run_dir, const std::string& log_text);
/// The last error line of a child's log ("" when there is none).
std::string lastErrorLine(const std::string& log_text);

}  // namespace crackscan::bench
