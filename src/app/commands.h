#pragma once
// Each sub-command lives in its own cmd_*.cc: it only parses options and calls library code.
#include <CLI/CLI.hpp>

#include <string>

namespace crackscan::app {

/// Global flags shared by all commands.
struct GlobalOptions {
  std::string log_level = "info";
};

/// This process's command line, shell-quoted; main() sets it, `segment train` records it in the model JSON.
inline std::string& commandLine() {
  static std::string line;
  return line;
}

void addSimulateCommand(CLI::App& app);    // cmd_simulate.cc (sim)
void addSceneCommand(CLI::App& app);       // cmd_scene.cc (sim): scene random
void addDemoCommand(CLI::App& app);        // cmd_run.cc (sim + pipeline): simulate demo, run everything
void addRunCommand(CLI::App& app);         // cmd_run.cc (pipeline): crackscan run
void addInspectCommand(CLI::App& app);     // cmd_inspect.cc (io): summary of a recording / cloud / calib
void addConvertCommand(CLI::App& app);     // cmd_convert.cc (io): bag <-> folder, pcd <-> ply
void addCalibCommand(CLI::App& app);       // cmd_calib.cc (core): presets, kalibr import
void addSegmentCommand(CLI::App& app);     // cmd_segment*.cc (seg, refine)
void addSamCommand(CLI::App& app);         // cmd_sam.cc, cmd_sam_random.cc (sam): sam predict, make-random
void addOdometryCommand(CLI::App& app);  // cmd_odometry.cc (lio): odometry
void addWidthProfilesCommand(CLI::App& app);  // cmd_measure.cc (measure)
void addMeasureCommand(CLI::App& app);     // cmd_measure3d.cc (measure): 3D stations, inventory, table 6
void addFuseCommand(CLI::App& app);        // cmd_fuse.cc (fusion)
void addEvalSemanticCommand(CLI::App& app);    // cmd_eval_semantic.cc (fusion, sim): eval semantic
void addEvalProjectionCommand(CLI::App& app);  // cmd_eval_projection.cc (fusion, sim): eval projection
/// The `eval` command (cmd_eval_semantic.cc), created by the first caller.
CLI::App* evalCommand(CLI::App& app);
void addCleanCommand(CLI::App& app);       // cmd_clean.cc (cloud)
void addEvalCloudCommand(CLI::App& app);   // cmd_eval_cloud.cc (cloud): eval cloud
void addEvalTrajectoryCommand(CLI::App& app);  // cmd_eval_trajectory.cc (lio): eval trajectory
void addEvalCrackMapCommand(CLI::App& app);   // cmd_eval_crackmap.cc (measure): eval crackmap
void addBenchCommand(CLI::App& app);       // cmd_bench.cc (bench_scenes): bench scenes
void addCompareCommand(CLI::App& app);     // cmd_compare.cc (monitor): compare, eval compare
void addCampaignCommand(CLI::App& app);    // cmd_campaign.cc (campaign): campaign, campaign member|index
/// Add `lidar-camera` (cmd_calib_lidar_camera.cc) and `intrinsics` (cmd_calib_intrinsics.cc)
/// under the existing `calib` command.
void addCalibLidarCameraCommand(CLI::App& calib);
void addCalibIntrinsicsCommand(CLI::App& calib);

}  // namespace crackscan::app
