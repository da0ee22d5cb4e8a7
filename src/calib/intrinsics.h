#pragma once
// Camera intrinsics from images of a chessboard or ChArUco board (OpenCV): corner detection,
// pinhole + radtan (cv::calibrateCamera) or equidistant fisheye (cv::fisheye::calibrate), with
// rejection of views whose RMS exceeds k x the median, per-view and total reprojection RMS and a
// coverage picture of where the corners fell.
#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "core/camera.h"

namespace crackscan::calib {

struct BoardSpec {
  enum class Type { kChessboard, kCharuco } type = Type::kChessboard;
  /// Chessboard: inner corners per row/column. ChArUco: squares per row/column.
  int rows = 6, cols = 9;
  double square_m = 0.03;     ///< [m] square side
  double marker_m = 0.0;      ///< [m] ChArUco marker side (0: 0.75 x square)
  std::string dictionary = "DICT_5X5_100";  ///< ChArUco dictionary name (cv::aruco predefined)
  void check() const;
  /// Board-frame (z = 0) positions of the detectable corners, row-major.
  std::vector<cv::Point3f> objectPoints() const;
};

/// Detected corners of one view: image points and their board points.
struct BoardView {
  std::string name;
  std::vector<cv::Point2f> image_points;
  std::vector<cv::Point3f> object_points;
};

/// Detects the board in a grey or colour image; false when not found (chessboard: all corners;
/// ChArUco: at least 6 corners).
bool detectBoard(const cv::Mat& image, const BoardSpec& board, BoardView& view);

struct IntrinsicsOptions {
  DistortionModel model = DistortionModel::kRadTan;
  double reject_factor = 3.0;     ///< views with RMS > factor x median RMS are dropped and the rest recalibrated
  double reject_min_px = 0.5;     ///< [px] ... but never a view below this RMS
  int min_views = 4;              ///< fewer usable views is an error
  bool fix_k3 = true;             ///< radtan: estimate k1 k2 p1 p2 only (k3 = 0)
  void check() const;
};

struct IntrinsicsResult {
  CameraModel camera;
  double rms_px = 0;                     ///< over all corners of the used views
  std::vector<std::string> view_names;   ///< every view given
  std::vector<double> view_rms_px;       ///< per view (also the rejected ones, at the final model)
  std::vector<bool> view_used;
  int views_used = 0, views_rejected = 0;
  double coverage = 0;                   ///< fraction of a 10 x 10 image grid with a corner in it
};

/// Calibrates from detected views of images of size `image_size`. Throws std::runtime_error
/// when fewer than min_views remain (naming the counts).
IntrinsicsResult calibrateIntrinsics(const std::vector<BoardView>& views, cv::Size image_size,
                                     const BoardSpec& board, const IntrinsicsOptions& options = {});

/// Where the corners fell: used views in colour, rejected views in red, with the 10 x 10 grid.
cv::Mat drawCoverage(const std::vector<BoardView>& views, const IntrinsicsResult& result, cv::Size image_size);

/// Renders a chessboard (rows x cols inner corners, one white square of margin) seen from
/// T_camera_board by ray-casting each pixel through the camera model (with its distortion),
/// supersampling x supersampling rays per pixel. Background mid-grey. 8UC1.
std::vector<cv::Mat> renderChessboardViews(const CameraModel& camera, const std::vector<Pose>& T_camera_board,
                                           int rows, int cols, double square_m, int supersampling = 4);

}  // namespace crackscan::calib
