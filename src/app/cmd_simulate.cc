// `crackscan simulate`: parse options, run sim::simulate, print the summary.
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

#include "app/commands.h"
#include "core/atomic_file.h"
#include "core/progress.h"
#include "sim/epoch.h"
#include "sim/random_scene.h"
#include "sim/scene_spec.h"
#include "sim/scene_writer.h"
#include "sim/simulator.h"

namespace crackscan::app {
namespace {

std::string mib(std::uint64_t b) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.1f MiB", b / (1024.0 * 1024.0));
  return buf;
}

void printSummary(const sim::SimulationSummary& s, bool json, const std::string& out_dir) {
  const nlohmann::json j = sim::toJson(s);
  writeFileAtomically((std::filesystem::path(out_dir) / "summary.json").string(), j.dump(2) + "\n");
  if (json) {
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::cout << "scene " << s.scene << ": " << s.duration_s << " s simulated in " << s.total_seconds << " s\n"
            << "  recording   " << s.recording_path << " (" << mib(s.recording_bytes) << ")\n"
            << "  images      " << s.images << " (" << s.image_width << "x" << s.image_height << "), "
            << s.mask_pixels << " crack-mask pixels\n"
            << "  lidar       " << s.scans << " sweeps, " << s.lidar_points << " points (" << s.lidar_seconds
            << " s)\n"
            << "  imu         " << s.imu_samples << " samples\n"
            << "  cracks      " << s.cracks << ", reference stations " << s.stations << "\n"
            << "  renderer    " << s.camera_rays << " rays in " << s.render_seconds << " s = "
            << static_cast<std::uint64_t>(s.rays_per_second) << " rays/s (supersampled pixels "
            << 100.0 * s.supersampled_fraction << " %)\n"
            << "  output      " << out_dir << " (" << mib(s.total_bytes) << " in all)\n";
  for (const auto& f : s.files) std::cout << "    " << f << "\n";
}

struct SimArgs {
  std::string scene_file, preset, out;
  std::uint64_t seed = 1;
  std::optional<std::uint64_t> random_seed;
  std::optional<int> epoch;
  bool full = false;
  std::string format = "bag";
  double duration = 0, image_scale = 0, camera_rate = 0;
  bool json = false, compressed = false, no_masks = false, no_images = false, coverage_masks = false;
};

sim::SimulationSummary run(const sim::SceneSpec& spec, const SimArgs& a, std::uint64_t sensor_seed) {
  sim::SimulateOptions o;
  o.out_dir = a.out;
  o.seed = sensor_seed;
  o.format = a.format == "folder" ? sim::SimulateOptions::Format::kFolder : sim::SimulateOptions::Format::kBag;
  o.compress_images = a.compressed;
  o.duration_s = a.duration;
  o.image_scale = a.image_scale;
  o.write_masks = !a.no_masks;
  o.write_coverage = a.coverage_masks;
  o.camera_rate_hz = a.camera_rate;
  o.write_images = !a.no_images;
  auto bar = std::make_shared<ProgressBar>("simulate " + spec.name);
  o.progress = bar->callback();
  if (!a.json) spdlog::info("simulating '{}' into {}", spec.name, a.out);  // keep --json stdout pure
  auto s = sim::simulate(spec, o);
  bar->finish();
  return s;
}

/// With --epoch K: the scene at epoch K (sim/epoch.h), its recording, change.json (the truth of
/// the change since epoch 0) and epoch.yaml (the scene at epoch K, where a file can hold it).
sim::SimulationSummary runScene(const sim::SceneSpec& base, const SimArgs& a) {
  if (!a.epoch) return run(base, a, a.seed);
  std::vector<sim::EpochSpec> applied;
  const sim::SceneSpec at = sim::sceneAtEpoch(base, *a.epoch, a.seed, {}, &applied);
  if (!a.json) spdlog::info("epoch {}: {} epoch change(s) applied, sensor seed {}", *a.epoch, applied.size(),
                            sim::epochSensorSeed(a.seed, *a.epoch));
  auto s = run(at, a, sim::epochSensorSeed(a.seed, *a.epoch));
  const auto out = std::filesystem::path(a.out);
  writeFileAtomically((out / "change.json").string(),
                      sim::changeTruthJson(base, at, *a.epoch, a.seed, applied).dump(1) + "\n");
  s.files.push_back((out / "change.json").string());
  try {
    sim::saveSceneSpec(at, (out / "epoch.yaml").string());
    s.files.push_back((out / "epoch.yaml").string());
  } catch (const std::exception& e) {
    spdlog::warn("epoch.yaml not written: {}", e.what());
  }
  return s;
}

}  // namespace

void addSimulateCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("simulate", "Simulate a handheld recording of a scene, with ground truth");
  auto args = std::make_shared<SimArgs>();
  auto& a = *args;
  auto* scene = cmd->add_option("--scene", a.scene_file, "scene YAML (docs/scene-format.md)")->check(CLI::ExistingFile);
  auto* preset = cmd->add_option("--preset", a.preset, "preset name under configs/scenes (walkway-slab, block, demo)");
  auto* random = cmd->add_option("--random", a.random_seed,
                                 "simulate random scene SEED (0-999 training/tuning, 1000+ evaluation only)");
  scene->excludes(preset);
  random->excludes(scene);
  random->excludes(preset);
  cmd->add_option("--epoch", a.epoch,
                  "simulate epoch K of the scene: its changes applied (growth, new cracks; docs/scene-format.md), "
                  "another path, light and sensor noise; writes change.json")
      ->check(CLI::Range(0, 1000));
  cmd->add_flag("--full", a.full, "with --random: full recording (5 Hz, full resolution, longer path), not reduced");
  cmd->add_option("--out", a.out, "output directory (default with --random: random-SEED)");
  cmd->add_option("--seed", a.seed, "sensor-noise seed")->capture_default_str();
  cmd->add_option("--format", a.format, "recording format")->check(CLI::IsMember({"bag", "folder"}))->capture_default_str();
  cmd->add_option("--duration", a.duration, "simulate only the first S seconds [s]")->check(CLI::NonNegativeNumber);
  cmd->add_option("--image-scale", a.image_scale, "render at this fraction of the full resolution")
      ->check(CLI::Range(0.01, 1.0));
  cmd->add_option("--camera-rate", a.camera_rate, "override the rig's camera frame rate [Hz] (fewer images)")
      ->check(CLI::PositiveNumber);
  cmd->add_flag("--no-images", a.no_images, "LiDAR + IMU only: no camera images are rendered or written");
  cmd->add_flag("--compressed", a.compressed, "bag images as sensor_msgs/CompressedImage (jpeg)");
  cmd->add_flag("--no-masks", a.no_masks, "do not write the crack masks");
  cmd->add_flag("--coverage-masks", a.coverage_masks,
                "also write masks_coverage/: per pixel the fraction of supersamples on a crack (0..255)");
  cmd->add_flag("--json", a.json, "print the summary as JSON");
  cmd->callback([args] {
    SimArgs a = *args;
    if (a.full && !a.random_seed) throw CLI::ValidationError("--full", "only applies to --random SEED");
    if (a.random_seed) {
      sim::RandomSceneOptions ro;
      ro.reduced = !a.full;
      const sim::SceneSpec spec = sim::randomScene(*a.random_seed, ro);
      if (a.out.empty()) a.out = "random-" + std::to_string(*a.random_seed);
      const auto summary = runScene(spec, a);
      // A generated scene has no file to copy: write the one that reproduces it.
      sim::saveSceneSpec(spec, (std::filesystem::path(a.out) / "scene.yaml").string());
      printSummary(summary, a.json, a.out);
      return;
    }
    if (a.scene_file.empty() && a.preset.empty())
      throw CLI::ValidationError("simulate", "give --scene FILE, --preset NAME or --random SEED");
    if (a.out.empty()) throw CLI::ValidationError("--out", "required (output directory)");
    const sim::SceneSpec spec = a.scene_file.empty() ? sim::presetScene(a.preset) : sim::loadSceneSpec(a.scene_file);
    printSummary(runScene(spec, a), a.json, a.out);
  });
}

// `crackscan scene random` lives in cmd_scene.cc, `crackscan demo` (simulate + the whole pipeline) in cmd_run.cc.

}  // namespace crackscan::app
