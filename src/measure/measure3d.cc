#include "measure/measure3d.h"

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <stdexcept>
#include <unordered_set>

#include "core/voxel_key.h"
#include "fusion/driver.h"

namespace crackscan::measure {
namespace {

namespace fs = std::filesystem;

/// Cloud points used for planes: within crop_m of a crack-labelled point (all when unlabelled).
std::vector<std::uint32_t> cropToCracks(const io::PointCloud& cloud, double crop_m) {
  std::vector<std::uint32_t> keep;
  if (!(crop_m > 0) || !cloud.has("crack_label")) {
    keep.resize(cloud.size());
    for (std::uint32_t i = 0; i < cloud.size(); ++i) keep[i] = i;
    return keep;
  }
  const auto& lab = cloud.field("crack_label");
  std::unordered_set<std::int64_t> cells;
  auto key = [&](const Eigen::Vector3f& p, int dx, int dy, int dz) {
    return static_cast<std::int64_t>(voxelKeyOf(p, crop_m, dx, dy, dz));
  };
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (lab[i] > 0.5)
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz) cells.insert(key(cloud.xyz[i], dx, dy, dz));
  if (cells.empty()) {
    keep.resize(cloud.size());
    for (std::uint32_t i = 0; i < cloud.size(); ++i) keep[i] = i;
    return keep;
  }
  for (std::uint32_t i = 0; i < cloud.size(); ++i)
    if (cells.count(key(cloud.xyz[i], 0, 0, 0))) keep.push_back(i);
  return keep;
}

}  // namespace

void MeasureOptions::check() const {
  if (images.empty()) throw std::invalid_argument("MeasureOptions.images is empty");
  if (masks_dir.empty()) throw std::invalid_argument("MeasureOptions.masks_dir is empty (final crack masks are needed)");
  keyframes.check();
  stations.check();
  inventory.check();
  if (!(cloud_crop_m >= 0)) throw std::invalid_argument("MeasureOptions.cloud_crop_m must be >= 0");
}

