#pragma once
// The handheld-rig simulator as a whole: scene + trajectory -> recording (ROS1 bag or folder),
// calibration, ground-truth trajectories, crack masks, crack polylines, reference stations and
// the object's true dimensions. Output layout: docs/scene-format.md ("Outputs").
#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "core/progress.h"
#include "sim/scene_spec.h"

namespace crackscan::sim {

struct SimulateOptions {
  std::string out_dir;                  ///< created if missing
  std::uint64_t seed = 1;               ///< sensor noise, tremor, jitter (geometry: scene's geometry_seed)
  enum class Format { kBag, kFolder } format = Format::kBag;
  bool compress_images = false;         ///< bag: sensor_msgs/CompressedImage (jpeg) instead of bgr8
  double duration_s = 0;                ///< > 0: simulate only the first seconds of the trajectory
  double image_scale = 0;               ///< > 0: overrides rig.image_scale
  double camera_rate_hz = 0;            ///< [Hz] > 0: overrides rig.camera_rate_hz (fewer frames, faster)
  bool write_masks = true;              ///< masks/<stamp>.png per image
  bool write_coverage = false;          ///< masks_coverage/<stamp>.png: crack fraction of each pixel (0..255)
  double station_spacing_mm = 10.0;     ///< [mm] reference stations along each crack
  bool write_images = true;             ///< false: LiDAR + IMU only (images are neither rendered nor written)
  ProgressCallback progress;            ///< (done, total) over images + sweeps
  /// Throws std::invalid_argument naming the bad field.
  void check() const;
};

struct SimulationSummary {
  std::string scene;
  std::string recording_path;           ///< bag file or folder
  std::vector<std::string> files;       ///< everything written (top-level files and folders)
  std::size_t images = 0, scans = 0, imu_samples = 0, lidar_points = 0;
  std::size_t cracks = 0, stations = 0, mask_pixels = 0;
  int image_width = 0, image_height = 0;
  double duration_s = 0;                ///< simulated seconds
  std::uint64_t camera_rays = 0;        ///< primary rays of the renderer
  double render_seconds = 0;            ///< wall time inside the renderer
  double rays_per_second = 0;           ///< camera_rays / render_seconds
  double supersampled_fraction = 0;     ///< pixels that got supersampling^2 rays
  double lidar_seconds = 0;
  double total_seconds = 0;
  std::uint64_t recording_bytes = 0;
  std::uint64_t total_bytes = 0;        ///< everything under out_dir
};

/// Runs the simulation; throws std::runtime_error for unwritable output or a bad scene.
SimulationSummary simulate(const SceneSpec& spec, const SimulateOptions& options);

/// summary.json of `crackscan simulate` (every field; image_size = [width, height]).
nlohmann::json toJson(const SimulationSummary& s);

}  // namespace crackscan::sim
