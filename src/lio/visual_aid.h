#pragma once
// Camera aid of the odometry along the directions the LiDAR does not see: on a wall, a tunnel
// lining or a deck soffit the point-to-plane residuals say nothing about the motion along the
// surface, and the IMU alone drifts there by centimetres within seconds. The camera sees that
// motion in the concrete's texture.
//
// Per image, on a reduced grey image: the corners of the previous anchored image (Shi-Tomasi),
// whose 3D points come from that image's own LiDAR scan (depth by a local plane through the
// LiDAR points projected near the corner), are tracked into the new image by pyramidal
// Lucas-Kanade from where the predicted pose puts them, with a forward-backward check. Each
// track is a 3D-2D reprojection residual of the current camera pose (visual odometry with LiDAR
// depth, one image pair at a time); PnP-RANSAC around the predicted pose removes the outliers.
// Tracking rather than descriptor matching: concrete's texture is faint blotches and pores
// under sensor noise, where corner descriptors did not repeat even between two still images. The
// filter adds these residuals only along the LiDAR update's degenerate directions
// (LidarInertialOdometry::update), so that the LiDAR keeps what it observes.
#include <functional>
#include <limits>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "core/camera.h"
#include "core/pose.h"
#include "core/sensor_data.h"
#include "lio/options.h"

namespace crackscan::lio {

/// A match of the current image with an anchored 3D point.
struct VisualObservation {
  Vec3 p_world;  ///< [m] the anchored point (world frame)
  Vec2 xn;       ///< normalised undistorted coordinates (x/z, y/z) in the current image
};

/// One image of the aid: its reduced grey image and, once anchored, the tracked corners with
/// their 3D points.
struct VisualFrame {
  TimeNs t_imu = 0;              ///< image time in the IMU clock
  cv::Mat grey;                  ///< reduced grey image (LioOptions::visual_image_width_px)
  std::vector<Vec2> px;          ///< [px] anchored corners in the reduced image (distorted)
  std::vector<Vec3> p_world;     ///< [m] their 3D points
};

/// What the aid did over a run (RunReport::visual).
struct VisualAidStats {
  std::size_t images = 0;          ///< images given to the aid
  std::size_t images_no_scan = 0;  ///< no scan contained their time (dropped)
  std::size_t matched_images = 0;  ///< images with >= visual_min_inliers PnP inliers
  std::size_t updates = 0;         ///< updates that used visual residuals (degenerate scans)
  std::size_t anchored_images = 0; ///< images anchored with >= visual_min_inliers 3D points
  std::size_t map_depth_images = 0;///< anchored images whose corners took depth from the map
  std::size_t map_depth_points = 0;///< corners given a depth by the map (over all images)
  std::size_t surface_depth_images = 0;///< anchored images whose corners took depth from a surface fitted around the view
  std::size_t surface_depth_points = 0;///< corners given a depth that way (over all images)
  std::size_t shift_fallbacks = 0; ///< matches retried from the whole image's shift (failed or weak from the prediction)
  double mean_inliers = 0;         ///< over matched images
};

class VisualTracker {
 public:
  /// T_imu_camera: p_imu = T_imu_camera p_camera. camera_time_offset_s: t_imu = t_camera + offset.
  /// Throws std::invalid_argument for a bad camera model or options.
  VisualTracker(const LioOptions& options, const CameraModel& camera, const Pose& T_imu_camera,
                double camera_time_offset_s);

  /// Reduces the image and queues it until the scan that contains its time.
  /// Empty or unreadable images are counted and skipped.
  void addImage(const ImageFrame& frame);
  /// The last queued frame with t_imu in (t0, t1]; earlier frames of the queue are dropped
  /// (counted). nullopt if none.
  std::optional<VisualFrame> takeFrame(TimeNs t0, TimeNs t1);

