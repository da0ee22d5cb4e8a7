// `crackscan run` (the whole pipeline, src/pipeline) and `crackscan demo` (simulate the demo scene,
// then run the pipeline on it with its ground truth).
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <array>
#include <map>
#include <memory>

#include "app/commands.h"
#include "core/progress.h"
#include "measure/inventory.h"
#include "pipeline/options.h"
#include "pipeline/pipeline.h"
#include "sim/scene_spec.h"
#include "sim/simulator.h"

namespace crackscan::app {
namespace {

namespace fs = std::filesystem;

struct RunArgs {
  std::string recording, calib, out, gt, sam_checkpoint, from, to, config, trajectory, gt_masks;
  double downscale = 0;
  bool print_config = false, json = false;
};

pipeline::PipelineOptions optionsFrom(const RunArgs& a) {
  pipeline::PipelineOptions o = a.config.empty() ? pipeline::PipelineOptions{} : pipeline::loadPipelineOptions(a.config);
  if (a.downscale > 0) o.segmentation.downscale = a.downscale;
  if (!a.sam_checkpoint.empty()) {
    o.refinement.method = "sam";
    o.refinement.sam_checkpoint = a.sam_checkpoint;
  }
  if (!a.gt_masks.empty()) o.segmentation.masks_dir = a.gt_masks;
  o.check();
  return o;
}

/// The per-crack width table and, with ground truth, the table 6 summary.
void printTables(const std::string& out_dir, const std::string& gt_dir) {
  const auto inv = measure::readInventoryJson((fs::path(out_dir) / "cracks.json").string());
  std::printf("%-6s %10s %10s %10s %12s\n", "crack", "length mm", "max mm", "mean mm", "stations");
  for (const auto& c : inv.cracks)
    std::printf("#%-5d %10.1f %10.3f %10.3f %5zu / %-5zu\n", c.id, c.length_mm, c.max_width_mm, c.mean_width_mm,
                c.stations_measured, c.stations.size());
  if (gt_dir.empty()) return;
  // The report stage evaluated the inventory in the ground truth's frame (08-report/eval.json).
  const fs::path eval_path = fs::path(out_dir) / "08-report" / "eval.json";
  std::ifstream in(eval_path);
  if (!in) return;
  const nlohmann::json ev = nlohmann::json::parse(in);
  std::printf("\nwidth against the ground truth (paper table 6, condensed per reference crack):\n");
  std::printf("%-8s %8s %14s %14s %10s %8s\n", "crack", "stations", "calculated mm", "reference mm", "AE mm", "RE %");
  std::map<std::string, std::array<double, 5>> per;  // n, calc, ref, ae, re
  for (const auto& r : ev.at("table6")) {
    if (r.at("ae_mm").is_null()) continue;
    auto& p = per[r.at("crack").get<std::string>()];
    p[0] += 1;
    p[1] += r.at("calculated_mm").get<double>();
    p[2] += r.at("reference_mm").get<double>();
    p[3] += r.at("ae_mm").get<double>();
    p[4] += 100 * r.at("re").get<double>();
  }
  for (const auto& [name, p] : per)
    std::printf("%-8s %8.0f %14.3f %14.3f %10.3f %8.1f\n", name.c_str(), p[0], p[1] / p[0], p[2] / p[0], p[3] / p[0],
                p[4] / p[0]);
  const auto& s = ev.at("summary");
  std::printf("%-8s %8d %14s %14s %10.3f %8.1f   (ME; paper: 0.09 mm, 14.4 %%)\n", "ME", s.at("measured").get<int>(), "-",
              "-", s.at("mean_abs_error_mm").get<double>(), 100 * s.at("mean_rel_error").get<double>());
  std::printf("measured %d of %d reference stations in view (%.1f %%; %d in all: %.1f %%); station position error "
              "mean %.2f mm; %d of %d measured stations off every true crack\n",
              s.value("measured_in_view", s.at("measured").get<int>()),
              s.value("reference_in_view", s.at("reference_stations").get<int>()),
              100 * s.at("share_measured").get<double>(), s.at("reference_stations").get<int>(),
              100 * s.value("share_measured_all", s.at("share_measured").get<double>()),
              s.at("mean_position_error_mm").get<double>(),
              s.at("stations_off_crack").get<int>(), s.at("stations_measured_total").get<int>());
}

void printResult(const pipeline::RunResult& r, bool json) {
  if (json) {
    nlohmann::json t = nlohmann::json::array();
    for (const auto& s : r.timings) t.push_back({{"stage", s.stage}, {"status", s.status}, {"seconds", s.seconds}});
    std::cout << nlohmann::json{{"report", r.report_html}, {"cloud", r.cloud_ply}, {"cracks_json", r.cracks_json},
                                {"cracks_csv", r.cracks_csv}, {"timings", t}, {"summary", r.summary},
                                {"warnings", r.warnings.size()}}
                     .dump(2)
              << "\n";
    return;
  }
  double total = 0;
  std::printf("\n%-14s %-24s %9s\n", "stage", "status", "seconds");
  for (const auto& s : r.timings) {
    std::printf("%-14s %-24s %9.1f\n", s.stage.c_str(), s.status.c_str(), s.seconds);
    total += s.seconds;
  }
  std::printf("%-14s %-24s %9.1f\n\n", "total", "", total);
  if (!r.cloud_ply.empty()) std::printf("cloud   %s\n", r.cloud_ply.c_str());
  if (!r.cracks_json.empty()) std::printf("cracks  %s, %s\n", r.cracks_json.c_str(), r.cracks_csv.c_str());
  std::printf("timings %s\n", r.timings_json.c_str());
  if (!r.report_html.empty()) std::printf("report  %s\n", r.report_html.c_str());
}

}  // namespace

void addRunCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("run", "The whole pipeline: odometry -> cleaning -> keyframes -> segmentation -> "
                                        "refinement -> fusion -> measurement -> report.html");
  static RunArgs a;
  cmd->add_option("--recording", a.recording, "ROS1 bag or extractor folder")->check(CLI::ExistingPath);
  cmd->add_option("--calib", a.calib, "calibration YAML")->check(CLI::ExistingFile);
  cmd->add_option("--out", a.out, "output folder (stage folders, cloud.ply, cracks.json/csv, report.html)");
  cmd->add_option("--gt", a.gt, "simulator ground-truth folder (crackscan simulate --out): adds table 6 etc.")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--sam-checkpoint", a.sam_checkpoint, "SAM checkpoint: refinement.method sam")->check(CLI::ExistingFile);
  cmd->add_option("--from", a.from, "resume from this stage (odometry, cleaning, keyframes, segmentation, refinement, "
                                    "fusion, measurement, report)");
  cmd->add_option("--to", a.to, "stop after this stage");
  cmd->add_option("--config", a.config, "pipeline options YAML (see --print-config)")->check(CLI::ExistingFile);
  cmd->add_option("--trajectory", a.trajectory, "TUM T_world_imu trajectory: skip the odometry")->check(CLI::ExistingFile);
  cmd->add_option("--downscale", a.downscale, "segmentation.downscale: run the network at 1/F resolution");
  cmd->add_option("--masks", a.gt_masks, "segmentation.masks_dir: use these crack maps instead of the model")
      ->check(CLI::ExistingDirectory);
  cmd->add_flag("--print-config", a.print_config, "print every option with its default (and --config applied), exit");
  cmd->add_flag("--json", a.json, "print the result summary as JSON");
  cmd->callback([] {
    const pipeline::PipelineOptions o = optionsFrom(a);
    if (a.print_config) {
      std::cout << pipeline::toYaml(o);
      return;
    }
    if (a.out.empty()) throw CLI::ValidationError("run", "--out is required");
    if (a.calib.empty()) throw CLI::ValidationError("run", "--calib is required");
    pipeline::RunInputs in;
    in.recording = a.recording;
    in.calibration = a.calib;
    in.out_dir = a.out;
    in.gt_dir = a.gt;
    in.trajectory = a.trajectory;
    in.config_file = a.config;
    if (!a.from.empty()) in.from = pipeline::stageFromString(a.from);
    if (!a.to.empty()) in.to = pipeline::stageFromString(a.to);
    if (a.recording.empty() && (!in.from || *in.from <= pipeline::Stage::kKeyframes))
      throw CLI::ValidationError("run", "--recording is required (unless resuming with --from segmentation or later)");
    const auto r = pipeline::runPipeline(in, o);
    printResult(r, a.json);
    if (!a.json && !r.cracks_json.empty()) {
      std::printf("\n");
      printTables(a.out, a.gt);
    }
  });
}

void addDemoCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("demo", "Simulate the demo scene (configs/scenes/demo.yaml) and run the whole "
                                         "pipeline on it with its ground truth");
  static std::string out = "crackscan-demo", config;
  static std::uint64_t seed = 1;
  static bool json = false, keep_sim = false;
  cmd->add_option("--out", out, "output folder (sim/ = simulation, run/ = pipeline)")->capture_default_str();
  cmd->add_option("--seed", seed, "sensor-noise seed")->capture_default_str();
  cmd->add_option("--config", config, "pipeline options YAML")->check(CLI::ExistingFile);
  cmd->add_flag("--reuse-sim", keep_sim, "reuse OUT/sim when it holds a finished simulation");
  cmd->add_flag("--json", json, "print the result summary as JSON");
  cmd->callback([] {
    const auto t0 = std::chrono::steady_clock::now();
    const std::string sim_dir = (fs::path(out) / "sim").string(), run_dir = (fs::path(out) / "run").string();
    const bool have_sim = keep_sim && fs::exists(fs::path(sim_dir) / "summary.json");
    if (!have_sim) {
      sim::SimulateOptions so;
      so.out_dir = sim_dir;
      so.seed = seed;
      auto bar = std::make_shared<ProgressBar>("simulate demo");
      so.progress = bar->callback();
      spdlog::info("[demo] simulating the demo scene into {}", sim_dir);
      const auto s = sim::simulate(sim::presetScene("demo"), so);
      bar->finish();
      spdlog::info("[demo] {} images, {} sweeps, {} reference stations in {:.1f} s", s.images, s.scans, s.stations,
                   s.total_seconds);
    }
    // The demo renders its images at 1/5 resolution (819 x 600: 0.5-1 mm/px at the slab), so it
    // accepts coarser views for measurement than the full-resolution default (0.35 mm/px).
    pipeline::PipelineOptions o;
    o.measurement.stations.max_footprint_mm_per_px = 1.0;
    if (!config.empty()) o = pipeline::loadPipelineOptions(config, o);
    o.check();
    pipeline::RunInputs in;
    in.recording = (fs::path(sim_dir) / "recording.bag").string();
    in.calibration = (fs::path(sim_dir) / "calibration.yaml").string();
    in.out_dir = run_dir;
    in.gt_dir = sim_dir;
    in.config_file = config;
    spdlog::info("[demo] crackscan run --recording {} --calib {} --gt {} --out {}", in.recording, in.calibration,
                 in.gt_dir, in.out_dir);
    const auto r = pipeline::runPipeline(in, o);
    printResult(r, json);
    if (!json) {
      std::printf("\n");
      printTables(run_dir, sim_dir);
      const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::printf("\ndemo finished in %.0f s; open %s\n", total, r.report_html.c_str());
    }
  });
}

}  // namespace crackscan::app
