#include "sim/simulator.h"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <memory>
#include <random>
#include <stdexcept>

#include "core/atomic_file.h"
#include "core/calibration.h"
#include "io/recording.h"
#include "io/tum.h"
#include "sim/ground_truth.h"
#include "sim/motion.h"
#include "sim/noise.h"
#include "sim/render.h"

namespace crackscan::sim {
namespace fs = std::filesystem;
namespace {

/// Simulated recordings start at this absolute time (like the rig's Unix stamps).
constexpr TimeNs kT0 = 1'700'000'000LL * kNsPerSecond;

std::uint64_t treeBytes(const fs::path& p) {
  std::error_code ec;
  if (fs::is_regular_file(p, ec)) return fs::file_size(p, ec);
  std::uint64_t n = 0;
  if (fs::is_directory(p, ec))
    for (const auto& e : fs::recursive_directory_iterator(p, ec))
      if (e.is_regular_file(ec)) n += e.file_size(ec);
  return n;
}

enum class Kind { kImu, kScan, kImage };
struct Event {
  TimeNs stamp;
  Kind kind;
  std::size_t index;
};

}  // namespace

void SimulateOptions::check() const {
  if (out_dir.empty()) throw std::invalid_argument("out_dir: must be given");
  if (duration_s < 0) throw std::invalid_argument("duration_s: must not be negative");
  if (image_scale < 0 || image_scale > 1) throw std::invalid_argument("image_scale: must be in (0, 1]");
  if (!(station_spacing_mm > 0)) throw std::invalid_argument("station_spacing_mm: must be positive");
  if (camera_rate_hz < 0) throw std::invalid_argument("camera_rate_hz: must not be negative");
}

SimulationSummary simulate(const SceneSpec& spec_in, const SimulateOptions& opt) {
  const auto t_begin = std::chrono::steady_clock::now();
  opt.check();
  auto spec_ptr = std::make_shared<SceneSpec>(spec_in);
  if (opt.image_scale > 0) spec_ptr->rig.image_scale = opt.image_scale;
  if (opt.camera_rate_hz > 0) spec_ptr->rig.camera_rate_hz = opt.camera_rate_hz;
  const SceneSpec& spec = *spec_ptr;
  spec.check();
  const RigSpec& rig = spec.rig;
  Scene scene(spec_ptr);
  const BodyTrajectory traj(spec.trajectory, opt.seed, rig.calibration.T_imu_camera());
  const double duration = opt.duration_s > 0 ? std::min(opt.duration_s, traj.duration()) : traj.duration();

  SimulationSummary sum;
  sum.scene = spec.name;
  sum.duration_s = duration;
  const fs::path out(opt.out_dir);
  ensureDirectory(out.string());
  auto note = [&](const fs::path& p) { sum.files.push_back(p.string()); };

  // Calibration of the rendered images (intrinsics scaled with the image).
  Calibration calib = rig.calibration;
  calib.camera = rig.calibration.camera.scaled(rig.image_scale);
  saveCalibration(calib, (out / "calibration.yaml").string());
  note(out / "calibration.yaml");
  if (!spec.source_path.empty() && fs::exists(spec.source_path)) {
    std::error_code ec;
    fs::copy_file(spec.source_path, out / "scene.yaml", fs::copy_options::overwrite_existing, ec);
    if (!ec) note(out / "scene.yaml");
  }

  // Ground truth that does not depend on the sensors.
  writeCracksJson(scene, (out / "cracks.json").string());
  const auto stations = referenceStations(scene, opt.station_spacing_mm);
  writeStationsCsv(stations, (out / "stations.csv").string());
  writeStationsJson(stations, (out / "stations.json").string());
  writeObjectJson(spec, (out / "object.json").string());
  for (const char* f : {"cracks.json", "stations.csv", "stations.json", "object.json"}) note(out / f);
  sum.cracks = scene.cracks().size();
  sum.stations = stations.size();

  // Sensor streams, merged in time order.
  std::mt19937_64 imu_rng(hashCombine(opt.seed, 1));
  ImuSimOptions imu_opt;
  imu_opt.t_end_s = duration;
  const std::vector<ImuSample> imu = simulateImu(traj, rig, kT0, imu_rng, imu_opt);
  const double sweep_s = 1.0 / rig.lidar_rate_hz;
  const std::size_t n_scans = static_cast<std::size_t>(std::floor(duration / sweep_s + 1e-9));
  const double frame_s = 1.0 / rig.camera_rate_hz;
  const std::size_t n_images =
      opt.write_images ? static_cast<std::size_t>(std::floor(duration / frame_s + 1e-9)) : 0;
  auto imageTime = [&](std::size_t i) { return (static_cast<double>(i) + 0.5) * frame_s; };  // IMU clock [s]
  std::vector<Event> events;
  events.reserve(imu.size() + n_scans + n_images);
  for (std::size_t i = 0; i < imu.size(); ++i) events.push_back({imu[i].t, Kind::kImu, i});
  for (std::size_t k = 0; k < n_scans; ++k) events.push_back({kT0 + fromSeconds(k * sweep_s), Kind::kScan, k});
  for (std::size_t i = 0; i < n_images; ++i)
    events.push_back({kT0 + fromSeconds(imageTime(i) - rig.calibration.camera_time_offset), Kind::kImage, i});
  std::stable_sort(events.begin(), events.end(), [](const Event& a, const Event& b) { return a.stamp < b.stamp; });

  io::WriteOptions wopt;
  wopt.compress_images = opt.compress_images;
  std::unique_ptr<io::RecordingWriter> writer;
  if (opt.format == SimulateOptions::Format::kBag) {
    sum.recording_path = (out / "recording.bag").string();
    writer = io::openBagWriter(sum.recording_path, wopt);
  } else {
    sum.recording_path = (out / "recording").string();
    writer = io::openFolderWriter(sum.recording_path, wopt);
  }
  if (opt.write_masks && n_images > 0) ensureDirectory((out / "masks").string());
  if (opt.write_coverage && n_images > 0) ensureDirectory((out / "masks_coverage").string());

  const CameraModel cam = calib.camera;
  sum.image_width = cam.width;
  sum.image_height = cam.height;
  std::unique_ptr<Renderer> renderer;
  if (n_images > 0) renderer = std::make_unique<Renderer>(scene, cam, rig, spec.light);
  const int S = std::max(1, rig.supersampling);
  std::vector<StampedPose> cam_poses;
  std::uint64_t ss_pixels = 0, all_pixels = 0;
  const std::size_t total = n_images + n_scans;
  std::size_t done = 0;
  for (const Event& e : events) {
    if (e.kind == Kind::kImu) {
      writer->write(imu[e.index]);
      ++sum.imu_samples;
      continue;
    }
    if (e.kind == Kind::kScan) {
      const auto t0 = std::chrono::steady_clock::now();
      std::mt19937_64 rng(hashCombine(opt.seed, 100000 + e.index));
      const LidarScan scan = simulateLidarSweep(scene, traj, rig, e.index * sweep_s, kT0, rng);
      sum.lidar_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      sum.lidar_points += scan.points.size();
      writer->write(scan);
      ++sum.scans;
    } else {
      const double t = imageTime(e.index);
      std::vector<Pose> poses;
      const double blur_s = rig.motion_blur * rig.exposure_time_s;
      if (blur_s > 0) {
        const int n = S * S;
        for (int k = 0; k < n; ++k) poses.push_back(traj.T_world_camera(t + blur_s * ((k + 0.5) / n - 0.5)));
      } else {
        poses.push_back(traj.T_world_camera(t));
      }
      const RenderedImage img = renderer->render(poses, hashCombine(opt.seed, 200000 + e.index));
      sum.camera_rays += img.stats.rays;
      sum.render_seconds += img.stats.seconds;
      sum.mask_pixels += img.stats.crack_pixels;
      ss_pixels += img.stats.supersampled_pixels;
      all_pixels += img.stats.pixels;
      ImageFrame frame;
      frame.stamp = e.stamp;
      frame.image = img.bgr;
      writer->write(frame);
      if (opt.write_masks) {
        const std::string name = (out / "masks" / (formatStampSeconds6(e.stamp) + ".png")).string();
        if (!cv::imwrite(name, img.crack_mask)) throw std::runtime_error("cannot write mask " + name);
      }
      if (opt.write_coverage) {
        const std::string name = (out / "masks_coverage" / (formatStampSeconds6(e.stamp) + ".png")).string();
        if (!cv::imwrite(name, img.crack_coverage)) throw std::runtime_error("cannot write coverage mask " + name);
      }
      cam_poses.push_back({e.stamp, traj.T_world_camera(t)});
      ++sum.images;
    }
    ++done;
    if (opt.progress) opt.progress(done, total);
  }
  writer->close();
  note(sum.recording_path);
  if (opt.write_masks && n_images > 0) note(out / "masks");
  if (opt.write_coverage && n_images > 0) note(out / "masks_coverage");

  // Ground-truth trajectories: body (IMU) at the IMU samples, camera at the image stamps.
  std::vector<StampedPose> body;
  body.reserve(imu.size());
  for (const auto& s : imu) body.push_back({s.t, traj.T_world_imu(toSeconds(s.t - kT0))});
  io::writeTum((out / "gt_body.tum").string(), Trajectory(body));
  note(out / "gt_body.tum");
  if (!cam_poses.empty()) {
    io::writeTum((out / "gt_camera.tum").string(), Trajectory(cam_poses));
    note(out / "gt_camera.tum");
  }

  sum.rays_per_second = sum.render_seconds > 0 ? sum.camera_rays / sum.render_seconds : 0.0;
  sum.supersampled_fraction = all_pixels > 0 ? static_cast<double>(ss_pixels) / all_pixels : 0.0;
  sum.recording_bytes = treeBytes(sum.recording_path);
  sum.total_bytes = treeBytes(out);
  sum.total_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_begin).count();
  return sum;
}

nlohmann::json toJson(const SimulationSummary& s) {
  return {{"scene", s.scene},
          {"recording", s.recording_path},
          {"files", s.files},
          {"images", s.images},
          {"image_size", {s.image_width, s.image_height}},
          {"scans", s.scans},
          {"imu_samples", s.imu_samples},
          {"lidar_points", s.lidar_points},
          {"cracks", s.cracks},
          {"stations", s.stations},
          {"mask_pixels", s.mask_pixels},
          {"duration_s", s.duration_s},
          {"camera_rays", s.camera_rays},
          {"rays_per_second", s.rays_per_second},
          {"supersampled_fraction", s.supersampled_fraction},
          {"render_seconds", s.render_seconds},
          {"lidar_seconds", s.lidar_seconds},
          {"total_seconds", s.total_seconds},
          {"recording_bytes", s.recording_bytes},
          {"total_bytes", s.total_bytes}};
}

}  // namespace crackscan::sim
