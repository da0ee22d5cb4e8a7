// Benchmark of the LiDAR simulator: median wall time per sweep and points per second on the
// walkway-slab preset (or, without configs, a built-in slab on a plane), plus the trajectory cost.
// Usage: lidar_bench [SWEEPS=20] [THREADS=0 (TBB default)] [PRESET=walkway-slab]   (--help)
#include <CLI/CLI.hpp>
#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "sim/motion.h"
#include "sim/scene_spec.h"

using namespace crackscan;
using namespace crackscan::sim;

namespace {

std::shared_ptr<SceneSpec> slabScene() {
  auto spec = std::make_shared<SceneSpec>();
  spec->name = "lidar_bench";
  MaterialSpec concrete;
  concrete.name = "concrete";
  concrete.lidar_reflectivity = 0.35;
  MaterialSpec ground;
  ground.name = "ground";
  ground.type = MaterialType::kPlain;
  ground.lidar_reflectivity = 0.15;
  ground.is_concrete = false;
  spec->materials = {concrete, ground};
  PrimitiveSpec floor;
  floor.name = "ground";
  floor.type = PrimitiveType::kPlane;
  floor.size = Vec3(0, 0, 0);  // unbounded
  floor.material = 1;
  PrimitiveSpec slab;
  slab.name = "slab";
  slab.type = PrimitiveType::kBox;
  slab.size = Vec3(1.58, 0.30, 0.08);
  slab.T_world_local = makePose(Quat::Identity(), Vec3(0, 0, 0.45));
  slab.is_object = true;
  PrimitiveSpec support = slab;
  support.name = "support";
  support.size = Vec3(0.2, 0.3, 0.41);
  support.T_world_local = makePose(Quat::Identity(), Vec3(0, 0, 0.205));
  support.is_object = false;
  spec->primitives = {floor, slab, support};
  spec->trajectory.radius_x = 1.6;
  spec->trajectory.radius_y = 1.0;
  spec->trajectory.look_at = Vec3(0, 0, 0.45);
  spec->rig.lidar_max_range_m = 20.0;
  return spec;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"LiDAR simulator: time per sweep, points and rays per second, the trajectory's share"};
  int sweeps = 20, threads = 0;
  std::string preset = "walkway-slab";
  app.add_option("sweeps", sweeps, "sweeps spread over 100 s of the path")->capture_default_str();
  app.add_option("threads", threads, "TBB threads (0: TBB default)")->capture_default_str();
  app.add_option("preset", preset, "scene preset (the built-in slab when it is unavailable)")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  sweeps = std::max(1, sweeps);
  std::unique_ptr<tbb::global_control> limit;
  if (threads > 0) limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, threads);

  std::shared_ptr<SceneSpec> spec;
  try {
    spec = std::make_shared<SceneSpec>(presetScene(preset));
  } catch (const std::exception& e) {
    std::printf("preset '%s' unavailable (%s); using the built-in slab\n", preset.c_str(), e.what());
    spec = slabScene();
  }
  const Scene scene(spec);
  const BodyTrajectory traj(spec->trajectory, 1, spec->rig.calibration.T_imu_camera());
  std::mt19937_64 rng(1);

  using Clock = std::chrono::steady_clock;
  std::vector<double> ms;
  std::size_t points = 0;
  for (int i = 0; i < sweeps; ++i) {
    const double t_start = 5.0 + i * (100.0 / sweeps);
    const auto a = Clock::now();
    const LidarScan scan = simulateLidarSweep(scene, traj, spec->rig, t_start, 0, rng);
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - a).count());
    points += scan.points.size();
  }
  // Split of the cost: the same sweeps with a constant appearance (ray casting + trajectory only).
  std::vector<double> ms_raycast;
  const RaycastFn raycast = [&scene](const Ray& r, double a, double b) { return scene.raycast(r, a, b); };
  const AppearanceFn flat = [](const SurfaceHit&) { return Appearance{}; };
  for (int i = 0; i < sweeps; ++i) {
    const auto a = Clock::now();
    const LidarScan scan = simulateLidarSweep(raycast, flat, traj, spec->rig, 5.0 + i * (100.0 / sweeps), 0, rng);
    ms_raycast.push_back(std::chrono::duration<double, std::milli>(Clock::now() - a).count());
  }
  // Trajectory cost alone: one pose per column.
  const int columns = lidarColumns(spec->rig);
  const auto a = Clock::now();
  double sink = 0;
  for (int j = 0; j < columns; ++j) sink += traj.T_world_imu(50.0 + lidarColumnTimeOffset(spec->rig, j)).translation().x();
  const double traj_ms = std::chrono::duration<double, std::milli>(Clock::now() - a).count();

  const double med = median(ms);
  const double per_sweep = static_cast<double>(points) / sweeps;
  std::printf("lidar_bench: scene '%s', %d sweeps of %d x %d beams, threads %s\n", spec->name.c_str(), sweeps,
              columns, spec->rig.lidar_channels,
              threads > 0 ? std::to_string(threads).c_str() : "default");
  std::printf("  median %.2f ms/sweep (min %.2f, max %.2f), %.0f points/sweep, %.3g points/s, %.3g rays/s\n", med,
              *std::min_element(ms.begin(), ms.end()), *std::max_element(ms.begin(), ms.end()), per_sweep,
              per_sweep / (med * 1e-3), columns * spec->rig.lidar_channels / (med * 1e-3));
  std::printf("  without Scene::appearance (raycast + poses): median %.2f ms/sweep\n", median(ms_raycast));
  std::printf("  trajectory poses alone: %.2f ms/sweep (single thread)%s\n", traj_ms, sink == 12345.678 ? " " : "");
  return 0;
}
