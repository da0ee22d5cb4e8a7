#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>
#include <memory>
#include <string>

#include "app/commands.h"

int main(int argc, char** argv) {
  // Logs and progress go to stderr, so that `--json` output on stdout can be piped as it is.
  spdlog::set_default_logger(
      std::make_shared<spdlog::logger>("", std::make_shared<spdlog::sinks::stderr_color_sink_mt>()));
  CLI::App app{"crackscan: concrete-crack inspection from handheld camera + LiDAR + IMU recordings"};
  app.require_subcommand(1);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off")
      ->capture_default_str();
  app.parse_complete_callback([&] { spdlog::set_level(spdlog::level::from_str(log_level)); });
  app.set_version_flag("--version", "crackscan 0.1.0");

  crackscan::app::addSimulateCommand(app);
  crackscan::app::addSceneCommand(app);
  crackscan::app::addDemoCommand(app);
  crackscan::app::addRunCommand(app);
  crackscan::app::addInspectCommand(app);
  crackscan::app::addConvertCommand(app);
  crackscan::app::addCalibCommand(app);
#ifdef CRACKSCAN_WITH_TORCH
  crackscan::app::addSegmentCommand(app);
#endif
#ifdef CRACKSCAN_WITH_SAM
  crackscan::app::addSamCommand(app);
#endif
  crackscan::app::addOdometryCommand(app);
  crackscan::app::addEvalTrajectoryCommand(app);
  crackscan::app::addWidthProfilesCommand(app);
  crackscan::app::addMeasureCommand(app);
  crackscan::app::addFuseCommand(app);
  crackscan::app::addEvalSemanticCommand(app);
  crackscan::app::addEvalProjectionCommand(app);
  crackscan::app::addCleanCommand(app);
  crackscan::app::addEvalCloudCommand(app);
  crackscan::app::addEvalCrackMapCommand(app);
  crackscan::app::addBenchCommand(app);
  crackscan::app::addCampaignCommand(app);
  crackscan::app::addCompareCommand(app);

  for (int i = 0; i < argc; ++i) {
    std::string a = argv[i];
    // Single-quote what the shell would split or expand, so the recorded line runs as it is.
    if (a.empty() || a.find_first_of(" \t\n'\"\\$`*?[]{}()<>|&;#~!") != std::string::npos) {
      std::string q = "'";
      for (char c : a) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
      a = q + "'";
    }
    crackscan::app::commandLine() += (i ? " " : "") + a;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