MeasureRun measureRecording(const io::PointCloud& cloud, const Trajectory& trajectory, const Calibration& calib,
                            const MeasureOptions& o) {
  o.check();
  calib.camera.check();
  if (trajectory.empty()) throw std::invalid_argument("measureRecording: the trajectory is empty");
  if (!fs::is_directory(o.masks_dir)) throw std::runtime_error(o.masks_dir + ": masks folder does not exist");
  if (!o.probs_dir.empty() && !fs::is_directory(o.probs_dir))
    throw std::runtime_error(o.probs_dir + ": probability folder does not exist");
  if (cloud.size() == 0) throw std::invalid_argument("measureRecording: the cloud is empty");

  MeasureRun run;
  run.cloud_points = cloud.size();
  // Plane cloud (cropped around crack labels) and its grid; the full cloud drives keyframes.
  const std::vector<std::uint32_t> keep = cropToCracks(cloud, o.cloud_crop_m);
  std::vector<Eigen::Vector3f> pts(keep.size());
  std::vector<Eigen::Vector3f> nrm;
  const bool has_normals = cloud.has("nx") && cloud.has("ny") && cloud.has("nz");
  if (has_normals) nrm.resize(keep.size());
  for (std::size_t k = 0; k < keep.size(); ++k) {
    pts[k] = cloud.xyz[keep[k]];
    if (has_normals)
      nrm[k] = Eigen::Vector3f(static_cast<float>(cloud.field("nx")[keep[k]]), static_cast<float>(cloud.field("ny")[keep[k]]),
                               static_cast<float>(cloud.field("nz")[keep[k]]));
  }
  run.cloud_points_used = pts.size();
  const PointGrid grid(pts, std::max(o.stations.plane_radius_mm * 1e-3, 1e-3));
  fusion::FusionOptions frustum;
  fusion::KeyframeSelector selector(cloud.xyz, calib.camera, o.keyframes, frustum);

  std::size_t index = 0;
  // `load` decodes the image only for keyframes (folders); bags hand it over decoded.
  auto handle = [&](TimeNs stamp, const std::function<cv::Mat()>& load, std::size_t total, const std::string& name,
                    const std::string& file) {
    const std::size_t my_index = index++;
    ImageFrame frame;
    frame.stamp = stamp;
    ++run.images;
    const auto T = fusion::cameraPoseAtImage(trajectory, o.trajectory_frame, calib, frame.stamp);
    if (!T) {
      ++run.out_of_range;
      run.warnings.push_back(name + ": outside the trajectory; skipped");
    } else if (selector.consider(*T).keyframe) {
      const std::string mask_file = fusion::findMask(o.masks_dir, frame.stamp, my_index);
      if (!mask_file.empty()) frame.image = load();
      if (mask_file.empty()) {
        ++run.without_mask;
      } else if (frame.image.empty()) {
        run.warnings.push_back(name + ": cannot read image; skipped");
      } else {
        MeasureView v;
        v.T_world_camera = *T;
        v.camera = fusion::cameraForImage(frame.image, calib.camera, name);
        v.image = frame.image;
        v.mask = fusion::readCrackMap(mask_file);
        v.name = name;
        if (!o.probs_dir.empty()) {
          const std::string pf = fusion::findMask(o.probs_dir, frame.stamp, my_index);
          if (!pf.empty()) v.prob = fusion::readCrackMap(pf);
        }
        if (v.mask.size() != frame.image.size())
          throw std::invalid_argument(mask_file + ": mask is " + std::to_string(v.mask.cols) + "x" +
                                      std::to_string(v.mask.rows) + ", image " + name + " is " +
                                      std::to_string(frame.image.cols) + "x" + std::to_string(frame.image.rows));
        const int vi = static_cast<int>(run.view_measurements.size());
        ViewMeasurement m = measureView(v, vi, pts, grid, o.stations, has_normals ? &nrm : nullptr);
        ViewInfo info;
        info.index = static_cast<int>(my_index);
        info.stamp = frame.stamp;
        info.image = file;
        info.mask = mask_file;
        info.T_world_camera = *T;
        info.samples = m.samples.size();
        for (const auto& s : m.samples) info.good_samples += s.good();
        run.seconds_views += m.seconds;
        run.inventory.views.push_back(info);
        run.view_measurements.push_back(std::move(m));
        ++run.keyframes;
      }
    }
    if (o.progress) o.progress(index, total);
  };

  std::error_code ec;
  fs::path dir(o.images);
  const bool is_dir = fs::is_directory(dir, ec);
  if (is_dir && fs::is_directory(dir / "images", ec)) dir /= "images";
  if (is_dir) {
    const auto files = fusion::listImageFolder(dir.string(), &run.warnings);
    if (files.empty()) throw std::runtime_error(dir.string() + ": no images named <stamp s>.<jpg|png|tif|bmp>");
    for (const auto& [stamp, file] : files) {
      const std::string path = file;
      handle(stamp, [&path] { return cv::imread(path, cv::IMREAD_UNCHANGED); }, files.size(), file, file);
    }
  } else {
    io::RecordingHandlers h;
    h.on_image = [&](const ImageFrame& f) {
      handle(f.stamp, [&f] { return f.image; }, 0, "image " + formatStampSeconds6(f.stamp), "");
    };
    const io::ReadReport rep = io::streamRecording(o.images, h, o.read);
    for (const auto& w : rep.warnings) run.warnings.push_back(w);
  }
  if (run.keyframes == 0) run.warnings.push_back(o.images + ": no keyframe with a crack mask");
  const auto t0 = std::chrono::steady_clock::now();
  CrackInventory views_only = std::move(run.inventory);
  run.inventory = buildInventory(run.view_measurements, o.stations, o.inventory);
  run.inventory.views = std::move(views_only.views);
  run.seconds_inventory = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return run;
}

std::string measureSummaryJson(const MeasureRun& run) {
  const auto& inv = run.inventory;
  nlohmann::json cracks = nlohmann::json::array();
  for (const auto& c : inv.cracks)
    cracks.push_back({{"id", c.id}, {"length_mm", c.length_mm}, {"stations", c.stations.size()},
                      {"stations_measured", c.stations_measured}, {"max_width_mm", c.max_width_mm},
                      {"mean_width_mm", c.mean_width_mm}, {"views", c.views.size()}});
  std::size_t samples = 0, good = 0;
  for (const auto& v : inv.views) samples += v.samples, good += v.good_samples;
  nlohmann::json j{{"images", run.images},
                   {"keyframes", run.keyframes},
                   {"without_mask", run.without_mask},
                   {"out_of_range", run.out_of_range},
                   {"cloud_points", run.cloud_points},
                   {"cloud_points_used", run.cloud_points_used},
                   {"samples", samples},
                   {"good_samples", good},
                   {"cracks", inv.cracks.size()},
                   {"stations", inv.stations()},
                   {"stations_measured", inv.stationsMeasured()},
                   {"width_method", inv.width_method},
                   {"spacing_mm", inv.spacing_mm},
                   {"seconds_views", run.seconds_views},
                   {"seconds_inventory", run.seconds_inventory},
                   {"per_crack", std::move(cracks)},
                   {"warnings", run.warnings.size()}};
  return j.dump(2);
}

}  // namespace crackscan::measure
