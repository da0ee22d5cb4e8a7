// Keyframes: the images of the recording with a pose that pass the selector (motion, overlap with
// the cleaned cloud), written as uncompressed TIFF with keyframes.json and the calibration for their size.
#include "pipeline/stages/keyframes.h"

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>

#include "core/profile.h"
#include "core/atomic_file.h"
#include "core/calibration.h"
#include "core/pose_json.h"
#include "core/progress.h"
#include "fusion/driver.h"
#include "fusion/poses.h"
#include "io/ply.h"
#include "io/recording.h"
#include "pipeline/stage_context.h"

namespace crackscan::pipeline {
namespace {
using json = nlohmann::json;

/// Camera model for images of `w` x `h`: the calibration's, or a uniformly scaled copy; otherwise
/// an error naming both sizes.
CameraModel cameraForSize(const CameraModel& cam, int w, int h, const std::string& what, const std::string& calib) {
  if (w == cam.width && h == cam.height) return cam;
  const double fx = static_cast<double>(w) / cam.width, fy = static_cast<double>(h) / cam.height;
  if (std::abs(fx - fy) * std::max(cam.width, cam.height) < 1.0) {
    CameraModel c = cam.scaled(fx);
    c.width = w;
    c.height = h;
    return c;
  }
  throw std::runtime_error(what + " is " + std::to_string(w) + "x" + std::to_string(h) + " but the calibration " +
                           calib + " has camera.resolution " + std::to_string(cam.width) + "x" +
                           std::to_string(cam.height) + " (not a uniform scale): calibration mismatch");
}

void run(StageContext& ctx) {
  const std::string images = ctx.own("images");
  ensureDirectory(images);
  const Trajectory traj = ctx.trajectory();
  io::PointCloud cloud;
  {
    ScopedStep step("keyframes/read cloud");
    cloud = io::readCloud(ctx.file("cleaning/cloud_clean.ply"));
  }
  const Calibration& calib0 = ctx.calibration;
  const PipelineOptions& o = ctx.options;
  const std::string& recording = ctx.inputs.recording;
  io::ReadOptions ro;
  ro.imu_acc_in_g = calib0.imu_acc_in_g;
  std::optional<fusion::KeyframeSelector> selector;
  Calibration calib = calib0;
  json list = json::array();
  std::size_t index = 0, out_of_range = 0, not_kf = 0;
  ProgressBar bar("keyframes");
  AsyncImageWriter writer;  // encodes keyframe k while image k + 1 is decoded
  io::RecordingHandlers h;
  h.on_image = [&](const ImageFrame& f) {
    const std::size_t i = index++;
    if (!selector) {
      calib.camera = cameraForSize(calib0.camera, f.image.cols, f.image.rows, "image " + formatStampSeconds6(f.stamp),
                                   ctx.inputs.calibration);
      if (calib.camera.width != calib0.camera.width)
        ctx.warn(fmt::format("images are {}x{}, the calibration {}x{}: intrinsics scaled", f.image.cols, f.image.rows,
                             calib0.camera.width, calib0.camera.height));
      selector.emplace(cloud.xyz, calib.camera, o.keyframes, o.fusion);
    } else if (f.image.cols != calib.camera.width || f.image.rows != calib.camera.height) {
      throw std::runtime_error(fmt::format("{}: image {} is {}x{}, earlier images {}x{}", recording,
                                           formatStampSeconds6(f.stamp), f.image.cols, f.image.rows,
                                           calib.camera.width, calib.camera.height));
    }
    const auto T = fusion::cameraPoseAtImage(traj, fusion::TrajectoryFrame::kImu, calib, f.stamp);
    if (!T) {
      ++out_of_range;
      return;
    }
    fusion::KeyframeDecision d{true, "all", 0, 0, 0};
    if (o.keyframes.enabled) {
      ScopedStep step("keyframes/select");
      d = selector->consider(*T);
    }
    if (!d.keyframe) {
      ++not_kf;
      return;
    }
    const std::string name = formatStampSeconds6(f.stamp);
    cv::Mat img = f.image;
    if (img.depth() != CV_8U) img.convertTo(img, CV_8U, 1.0 / 257);
    {
      ScopedStep step("keyframes/write image (wait)");
      writer.write(images + "/" + name + ".tif", img, rawTiff());
    }
    list.push_back({{"index", i}, {"stamp_ns", f.stamp}, {"name", name}, {"reason", d.reason},
                    {"translation_m", d.translation_m}, {"rotation_deg", d.rotation_deg}, {"overlap", d.overlap},
                    {"T_world_camera", poseToJson(*T)}});
    bar.update(i + 1, 0);
  };
  const io::ReadReport rep = io::streamRecording(recording, h, ro);
  writer.finish();
  bar.finish();
  for (const auto& w : rep.warnings) ctx.warn(w);
  if (index == 0) throw std::runtime_error(recording + ": no camera images (topic " + ro.topics.image + ")");
  if (out_of_range)
    ctx.warn(fmt::format("{} of {} images lie outside the trajectory's time range and are skipped", out_of_range, index));
  if (list.empty()) throw std::runtime_error("no keyframe: no image has a pose and sees the cleaned cloud");
  saveCalibration(calib, ctx.own("calibration.yaml"));
  writeFileAtomically(ctx.own("keyframes.json"), json{{"images", index},
                                                      {"out_of_range", out_of_range},
                                                      {"not_keyframe", not_kf},
                                                      {"keyframes", list}}
                                                         .dump(1) +
                                                     "\n");
  ctx.record.summary = {{"images", index}, {"keyframes", list.size()}, {"out_of_range", out_of_range},
                        {"detail", fmt::format("{} keyframes of {} images", list.size(), index)}};
}

}  // namespace

std::string keyframeImageFile(const std::string& images_dir, const std::string& name) {
  const std::string tif = images_dir + "/" + name + ".tif", png = images_dir + "/" + name + ".png";
  std::error_code ec;
  if (!std::filesystem::exists(tif, ec) && std::filesystem::exists(png, ec)) return png;
  return tif;
}

std::vector<Keyframe> readKeyframes(const std::string& p) {
  const json j = readJson(p);
  std::vector<Keyframe> v;
  try {
    const auto& arr = j.at("keyframes");
    for (std::size_t i = 0; i < arr.size(); ++i) {
      const auto& e = arr[i];
      Keyframe k;
      k.index = e.at("index").get<std::size_t>();
      k.stamp = e.at("stamp_ns").get<TimeNs>();
      k.name = e.at("name").get<std::string>();
      k.T_world_camera = poseFromJson(e.at("T_world_camera"), p + ": keyframes[" + std::to_string(i) + "].T_world_camera");
      v.push_back(k);
    }
  } catch (const json::exception& e) {
    throw std::runtime_error(p + ": bad keyframe entry (" + e.what() + ")");
  }
  return v;
}

StageDef keyframesStage() {
  return {"keyframes", "03-keyframes", {"odometry/trajectory_imu.tum", "cleaning/cloud_clean.ply"},
          {"keyframes.json", "images", "calibration.yaml"}, {}, {"keyframes"}, run, /*reads_recording=*/true};
}

}  // namespace crackscan::pipeline
