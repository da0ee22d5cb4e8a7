// `crackscan measure`: automatic 3D crack measurement (stations, widths over views, inventory)
// and, with --gt, the evaluation against the simulator's ground truth (paper table 6).
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "app/trajectory_args.h"
#include "core/atomic_file.h"
#include "core/calibration.h"
#include "core/progress.h"
#include "io/pcd.h"
#include "io/ply.h"
#include "io/tum.h"
#include "measure/evaluate.h"
#include "measure/measure3d.h"

namespace crackscan::app {
namespace {

namespace fs = std::filesystem;

struct MeasureArgs {
  std::string cloud, trajectory, traj_frame = "imu", tum_order = "xyzw", calib, images, masks, probs, out, gt;
  std::string method = "profile";
  bool json = false, no_keyframes = false;
  double gt_match_mm = 6.0;
  measure::MeasureOptions o;
};

void runMeasure(MeasureArgs& a) {
  measure::MeasureOptions o = a.o;
  o.images = a.images;
  o.masks_dir = a.masks;
  o.probs_dir = a.probs;
  o.trajectory_frame = fusion::trajectoryFrameFromString(a.traj_frame);
  o.stations.method = measure::widthMethodFromString(a.method);
  o.keyframes.enabled = !a.no_keyframes;
  o.check();
  const Calibration calib = loadCalibration(a.calib);
  o.read.imu_acc_in_g = calib.imu_acc_in_g;
  const Trajectory traj = io::readTum(a.trajectory, a.tum_order == "wxyz" ? io::TumOrder::kWxyz : io::TumOrder::kXyzw);
  const io::PointCloud cloud = io::readCloud(a.cloud);
  spdlog::info("measure: {} points, trajectory {} poses, images {}, masks {}", cloud.size(), traj.size(), a.images,
               a.masks);
  ProgressBar bar("measure");
  o.progress = bar.callback();
  const measure::MeasureRun run = measure::measureRecording(cloud, traj, calib, o);
  bar.finish();
  for (const auto& w : run.warnings) spdlog::warn("{}", w);

  ensureDirectory(a.out);
  const fs::path out(a.out);
  measure::writeInventoryJson(run.inventory, (out / "cracks.json").string());
  measure::writeInventoryCsv(run.inventory, (out / "cracks.csv").string());
  nlohmann::json summary = nlohmann::json::parse(measure::measureSummaryJson(run));
  summary["cloud"] = a.cloud;
  summary["outputs"] = {(out / "cracks.json").string(), (out / "cracks.csv").string()};
  spdlog::info("{} keyframes of {} images; {} cracks, {} of {} stations measured ({:.1f} s in views)", run.keyframes,
               run.images, run.inventory.cracks.size(), run.inventory.stationsMeasured(), run.inventory.stations(),
               run.seconds_views);
  if (!a.gt.empty()) {
    const measure::GroundTruth gt = measure::readGroundTruth(a.gt);
    measure::EvaluationOptions eo;
    eo.match_radius_mm = a.gt_match_mm;
    eo.camera = calib.camera;
    const measure::EvaluationResult r = measure::evaluateInventory(run.inventory, gt, eo);
    measure::writeEvaluationJson(r, (out / "eval.json").string());
    summary["outputs"].push_back((out / "eval.json").string());
    summary["eval"] = measure::evaluationHeadlineJson(r);
    if (!a.json) {
      std::cout << fmt::format("{:>5} {:>6} {:>11} {:>10} {:>8} {:>7}  {}\n", "id", "crack", "calculated", "reference",
                               "AE", "RE %", "status");
      for (const auto& row : r.rows) {
        if (row.measured)
          std::cout << fmt::format("{:>5} {:>6} {:>11.3f} {:>10.3f} {:>8.3f} {:>7.1f}  {}\n", row.gt_id, row.crack,
                                   row.calculated_mm, row.reference_mm, row.ae_mm, 100 * row.re, row.status);
        else
          std::cout << fmt::format("{:>5} {:>6} {:>11} {:>10.3f} {:>8} {:>7}  {}\n", row.gt_id, row.crack, "-",
                                   row.reference_mm, "-", "-", row.status);
      }
      std::cout << fmt::format(
          "reference stations {} ({} in view), measured {} ({:.1f} % of all, {:.1f} % of those in view); mean abs error {:.4f} mm (mask {:.4f}, profile {:.4f}), "
          "mean rel error {:.1f} %, max error {:.3f} mm; station position error mean {:.2f} mm, median {:.2f} mm\n",
          r.reference_stations, r.reference_in_view, r.measured, 100 * r.share_measured_all, 100 * r.share_measured,
          r.mean_abs_error_mm, r.mean_abs_error_mask_mm,
          r.mean_abs_error_profile_mm, 100 * r.mean_rel_error, r.max_error_mm, r.mean_position_error_mm,
          r.median_position_error_mm);
    }
  }
  writeFileAtomically((out / "summary.json").string(), summary.dump(1) + "\n");
  if (a.json) std::cout << summary.dump(2) << "\n";
}

}  // namespace

void addMeasureCommand(CLI::App& app) {
  auto args = std::make_shared<MeasureArgs>();
  auto& a = *args;
  auto& st = a.o.stations;
  auto* cmd = app.add_subcommand("measure", "Measure crack widths at stations along every crack in 3D; crack inventory");
  cmd->add_option("--cloud", a.cloud, "semantic cloud (fused .ply/.pcd: x y z [nx ny nz] crack_label)")
      ->required()->check(CLI::ExistingFile);
  cmd->add_option("--trajectory", a.trajectory, "TUM trajectory (odometry T_world_imu, or camera poses)")
      ->required()->check(CLI::ExistingFile);
  addTrajectoryFrameOptions(cmd, &a.traj_frame, &a.tum_order, "imu: T_world_imu in the IMU clock; camera: T_world_camera");
  cmd->add_option("--calib", a.calib, "calibration YAML")->required()->check(CLI::ExistingFile);
  cmd->add_option("--images", a.images, "recording (.bag or folder) or folder of <stamp>.png|jpg")
      ->required()->check(CLI::ExistingPath);
  cmd->add_option("--masks", a.masks, "final crack masks <stamp s, 6 decimals>.png or <index %06d>.png")
      ->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--probs", a.probs, "optional crack probability maps, same naming")->check(CLI::ExistingDirectory);
  cmd->add_option("--out", a.out, "output folder (cracks.json, cracks.csv, summary.json[, eval.json])")->required();
  cmd->add_option("--gt", a.gt, "simulator ground-truth folder (stations.json, cracks.json): table 6")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--gt-match-mm", a.gt_match_mm, "[mm] reference station to measured station match radius")
      ->capture_default_str();
  cmd->add_option("--method", a.method, "width from 'profile' (sub-pixel grey-level dip area) or 'mask' edges")
      ->check(CLI::IsMember({"profile", "mask"}))->capture_default_str();
  cmd->add_option("--spacing-mm", st.spacing_mm, "[mm] station spacing along the crack")->capture_default_str();
  cmd->add_option("--crack-reflectance", st.profile.crack_reflectance, "profile model: crack / background brightness")
      ->capture_default_str();
  cmd->add_option("--max-footprint", st.max_footprint_mm_per_px, "[mm/px] coarser views do not measure")
      ->capture_default_str();
  cmd->add_option("--max-angle", st.max_view_angle_deg, "[deg] more oblique views do not measure")->capture_default_str();
  cmd->add_option("--plane-radius-mm", st.plane_radius_mm, "[mm] cloud neighbourhood of the local plane")
      ->capture_default_str();
  cmd->add_option("--match-radius-mm", st.match_radius_mm, "[mm] view samples this close to a station measure it")
      ->capture_default_str();
  cmd->add_option("--sample-step", st.sample_step_px, "[px] per-view samples along the skeleton")->capture_default_str();
  cmd->add_flag("--normals-outward", st.normals_outward,
                "the cloud's normals point out of the surface (crackscan fuse output): back faces stay out of the depth buffer");
  cmd->add_flag("--no-keyframes", a.no_keyframes, "measure in every image (default: fusion's keyframes)");
  addKeyframeOptions(cmd, &a.o.keyframes);
  cmd->add_option("--link-mm", a.o.inventory.link_distance_mm, "[mm] pieces closer than this are one crack")
      ->capture_default_str();
  cmd->add_option("--gap-mm", a.o.inventory.gap_distance_mm, "[mm] piece ends closer than this are joined")
      ->capture_default_str();
  cmd->add_option("--min-length-mm", a.o.inventory.min_length_mm, "[mm] shorter cracks are dropped")
      ->capture_default_str();
  cmd->add_flag("--json", a.json, "print the summary as JSON on stdout");
  cmd->callback([args] { runMeasure(*args); });
}

}  // namespace crackscan::app
