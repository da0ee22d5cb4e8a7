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
void addDemoCommand(CLI::App& app);        // cmd_run.cc (sim + pipeline): simulate demo, run everything
void addRunCommand(CLI::App& app);         // cmd_run.cc (pipeline): crackscan run
void addInspectCommand(CLI::App& app);     // cmd_io.cc (io): summary of a recording / cloud / calib
void addConvertCommand(CLI::App& app);     // cmd_io.cc (io): bag <-> folder, pcd <-> ply
void addCalibCommand(CLI::App& app);       // cmd_calib.cc (core): presets, kalibr import
void addSegmentCommand(CLI::App& app);     // cmd_segment.cc (seg)
void addSamCommand(CLI::App& app);         // cmd_sam.cc (sam): sam predict, make-random
void addOdometryCommand(CLI::App& app);  // cmd_odometry.cc (lio): odometry, clean, eval
void addWidthProfilesCommand(CLI::App& app);  // cmd_measure.cc (measure)
void addMeasureCommand(CLI::App& app);     // cmd_measure3d.cc (measure): 3D stations, inventory, table 6
void addFuseCommand(CLI::App& app);        // cmd_fuse.cc (fusion): fuse, eval semantic
void addCleanCommand(CLI::App& app);       // cmd_clean.cc (cloud)
void addBenchCommand(CLI::App& app);       // cmd_bench.cc (bench_scenes): bench scenes
/// Adds `intrinsics` and `lidar-camera` under the existing `calib` command (cmd_calib_refine.cc).
void addCalibRefineCommands(CLI::App& calib);

}  // namespace crackscan::app
