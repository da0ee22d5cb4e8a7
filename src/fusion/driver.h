#pragma once
// Fusion of a whole recording: images streamed one at a time from a bag, an extractor folder or a
// plain image folder; camera poses from a trajectory; crack maps from a mask folder.
#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/progress.h"
#include "fusion/fusion.h"
#include "fusion/poses.h"
#include "io/recording.h"

namespace crackscan::fusion {

/// A folder of images named by their stamp in seconds (`1700000000.100000.jpg`), in time order;
/// other names are skipped with a warning.
std::vector<std::pair<TimeNs, std::string>> listImageFolder(const std::string& dir, std::vector<std::string>* warnings);

/// The calibration's camera, or a uniformly scaled copy for resized images (`scaled` tells which).
/// Throws std::invalid_argument naming `name` when the image is not a uniform scale of the camera.
CameraModel cameraForImage(const cv::Mat& img, const CameraModel& cam, const std::string& name,
                           bool* scaled = nullptr);

struct DriverOptions {
  /// A .bag, an extractor folder (images/ lidar/ imu.csv), or a folder of images named
  /// <stamp s>.<ext> (jpg, png, tif, bmp).
  std::string images;
  /// Optional folder of crack maps, looked up per image as <stamp s, 6 decimals>.png (the
  /// extractor's and the simulator's naming, stamp in the camera clock), else <index %06d>.png
  /// (0-based order of the images in the recording). Missing maps: the view carries no labels.
  std::string masks_dir;
  TrajectoryFrame trajectory_frame = TrajectoryFrame::kImu;
  FusionOptions fusion;
  KeyframeOptions keyframes;
  io::ReadOptions read;
  ProgressCallback progress;  ///< (images seen, total or 0 when unknown)
};

/// What happened to one image.
struct ImageRecord {
  std::size_t index = 0;
  TimeNs stamp = 0;         ///< camera clock
  TimeNs t_trajectory = 0;  ///< where the trajectory was sampled
  /// "fused", "out-of-range", "not-keyframe", "no-points"
  std::string status;
  std::string keyframe_reason;
  bool has_pose = false;
  Pose T_world_camera = Pose::Identity();
  std::size_t frustum_points = 0, visible_points = 0;
  std::string mask;         ///< crack map file used ("" = none)
  double seconds = 0;
};

struct FusionRun {
  FusionResult result;
  std::vector<ImageRecord> images;
  std::size_t fused = 0, out_of_range = 0, not_keyframe = 0, no_points = 0, without_mask = 0;
  /// Normals turned towards the LiDAR origin at the point's `time` (a dense-map cloud with nx ny nz
  /// and time); points whose time is outside the trajectory keep theirs (and are not culled).
  std::size_t normals_towards_sensor = 0, normals_without_origin = 0;
  std::vector<std::string> warnings;  ///< also names every skipped out-of-range image
  io::ReadReport read_report;
};

/// Throws std::runtime_error for unreadable inputs and std::invalid_argument (naming the file)
/// for an image or mask of the wrong size. With back-face culling on and a cloud that has nx ny nz
/// and a per-point `time` [s], its normals are first oriented towards the LiDAR at that time.
FusionRun fuseRecording(const io::PointCloud& cloud, const Trajectory& trajectory, const Calibration& calib,
                        const DriverOptions& options);

/// Crack-map file for an image, or "" (see DriverOptions::masks_dir).
std::string findMask(const std::string& masks_dir, TimeNs stamp, std::size_t index);
/// Reads a crack map (8/16-bit, first channel of colour images); throws naming the file.
cv::Mat readCrackMap(const std::string& path);

/// images.json: per image stamp, status, pose (t, q xyzw), frustum and visible point counts.
void writeImagesJson(const FusionRun& run, const std::string& path);

}  // namespace crackscan::fusion
