#include "fusion/driver.h"

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <stdexcept>

#include "core/atomic_file.h"
#include "core/pose_json.h"
#include "fusion/normals.h"

namespace crackscan::fusion {
namespace fs = std::filesystem;
namespace {

bool isImageExt(std::string ext) {
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".tif" || ext == ".tiff" || ext == ".bmp";
}

}  // namespace

std::vector<std::pair<TimeNs, std::string>> listImageFolder(const std::string& dir, std::vector<std::string>* warnings) {
  std::vector<std::pair<TimeNs, std::string>> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file() || !isImageExt(e.path().extension().string())) continue;
    const std::string stem = e.path().stem().string();
    char* end = nullptr;
    const double s = std::strtod(stem.c_str(), &end);
    if (end == stem.c_str() || *end != '\0' || !std::isfinite(s)) {
      warnings->push_back(e.path().string() + ": name is not a stamp in seconds; skipped");
      continue;
    }
    out.emplace_back(fromSeconds(s), e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

CameraModel cameraForImage(const cv::Mat& img, const CameraModel& cam, const std::string& name, bool* scaled) {
  if (scaled) *scaled = false;
  if (img.cols == cam.width && img.rows == cam.height) return cam;
  const double fx = static_cast<double>(img.cols) / cam.width, fy = static_cast<double>(img.rows) / cam.height;
  if (std::abs(fx - fy) * std::max(cam.width, cam.height) < 1.0) {
    if (scaled) *scaled = true;
    CameraModel c = cam.scaled(fx);
    c.width = img.cols;
    c.height = img.rows;
    return c;
  }
  throw std::invalid_argument(name + ": image is " + std::to_string(img.cols) + "x" + std::to_string(img.rows) +
                              " but the calibration's camera is " + std::to_string(cam.width) + "x" +
                              std::to_string(cam.height) + " (not a uniform scale)");
}


std::string findMask(const std::string& masks_dir, TimeNs stamp, std::size_t index) {
  if (masks_dir.empty()) return "";
  std::error_code ec;
  const fs::path by_stamp = fs::path(masks_dir) / (formatStampSeconds6(stamp) + ".png");
  if (fs::is_regular_file(by_stamp, ec)) return by_stamp.string();
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%06zu.png", index);
  const fs::path by_index = fs::path(masks_dir) / buf;
  if (fs::is_regular_file(by_index, ec)) return by_index.string();
  return "";
}

cv::Mat readCrackMap(const std::string& path) {
  cv::Mat m = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (m.empty()) throw std::runtime_error(path + ": cannot read crack map");
  if (m.depth() != CV_8U && m.depth() != CV_16U)
    throw std::runtime_error(path + ": crack map must be 8-bit or 16-bit, got depth " + std::to_string(m.depth()));
  if (m.channels() > 1) {
    cv::Mat ch;
    cv::extractChannel(m, ch, 0);
    m = ch;
  }
  return m;
}

namespace {

// LiDAR origin at each point's time, then orientNormalsTowards (writes nx ny nz back).
void orientTowardsLidar(io::PointCloud* cloud, const Trajectory& trajectory, TrajectoryFrame frame,
                        const Calibration& calib, FusionRun* run) {
  const std::size_t n = cloud->size();
  const auto& time = cloud->field("time");
  const Pose T_body_lidar = frame == TrajectoryFrame::kImu ? calib.T_imu_lidar : calib.T_lidar_camera.inverse();
  std::vector<Eigen::Vector3f> origins(n, Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
  std::vector<Eigen::Vector3f> normals(n);
  auto &nx = cloud->fields.at("nx"), &ny = cloud->fields.at("ny"), &nz = cloud->fields.at("nz");
  for (std::size_t i = 0; i < n; ++i) {
    normals[i] = Eigen::Vector3d(nx[i], ny[i], nz[i]).cast<float>();
    if (!std::isfinite(time[i])) continue;
    const auto T = trajectory.tryAt(static_cast<TimeNs>(std::llround(time[i] * 1e9)));
    if (T) origins[i] = (*T * T_body_lidar).translation().cast<float>();
  }
  orientNormalsTowards(cloud->xyz, origins, &normals);
  for (std::size_t i = 0; i < n; ++i) {
    if (!origins[i].allFinite()) {
      ++run->normals_without_origin;
      normals[i].setZero();  // unknown side: no back-face test for this point
    } else {
      ++run->normals_towards_sensor;
    }
    nx[i] = normals[i].x();
    ny[i] = normals[i].y();
    nz[i] = normals[i].z();
  }
  if (run->normals_without_origin > 0)
    run->warnings.push_back("normals: " + std::to_string(run->normals_without_origin) + " of " + std::to_string(n) +
                            " points have a time outside the trajectory; no back-face test for them");
}

}  // namespace

FusionRun fuseRecording(const io::PointCloud& cloud, const Trajectory& trajectory, const Calibration& calib,
                        const DriverOptions& o) {
  o.fusion.check();
  o.keyframes.check();
  calib.camera.check();
  if (trajectory.empty()) throw std::invalid_argument("fuseRecording: the trajectory is empty");
  if (!o.masks_dir.empty() && !fs::is_directory(o.masks_dir))
    throw std::runtime_error(o.masks_dir + ": masks folder does not exist");

  FusionRun run;
  FusionOptions fopt = o.fusion;
  const io::PointCloud* fused_cloud = &cloud;
  io::PointCloud oriented;
  const bool can_orient = cloud.has("nx") && cloud.has("ny") && cloud.has("nz") && cloud.has("time");
  if (fopt.back_face_culling && !fopt.normals_outward && can_orient) {
    oriented = cloud;
    orientTowardsLidar(&oriented, trajectory, o.trajectory_frame, calib, &run);
    fopt.normals_outward = true;
    fused_cloud = &oriented;
  }
  FusionAccumulator acc(*fused_cloud, fopt);
  KeyframeSelector selector(acc.points(), calib.camera, o.keyframes, o.fusion);
  std::size_t index = 0;
  bool warned_scale = false;

  auto handle = [&](const ImageFrame& frame, std::size_t total, const std::string& name) {
    const auto t0 = std::chrono::steady_clock::now();
    ImageRecord rec;
    rec.index = index;
    rec.stamp = frame.stamp;
    rec.t_trajectory = trajectoryTimeOfImage(o.trajectory_frame, calib, frame.stamp);
    const auto T = cameraPoseAtImage(trajectory, o.trajectory_frame, calib, frame.stamp);
    if (!T) {
      rec.status = "out-of-range";
      ++run.out_of_range;
      run.warnings.push_back(name + ": trajectory time " + formatStampSeconds6(rec.t_trajectory) +
                             " outside the trajectory [" + formatStampSeconds6(trajectory.startTime()) + ", " +
                             formatStampSeconds6(trajectory.endTime()) + "]; image skipped");
    } else {
      rec.has_pose = true;
      rec.T_world_camera = *T;
      const KeyframeDecision d = selector.consider(*T);
      rec.keyframe_reason = d.reason;
      if (!d.keyframe) {
        rec.status = d.reason == "no-points" ? "no-points" : "not-keyframe";
        ++(d.reason == "no-points" ? run.no_points : run.not_keyframe);
      } else {
        ViewInput v;
        v.T_world_camera = *T;
        bool scaled = false;
        v.camera = cameraForImage(frame.image, calib.camera, name, &scaled);
        if (scaled && !warned_scale) {
          warned_scale = true;
          run.warnings.push_back(name + ": image size differs from the calibration by a uniform scale; intrinsics scaled");
        }
        v.image = frame.image;
        v.name = name;
        rec.mask = findMask(o.masks_dir, frame.stamp, index);
        if (!rec.mask.empty()) {
          v.crack = readCrackMap(rec.mask);
          v.crack_name = rec.mask;
        } else if (!o.masks_dir.empty()) {
          ++run.without_mask;
        }
        const ViewStats st = acc.addView(v);
        if (st.hpr_failed) run.warnings.push_back(name + ": HPR failed (" + st.hpr_error + "); z-buffer used");
        rec.frustum_points = st.frustum_points;
        rec.visible_points = st.visible_points;
        rec.status = "fused";
        ++run.fused;
      }
    }
    rec.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    run.images.push_back(rec);
    ++index;
    if (o.progress) o.progress(index, total);
  };

  std::error_code ec;
  const bool is_dir = fs::is_directory(o.images, ec);
  const bool recording_folder = is_dir && fs::is_directory(fs::path(o.images) / "lidar", ec) &&
                                fs::is_regular_file(fs::path(o.images) / "imu.csv", ec);
  if (is_dir && !recording_folder) {
    fs::path dir(o.images);
    if (fs::is_directory(dir / "images", ec)) dir /= "images";
    const auto files = listImageFolder(dir.string(), &run.warnings);
    if (files.empty()) throw std::runtime_error(dir.string() + ": no images named <stamp s>.<jpg|png|tif|bmp>");
    for (const auto& [stamp, file] : files) {
      ImageFrame f;
      f.stamp = stamp;
      f.image = cv::imread(file, cv::IMREAD_UNCHANGED);
      if (f.image.empty()) {
        run.warnings.push_back(file + ": cannot read image; skipped");
        ++index;
        continue;
      }
      handle(f, files.size(), file);
    }
  } else {
    io::RecordingHandlers h;
    h.on_image = [&](const ImageFrame& f) { handle(f, 0, "image " + formatStampSeconds6(f.stamp)); };
    run.read_report = io::streamRecording(o.images, h, o.read);
    for (const auto& w : run.read_report.warnings) run.warnings.push_back(w);
  }
  if (index == 0) run.warnings.push_back(o.images + ": no images");
  run.result = acc.finish();
  for (const auto& w : run.result.warnings) run.warnings.push_back(w);
  return run;
}

void writeImagesJson(const FusionRun& run, const std::string& path) {
  nlohmann::json j;
  j["units"] = {{"t", "m (world)"}, {"stamp", "s (camera clock)"}, {"t_trajectory", "s"}};
  j["summary"] = {{"images", run.images.size()}, {"fused", run.fused}, {"out_of_range", run.out_of_range},
                  {"not_keyframe", run.not_keyframe}, {"no_points", run.no_points},
                  {"without_mask", run.without_mask}};
  nlohmann::json arr = nlohmann::json::array();
  for (const auto& r : run.images) {
    nlohmann::json e{{"index", r.index},
                     {"stamp", formatStampSeconds6(r.stamp)},
                     {"t_trajectory", formatStampSeconds6(r.t_trajectory)},
                     {"status", r.status},
                     {"keyframe_reason", r.keyframe_reason},
                     {"frustum_points", r.frustum_points},
                     {"visible_points", r.visible_points},
                     {"mask", r.mask},
                     {"seconds", r.seconds}};
    if (r.has_pose) e["T_world_camera"] = poseToJson(r.T_world_camera);
    arr.push_back(std::move(e));
  }
  j["images"] = std::move(arr);
  j["warnings"] = run.warnings;
  writeFileAtomically(path, j.dump(1) + "\n");
}

}  // namespace crackscan::fusion