  /// Tracks the anchored previous frame's corners into `frame` from where T_world_camera (the
  /// predicted pose) puts them, and keeps the PnP-RANSAC inliers. Empty if there is no anchor or
  /// too few inliers.
  std::vector<VisualObservation> match(const VisualFrame& frame, const Pose& T_world_camera);
  /// Picks `frame`'s corners and gives them 3D points from the LiDAR points in the camera frame at
  /// the image time (the scan's deskewed points), placed with T_world_camera; it becomes the
  /// anchor of the next match. Where the scan gives fewer than visual_map_depth_below_points
  /// corners a depth (a surface closer than the LiDAR's minimum range fills the image), the others
  /// get theirs from the points `map_points_camera` returns (the map near the camera, in the
  /// camera frame; called only then): the surface was mapped earlier, from farther away. A frame
  /// with fewer than visual_min_inliers points replaces the anchor only if the anchor is older
  /// than visual_max_anchor_age_s.
  void anchor(VisualFrame frame, const Pose& T_world_camera, const std::vector<Vec3>& points_camera,
              const std::function<std::vector<Vec3>()>& map_points_camera = {});

  const Pose& T_imu_camera() const { return T_imu_camera_; }
  /// [px] focal length of the feature image (the unit of the reprojection residuals).
  double featureFocal() const { return 0.5 * (reduced_.fx + reduced_.fy); }
  const VisualAidStats& stats() const { return stats_; }
  std::size_t dropped() const { return dropped_; }

 private:
  /// Tracks the anchor's corners `idx` from the initial flow p1 (forward-backward checked); the
  /// survivors' 3D points go to X and their normalised coordinates to x.
  void track(const VisualFrame& frame, const std::vector<std::size_t>& idx, std::vector<cv::Point2f> p1,
             std::vector<cv::Point3d>& X, std::vector<cv::Point2d>& x) const;

  /// PnP-RANSAC of the tracks around the predicted T_cw; false for too few inliers or a rotation
  /// farther than visual_max_rotation_deg from the prediction.
  bool solvePose(const std::vector<cv::Point3d>& X, const std::vector<cv::Point2d>& x, const Pose& T_cw,
                 std::vector<int>& inliers) const;

  LioOptions o_;
  CameraModel camera_;   ///< full resolution
  CameraModel reduced_;  ///< the feature image's model
  double scale_ = 1.0;
  Pose T_imu_camera_;
  double time_offset_s_ = 0;
  std::vector<VisualFrame> queue_;
  std::optional<VisualFrame> anchor_;
  VisualAidStats stats_;
  std::size_t dropped_ = 0;
  double inlier_sum_ = 0;
};

/// Depth of pixel rays from LiDAR points in the camera frame: for each ray (normalised
/// undistorted coordinates) a plane through the points projected within radius_px of its pixel
/// (at least min_points, spread in 2D, RMS within max_rms_m), intersected with the ray. NaN where
/// none. front_layer_m: of those points only the ones within this depth [m] of the nearest are
/// kept (points behind the visible surface, which a map holds, project into the image too);
/// infinity keeps all. Free function for the tests.
std::vector<Vec3> depthFromPoints(const std::vector<Vec2>& px, const std::vector<Vec2>& xn,
                                  const CameraModel& reduced, const std::vector<Vec3>& points_camera,
                                  double radius_px, int min_points, double max_rms_m,
                                  double front_layer_m = std::numeric_limits<double>::infinity());

/// Depth of pixel rays (normalised undistorted coordinates) from a smooth surface through points
/// around the view, for a surface closer than the LiDAR's minimum range that fills the image: the
/// LiDAR mapped the ring around its blind spot, and the camera looks into the hole. A quadratic
/// height field z(x, y) in the camera frame is fitted (least squares, outliers beyond 3 RMS
/// dropped) to the nearest layer (front_layer_m) of the points within radius_m of the optical
/// axis. All NaN unless those points lie on opposite sides of the axis (a spinning LiDAR's band
/// maps only the sides of the blind spot) and fit within max_rms_m; NaN for a ray that meets the
/// surface outside the points' extent (no extrapolation) or grazes it.
std::vector<Vec3> depthFromSurface(const std::vector<Vec2>& xn, const std::vector<Vec3>& points_camera,
                                   double radius_m, double front_layer_m, double max_rms_m);

}  // namespace crackscan::lio
