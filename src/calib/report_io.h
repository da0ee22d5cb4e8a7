#pragma once
// Inputs and report folders of the calibration commands (`crackscan calib lidar-camera`,
// `crackscan calib intrinsics`): frames from files, image scaling, overlays, landscape, board images.
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "calib/intrinsics.h"
#include "calib/lidar_camera.h"
#include "calib/lidar_map.h"
#include "core/calibration.h"

namespace crackscan::calib {

/// One LiDAR scan (.pcd with an intensity field; non-finite points dropped), the image of the same
/// moment and an optional mask (white = usable, thresholded at 127). Throws naming the file.
CalibFrame loadSingleFrame(const std::string& scan, const std::string& image, const std::string& mask = "");

/// Where `calib lidar-camera` takes its frames and first guess from.
struct LidarCameraInputs {
  std::string calib;      ///< calibration YAML (camera and T_lidar_camera); with pjlab_dir: T_lidar_camera only
  std::string pjlab_dir;  ///< PJLab SensorsCalibration sample (calibration, scan and image unless given)
  std::string scan, image, mask;          ///< single-scan mode
  std::string recording, trajectory;      ///< map mode (both given)
  bool tum_wxyz = false;                  ///< quaternion order of the trajectory file
};
struct LidarCameraFrames {
  Calibration calib;  ///< camera and the guess T_lidar_camera
  std::vector<CalibFrame> frames;
  bool map_mode = false;
  std::string scan, image;            ///< single-scan mode: the files used
  std::vector<std::string> warnings;  ///< of the PJLab reader
  MapFramesReport map_report;
};
/// Reads the calibration (PJLab sample and/or YAML) and builds the frames: buildMapFrames in map
/// mode, else loadSingleFrame. Throws as the readers do.
LidarCameraFrames loadLidarCameraFrames(const LidarCameraInputs& in, const MapFrameOptions& map = {});

/// Resizes every frame's image (area) and mask (nearest) by `scale` and returns the scaled camera;
/// scale 1 leaves everything as it is. Throws naming the frame whose image is not the camera's size.
CameraModel scaleFrames(std::vector<CalibFrame>& frames, const CameraModel& camera, double scale);

/// Writes a PNG, shrunk to `max_width` px when wider (0 = as it is). Throws naming the file.
void writePng(const std::string& path, const cv::Mat& image, int max_width = 0);

/// `report` when given, else <out without extension>_report.
std::string reportDir(const std::string& out, const std::string& report);

/// Into `dir`: overlay_before_K.png / overlay_after_K.png for the first `overlay_frames` frames and,
/// with `landscape`, the cost landscape around T_result (landscape.png, landscape.csv: 6 x 21 NIDs).
/// Returns the landscape as JSON per axis {offsets, nid, argmin} (null without `landscape`).
nlohmann::json writeLidarCameraReportFiles(const NidCalibrator& calibrator, const Pose& T_guess, const Pose& T_result,
                                           const std::string& dir, int overlay_frames, int overlay_width,
                                           bool landscape);

/// Board images in `dir` (png, jpg, jpeg, bmp, tif, tiff; sorted). Throws when there is none.
std::vector<std::string> listBoardImages(const std::string& dir);

struct BoardDetections {
  std::vector<BoardView> views;     ///< images with the board found
  std::vector<std::string> missed;  ///< file names without it
  cv::Size size;                    ///< [px] of every image
};
/// Detects the board in each image (grey). Throws naming an unreadable image or one whose size
/// differs from the first's.
BoardDetections detectBoards(const std::vector<std::string>& files, const BoardSpec& board);

/// report.json of `calib intrinsics`: camera, RMS, views used / rejected, coverage, per view.
nlohmann::json intrinsicsReportJson(const IntrinsicsResult& r, const std::vector<std::string>& missed);

}  // namespace crackscan::calib
