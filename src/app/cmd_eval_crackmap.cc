// `crackscan eval crackmap`: the crack maps of a run (07-measurement/crackmaps.json) against the
// simulator's true crack polylines, put on the same faces and unrolled the same way
// (measure/crack_map_eval.h, docs/crack-maps.md).
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "app/json_util.h"
#include "core/atomic_file.h"
#include "lio/gt_frame.h"
#include "measure/crack_map_eval.h"
#include "measure/evaluate.h"
#include "pipeline/stage_table.h"

namespace crackscan::app {
namespace {

struct EvalCrackMapArgs {
  std::string run, gt, maps, trajectory, align = "se3", out;
  double drawn_share = 0.5;  ///< a true crack is "drawn" when at least this share of its length is
  bool json = false;
  measure::CrackMapEvalOptions options;
};

void runEvalCrackMap(const EvalCrackMapArgs& a) {
  namespace fs = std::filesystem;
  const fs::path run(a.run);
  const std::string maps_file =
      a.maps.empty() ? (run / pipeline::stageFile("measurement/crackmaps.json")).string() : a.maps;
  const std::string traj_file =
      a.trajectory.empty() ? (run / pipeline::stageFile("odometry/trajectory_imu.tum")).string() : a.trajectory;
  const measure::CrackMaps maps = measure::readCrackMapsJson(maps_file);
  measure::GroundTruth gt = measure::readGroundTruth(a.gt);
  // The run's world is the odometry's first IMU frame, the truth's the scene frame (lio/gt_frame.h).
  Pose T_world_gt = Pose::Identity();
  std::string frame_note = "run and ground truth share the world frame (no trajectory)";
  if (fs::exists(traj_file) && fs::exists(fs::path(a.gt) / "gt_body.tum")) {
    T_world_gt = lio::gtFromEstFrame(traj_file, a.gt, a.align).inverse();
    frame_note = a.align == "se3" ? "truth moved into the run's world by the SE(3) fit of the trajectory"
                                  : "truth moved into the run's world at the first trajectory pose (no fit)";
  }
  for (auto& c : gt.cracks)
    for (auto& p : c.polyline) p = T_world_gt * p;
  const measure::CrackMapEvaluation e = measure::evaluateCrackMaps(maps, gt.cracks, a.options);
  nlohmann::json j = measure::toJson(e);
  std::size_t drawn = 0;
  for (std::size_t i = 0; i < e.cracks.size(); ++i) {
    const bool is_drawn = e.cracks[i].share_drawn >= a.drawn_share;
    j["cracks"][i]["drawn"] = is_drawn;
    drawn += is_drawn;
  }
  j["crackmaps"] = maps_file;
  j["gt"] = a.gt;
  j["frame"] = {{"note", frame_note}, {"align", a.align}, {"T_world_gt", poseMatrixJson(T_world_gt)}};
  j["drawn_share"] = a.drawn_share;
  j["true_cracks"] = e.cracks.size();
  j["true_cracks_drawn"] = drawn;
  j["faces"] = maps.maps.size();
  if (!a.out.empty()) writeFileAtomically(a.out, j.dump(1) + "\n");
  if (a.json) {
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << fmt::format("{} faces drawn; {} of {} true cracks drawn (>= {:.0f} % of their length within {:g} mm)\n",
                           maps.maps.size(), drawn, e.cracks.size(), 100.0 * a.drawn_share, e.cover_radius_mm);
  // Two directions per crack [mm]: true -> drawn (over its drawn part: where the drawn line is),
  // drawn -> true (every drawn point that belongs to it, spurs and false branches beside it too).
  std::cout << fmt::format("{:<16} {:>7} {:>6} | {:>21} | {:>21} | {:>6}  {}\n", "", "", "", "true -> drawn [mm]",
                           "drawn -> true [mm]", "", "");
  std::cout << fmt::format("{:<16} {:>7} {:>6} | {:>6} {:>6} {:>7} | {:>6} {:>6} {:>7} | {:>6}  {}\n", "crack",
                           "length", "drawn", "median", "p95", "max", "median", "p95", "max", "<=tol", "faces / drawn as");
  for (std::size_t i = 0; i < e.cracks.size(); ++i) {
    const auto& c = e.cracks[i];
    std::string ids;
    for (int id : c.drawn_cracks) ids += (ids.empty() ? "C" : ", C") + std::to_string(id);
    std::string faces;
    for (const auto& f : c.faces) faces += (faces.empty() ? "" : " ") + f;
    auto col = [](const measure::DistanceStats& d, double v) { return d.n ? fmt::format("{:.2f}", v) : std::string("-"); };
    std::cout << fmt::format("{:<16} {:>5.0f}mm {:>5.0f}% | {:>6} {:>6} {:>7} | {:>6} {:>6} {:>7} | {:>5.0f}%  {} / {}\n",
                             c.name, c.length_mm, 100.0 * c.share_drawn, col(c.true_to_drawn, c.true_to_drawn.median_mm),
                             col(c.true_to_drawn, c.true_to_drawn.p95_mm), col(c.true_to_drawn, c.true_to_drawn.max_mm),
                             col(c.distance, c.distance.median_mm), col(c.distance, c.distance.p95_mm),
                             col(c.distance, c.distance.max_mm), 100.0 * c.share_drawn_within_tolerance,
                             faces.empty() ? "-" : faces, ids.empty() ? "-" : ids);
  }
  std::cout << fmt::format("true -> drawn over the drawn parts: median {:.2f} mm, 95 % {:.2f} mm, max {:.2f} mm, "
                           "{:.1f} % within {:g} mm\n",
                           e.true_to_drawn.median_mm, e.true_to_drawn.p95_mm, e.true_to_drawn.max_mm,
                           100.0 * e.true_to_drawn.share_within_tolerance, e.tolerance_mm);
  std::cout << fmt::format("all drawn points on a true crack: median {:.2f} mm, 95 % {:.2f} mm, max {:.2f} mm, "
                           "{:.1f} % within {:g} mm; drawn off every true crack: {:.0f} mm of {:.0f} mm\n",
                           e.distance.median_mm, e.distance.p95_mm, e.distance.max_mm,
                           100.0 * e.distance.share_within_tolerance, e.tolerance_mm, e.off_crack_length_mm,
                           e.drawn_length_mm);
}

}  // namespace

void addEvalCrackMapCommand(CLI::App& app) {
  auto* eval = evalCommand(app);
  auto* cmd = eval->add_subcommand(
      "crackmap", "Crack maps vs the simulator's true cracks: distance on the map per crack, which cracks are drawn");
  auto a = std::make_shared<EvalCrackMapArgs>();
  cmd->add_option("--run", a->run, "run folder of `crackscan run` (07-measurement/crackmaps.json, 01-odometry)")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--gt", a->gt, "simulator output folder (cracks.json, gt_body.tum)")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--crackmaps", a->maps, "crack-map index (default: RUN/07-measurement/crackmaps.json)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--trajectory", a->trajectory, "the run's trajectory (default: RUN/01-odometry/trajectory_imu.tum)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--align", a->align, "run frame to ground truth: se3 (trajectory fit) or first (first pose)")
      ->check(CLI::IsMember({"se3", "first"}))
      ->capture_default_str();
  cmd->add_option("--tolerance-mm", a->options.tolerance_mm, "[mm] a drawn point this close to its true crack is in place")
      ->capture_default_str();
  cmd->add_option("--match-radius-mm", a->options.match_radius_mm,
                  "[mm] a drawn point belongs to the nearest true crack within this")
      ->capture_default_str();
  cmd->add_option("--cover-radius-mm", a->options.cover_radius_mm, "[mm] a true point with a drawn line this close is drawn")
      ->capture_default_str();
  cmd->add_option("--drawn-share", a->drawn_share, "a true crack is drawn when this share of its length is")
      ->capture_default_str();
  cmd->add_option("--out", a->out, "also write the JSON to this file");
  cmd->add_flag("--json", a->json, "JSON on stdout");
  cmd->callback([a] { runEvalCrackMap(*a); });
}

}  // namespace crackscan::app
