// Benchmark of the simulator: renderer rays/s (median of several renders), seconds for the `demo`
// preset, seconds for the first 10 s of `walkway-slab` at full resolution, and the recording size
// per minute. Usage: simulate_bench [--quick] [--runs N] [--out DIR] [--walkway-seconds S] (--help)
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "sim/motion.h"
#include "sim/render.h"
#include "sim/simulator.h"

using namespace crackscan;
using namespace crackscan::sim;

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

void renderBench(int runs, double scale, bool adaptive) {
  auto spec = std::make_shared<SceneSpec>(presetScene("walkway-slab"));
  spec->rig.adaptive_supersampling = adaptive;
  const Scene scene(spec);
  const BodyTrajectory traj(spec->trajectory, 1, spec->rig.calibration.T_imu_camera());
  const CameraModel cam = spec->rig.calibration.camera.scaled(scale);
  const Renderer r(scene, cam, spec->rig, spec->light);
  std::vector<double> rps, pps;
  RenderStats last;
  for (int i = 0; i < runs; ++i) {
    const RenderedImage img = r.render({traj.T_world_camera(20.0 + i)}, static_cast<std::uint64_t>(i));
    rps.push_back(img.stats.rays / img.stats.seconds);
    pps.push_back(img.stats.pixels / img.stats.seconds);
    last = img.stats;
  }
  std::printf("render walkway-slab %dx%d ss=%d adaptive=%d: median %.3g rays/s, %.3g px/s (%d runs; last: %.2f s, "
              "%.1f %% pixels supersampled, %.2f rays/px)\n",
              cam.width, cam.height, spec->rig.supersampling, adaptive ? 1 : 0, median(rps), median(pps), runs,
              last.seconds, 100.0 * last.supersampled_pixels / last.pixels,
              static_cast<double>(last.rays) / last.pixels);
}

void simBench(const std::string& preset, double duration, const std::string& out, bool compressed) {
  SceneSpec spec = presetScene(preset);
  SimulateOptions o;
  o.out_dir = out;
  o.duration_s = duration;
  o.compress_images = compressed;
  const SimulationSummary s = simulate(spec, o);
  const double mb_per_min = s.recording_bytes / 1e6 / s.duration_s * 60.0;
  std::printf("simulate %s (%.1f s, %dx%d, %zu images, %zu sweeps%s): %.1f s total (render %.1f s at %.3g rays/s, "
              "lidar %.1f s); recording %.1f MB = %.0f MB per minute\n",
              preset.c_str(), s.duration_s, s.image_width, s.image_height, s.images, s.scans,
              compressed ? ", jpeg" : "", s.total_seconds, s.render_seconds, s.rays_per_second, s.lidar_seconds,
              s.recording_bytes / 1e6, mb_per_min);
}

}  // namespace

int main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // figures appear as they are measured
  bool quick = false;
  int runs = 5;
  double walkway_s = 10.0;
  std::string out = (std::filesystem::temp_directory_path() / "crackscan_simulate_bench").string();
  CLI::App app{"Simulator: renderer rays/s, demo preset seconds, walkway-slab seconds, recording MB per minute"};
  app.add_flag("--quick", quick, "renderer figures and the demo preset only");
  app.add_option("--runs", runs, "renders per figure (median)")->capture_default_str();
  app.add_option("--out", out, "scratch folder for the simulated recordings")->capture_default_str();
  app.add_option("--walkway-seconds", walkway_s, "[s] of walkway-slab to simulate")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    renderBench(runs, 0.25, true);
    renderBench(std::max(1, runs / 2), 0.25, false);
    simBench("demo", 0, out + "/demo", false);
    if (!quick) {
      simBench("walkway-slab", walkway_s, out + "/walkway", false);
      std::filesystem::remove_all(out + "/walkway");
    }
    std::filesystem::remove_all(out + "/demo");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "simulate_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
