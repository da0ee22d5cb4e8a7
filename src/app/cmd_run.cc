// `crackscan run` (the whole pipeline, src/pipeline) and `crackscan demo` (simulate the demo scene,
// then run the pipeline on it with its ground truth).
#include <spdlog/spdlog.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "core/progress.h"
#include "pipeline/options.h"
#include "pipeline/pipeline.h"
#include "pipeline/run_summary.h"
#include "sim/scene_spec.h"
#include "sim/simulator.h"

namespace crackscan::app {
namespace {

namespace fs = std::filesystem;

struct RunArgs {
  std::string recording, calib, out, gt, sam_checkpoint, from, to, config, trajectory, gt_masks, frame;
  double downscale = 0;
  bool print_config = false, markdown = false, json = false, resume = false, profile = false;
};

struct DemoArgs {
  std::string out = "crackscan-demo", config;
  std::uint64_t seed = 1;
  bool json = false, reuse_sim = false;
};

std::string stageList() {
  std::string s;
  for (const auto& d : pipeline::stageTable()) s += (s.empty() ? "" : ", ") + d.name;
  return s;
}

void printRun(const pipeline::RunResult& r, const std::string& out, const std::string& gt, bool json) {
  std::cout << pipeline::resultText(r, json);
  if (!json && !r.cracks_json.empty()) std::cout << "\n" << pipeline::tablesText(out, gt);
}

/// What `run` and `demo` both hand to the pipeline (--recording, --calib, --out, --gt, --config, --frame).
pipeline::RunInputs runInputs(const std::string& recording, const std::string& calib, const std::string& out,
                              const std::string& gt, const std::string& config, const std::string& frame = "") {
  pipeline::RunInputs in;
  in.recording = recording;
  in.calibration = calib;
  in.out_dir = out;
  in.gt_dir = gt;
  in.config_file = config;
  in.frame_file = frame;
  return in;
}

void runCommand(const RunArgs& a) {
  // --resume without option flags continues with the interrupted run's effective options.
  const std::string resumed_config = (fs::path(a.out) / "config.yaml").string();
  const bool options_given = !a.config.empty() || a.downscale > 0 || !a.sam_checkpoint.empty() || !a.gt_masks.empty();
  const bool reuse_config = a.resume && !options_given && !a.out.empty() && fs::exists(resumed_config);
  pipeline::PipelineOptions o = reuse_config      ? pipeline::loadPipelineOptions(resumed_config)
                                : a.config.empty() ? pipeline::PipelineOptions{}
                                                   : pipeline::loadPipelineOptions(a.config);
  if (a.downscale > 0) o.segmentation.downscale = a.downscale;
  if (!a.sam_checkpoint.empty()) o.refinement.method = "sam", o.refinement.sam_checkpoint = a.sam_checkpoint;
  if (!a.gt_masks.empty()) o.segmentation.masks_dir = a.gt_masks;
  o.check();
  if (a.print_config) {
    std::cout << (a.markdown ? pipeline::toMarkdown(o) : pipeline::toYaml(o));
    return;
  }
  if (a.out.empty()) throw CLI::ValidationError("run", "--out is required");
  if (a.resume && !a.from.empty()) throw CLI::ValidationError("run", "--resume and --from exclude each other");
  if (a.calib.empty() && !a.resume) throw CLI::ValidationError("run", "--calib is required");
  pipeline::RunInputs in = runInputs(a.recording, a.calib, a.out, a.gt, a.config, a.frame);
  in.trajectory = a.trajectory;
  in.resume = a.resume;
  in.profile = a.profile;
  if (!a.from.empty()) in.from = pipeline::stageFromString(a.from);
  if (!a.to.empty()) in.to = pipeline::stageFromString(a.to);
  if (a.recording.empty() && !a.resume && pipeline::needsRecording(in))
    throw CLI::ValidationError("run", "--recording is required (unless resuming from a stage after the last one that reads it)");
  // A file-size limit (ulimit -f) must fail the write with EFBIG and a message naming the file,
  // not kill the run with SIGXFSZ.
  std::signal(SIGXFSZ, SIG_IGN);
  const pipeline::RunResult r = pipeline::runPipeline(in, o);
  printRun(r, a.out, a.gt, a.json);
  if (a.profile && !a.json) std::cout << pipeline::profileText(r);
}

void demoCommand(const DemoArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::string sim_dir = (fs::path(a.out) / "sim").string(), run_dir = (fs::path(a.out) / "run").string();
  if (!(a.reuse_sim && fs::exists(fs::path(sim_dir) / "summary.json"))) {
    sim::SimulateOptions so;
    so.out_dir = sim_dir;
    so.seed = a.seed;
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
  if (!a.config.empty()) o = pipeline::loadPipelineOptions(a.config, o);
  o.check();
  const pipeline::RunInputs in = runInputs((fs::path(sim_dir) / "recording.bag").string(),
                                            (fs::path(sim_dir) / "calibration.yaml").string(), run_dir, sim_dir, a.config);
  spdlog::info("[demo] crackscan run --recording {} --calib {} --gt {} --out {}", in.recording, in.calibration,
               in.gt_dir, in.out_dir);
  const auto r = pipeline::runPipeline(in, o);
  printRun(r, run_dir, sim_dir, a.json);
  if (!a.json)
    std::printf("\ndemo finished in %.0f s; open %s\n",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), r.report_html.c_str());
}

}  // namespace

void addRunCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("run", "The whole pipeline: " + stageList() + " -> report.html");
  auto a = std::make_shared<RunArgs>();
  cmd->add_option("--recording", a->recording, "ROS1 bag or extractor folder")->check(CLI::ExistingPath);
  cmd->add_option("--calib", a->calib, "calibration YAML")->check(CLI::ExistingFile);
  cmd->add_option("--out", a->out, "output folder (stage folders, cloud.ply, cracks.json/csv, report.html)");
  cmd->add_option("--gt", a->gt, "simulator ground-truth folder (crackscan simulate --out): adds table 6 etc.")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--sam-checkpoint", a->sam_checkpoint, "SAM checkpoint: refinement.method sam")->check(CLI::ExistingFile);
  cmd->add_option("--from", a->from, "resume from this stage (" + stageList() + ")");
  cmd->add_option("--to", a->to, "stop after this stage");
  cmd->add_flag("--profile", a->profile,
                "print and write OUT/profile.json: per stage wall, CPU and peak memory, and the slowest sub-steps");
  cmd->add_flag("--resume", a->resume,
                "continue an interrupted run in --out after its last complete stage (OUT/manifest.json); the "
                "inputs and options default to the interrupted run's");
  cmd->add_option("--config", a->config, "pipeline options YAML (see --print-config)")->check(CLI::ExistingFile);
  cmd->add_option("--trajectory", a->trajectory, "TUM T_world_imu trajectory: skip the odometry")->check(CLI::ExistingFile);
  cmd->add_option("--frame", a->frame, "frame YAML of cloud.las, cracks.geojson (docs/frames.md)")->check(CLI::ExistingFile);
  cmd->add_option("--downscale", a->downscale, "segmentation.downscale: run the network at 1/F resolution");
  cmd->add_option("--masks", a->gt_masks, "segmentation.masks_dir: use these crack maps instead of the model")
      ->check(CLI::ExistingDirectory);
  cmd->add_flag("--print-config", a->print_config, "print every option with its default (and --config applied), exit");
  cmd->add_flag("--markdown", a->markdown, "with --print-config: as the Markdown reference (docs/options.md)");
  cmd->add_flag("--json", a->json, "print the result summary as JSON");
  cmd->callback([a] { runCommand(*a); });
}

void addDemoCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("demo", "Simulate the demo scene (configs/scenes/demo.yaml) and run the whole "
                                         "pipeline on it with its ground truth");
  auto a = std::make_shared<DemoArgs>();
  cmd->add_option("--out", a->out, "output folder (sim/ = simulation, run/ = pipeline)")->capture_default_str();
  cmd->add_option("--seed", a->seed, "sensor-noise seed")->capture_default_str();
  cmd->add_option("--config", a->config, "pipeline options YAML")->check(CLI::ExistingFile);
  cmd->add_flag("--reuse-sim", a->reuse_sim, "reuse OUT/sim when it holds a finished simulation");
  cmd->add_flag("--json", a->json, "print the result summary as JSON");
  cmd->callback([a] { demoCommand(*a); });
}

}  // namespace crackscan::app
