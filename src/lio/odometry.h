#pragma once
// LiDAR-inertial odometry: FAST-LIO2's method (Xu et al. 2022), implemented from the papers.
// Per scan: forward IMU propagation, backward propagation (per-point motion compensation to the
// scan end), iterated error-state Kalman update with point-to-plane residuals against an
// incremental voxel map, map insertion. World frame = the first IMU frame.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/pose.h"
#include "core/progress.h"
#include "core/sensor_data.h"
#include "lio/options.h"
#include "lio/plane.h"
#include "lio/smoother.h"
#include "lio/state.h"
#include "lio/visual_aid.h"
#include "lio/voxel_map.h"

namespace crackscan::lio {

enum class ScanStatus {
  kUpdated,        ///< iterated update applied
  kMapInit,        ///< first scan: inserted into the empty map with the propagated pose
  kNoUpdate,       ///< too few valid residuals: IMU-only pose (flagged)
  kSkippedBeforeImu,  ///< scan starts before the first IMU sample
  kSkippedAfterImu,   ///< scan ends after the last IMU sample
  kSkippedOutOfOrder, ///< scan end not after the previous scan end
  kSkippedEmpty,      ///< no point left after the range filter
  kFromTrajectory,    ///< pose from a handed-in trajectory (no filter; lio/trajectory_map.h)
  kSkippedOutsideTrajectory,  ///< the scan ends outside the handed-in trajectory
};
const char* toString(ScanStatus s);

/// How far a scan's pose can be trusted (written per scan into scans.csv/json and summarised in
/// RunReport). Thresholds: LioOptions quality_* (docs/odometry.md, "Quality flags").
enum class ScanQuality {
  kGood,        ///< well-conditioned update, residuals and correction as expected
  kDegenerate,  ///< some directions were not observed by the LiDAR: the IMU carried them
  kSuspect,     ///< high residual, few matches or a correction far outside the IMU prediction
  kLost,        ///< no LiDAR constraint (IMU only) or a correction that contradicts the IMU grossly
};
const char* toString(ScanQuality q);

/// Why a scan is not kGood (bit mask in ScanStats::quality_reasons).
enum QualityReason : unsigned {
  kReasonDegenerate = 1u << 0,        ///< weak direction(s) in the LiDAR information (projected out)
  kReasonFewMatches = 1u << 1,        ///< matched fraction < quality_min_matched_fraction
  kReasonHighResidual = 1u << 2,      ///< residual RMS > quality_max_residual_rms_m
  kReasonLargeCorrection = 1u << 3,   ///< Mahalanobis correction > quality_max_correction_mahal
  kReasonNoUpdate = 1u << 4,          ///< too few residuals: IMU only
  kReasonNotConverged = 1u << 5,      ///< iterations exhausted (only counts together with another reason)
  kReasonImuGap = 1u << 6,            ///< an IMU gap was bridged in this scan
  kReasonMapInit = 1u << 7,           ///< first scan: the map was started from it (informational)
  kReasonUncertain = 1u << 8,         ///< posterior position sigma > quality_max_position_sigma_m
};
/// "degenerate|few_matches|..." (empty for 0).
std::string qualityReasonsString(unsigned mask);

/// Per-scan statistics (written as CSV/JSON by writeScanStats).
struct ScanStats {
  std::size_t index = 0;       ///< scan index in the input
  TimeNs stamp = 0;            ///< header stamp
  TimeNs end_time = 0;         ///< time of the estimated pose (last point)
  ScanStatus status = ScanStatus::kUpdated;
  std::size_t raw_points = 0;
  std::size_t range_points = 0;   ///< after blind / max range / stride
  std::size_t update_points = 0;  ///< after downsampling
  std::size_t matched_points = 0; ///< valid plane and within the residual gate (last iteration)
  int iterations = 0;
  bool converged = false;
  double residual_rms_m = 0;      ///< [m] of the matched residuals after the update
  double time_ms = 0;             ///< [ms] processing wall time
  double cpu_ms = 0;              ///< [ms] process CPU time (all threads) while processing
  /// [ms] wall time per step: range filter + propagation + deskew, downsampling, update (kNN, plane
  /// fits, iterations), map insertion, dense output.
  double prep_ms = 0, downsample_ms = 0, update_ms = 0, insert_ms = 0, dense_ms = 0;
  std::array<double, 6> info_eigenvalues{};  ///< of the normalised J^T J (rot/mean range, trans), ascending
  std::array<double, 3> normal_eigenvalues{};///< of mean(n n^T): translation observability, ascending
  bool degenerate = false;        ///< smallest normalised eigenvalue < degeneracy_min_eig
  std::size_t imu_samples = 0;    ///< IMU samples propagated through for this scan
  bool imu_gap = false;           ///< an IMU step > imu_gap_s was bridged
  double max_imu_step_s = 0;      ///< [s]
  bool has_point_times = true;    ///< false: no per-point time, no motion compensation
  std::size_t map_points = 0;     ///< map size after insertion
  // --- quality (LioOptions quality_*, degeneracy_*)
  ScanQuality quality = ScanQuality::kGood;
  unsigned quality_reasons = 0;        ///< QualityReason bits
  int degenerate_dims = 0;             ///< pose directions projected out of the LiDAR update (0-6)
  double matched_fraction = 0;         ///< matched / update points
  double position_sigma_m = 0;         ///< [m] sqrt of the largest eigenvalue of the posterior position covariance
  double correction_mahalanobis = 0;   ///< sqrt(d^T P_prior^-1 d), d = posterior [-] prior (pose block)
  bool stationary = false;             ///< IMU still over the scan: zero-velocity update applied
  bool map_inserted = false;           ///< the scan's points went into the map
  int visual_inliers = 0;              ///< camera matches of an image in this scan (0: none)
  bool visual_used = false;            ///< they constrained the update's degenerate directions
};

/// Undistorted points of one scan in the world frame (for the dense map).
struct DensePoints {
  std::vector<Eigen::Vector3f> p_world;
  std::vector<float> intensity;
  std::vector<double> time_s;  ///< absolute point time [s]
  std::size_t size() const { return p_world.size(); }
  void append(const DensePoints& other) {
    p_world.insert(p_world.end(), other.p_world.begin(), other.p_world.end());
    intensity.insert(intensity.end(), other.intensity.begin(), other.intensity.end());
    time_s.insert(time_s.end(), other.time_s.begin(), other.time_s.end());
  }
};

struct ScanOutput {
  ScanStats stats;
  bool has_pose = false;                ///< false for skipped scans
  StampedPose T_world_imu;              ///< at stats.end_time (posterior)
  std::vector<StampedPose> imu_poses;   ///< IMU-rate poses in (previous end, end], corrected
  /// Where the scan's dense points are placed (LioOptions::smooth only): the propagated poses with
  /// the update's whole correction, i.e. deskewed by the IMU and placed rigidly with the posterior
  /// at the scan end, from 1 ns after the previous end.
  std::vector<StampedPose> placement_poses;
  DensePoints dense;
};

/// A scan's output before processing: stats.index, stamp, raw_points and has_point_times taken
/// from the scan; everything else at its default.
ScanOutput startScanOutput(const LidarScan& scan, std::size_t index);

/// A stretch of consecutive scans that were not kGood (RunReport::bad_intervals).
struct QualityInterval {
  double t_begin_s = 0, t_end_s = 0;  ///< [s] scan end times of the first and last scan (recording clock)
  double rel_begin_s = 0, rel_end_s = 0;  ///< [s] the same, since the first IMU sample
  std::size_t first_scan = 0, last_scan = 0;  ///< scan indices
  std::size_t scans = 0;              ///< scans in the stretch
  ScanQuality worst = ScanQuality::kDegenerate;
  unsigned reasons = 0;               ///< union of the scans' QualityReason bits
};

/// Counts and warnings over a whole run.
struct RunReport {
  ImuInitResult init;
  std::size_t scans_in = 0, scans_updated = 0, scans_degenerate = 0, scans_no_update = 0;
  std::size_t skipped_before_imu = 0, skipped_after_imu = 0, skipped_out_of_order = 0, skipped_empty = 0;
  std::size_t imu_gaps = 0;
  double max_imu_gap_s = 0;
  std::size_t imu_out_of_order = 0;
  std::size_t scans_without_point_times = 0;
  std::size_t skipped_outside_trajectory = 0;  ///< handed-in trajectory: scans ending outside it
  std::size_t points_outside_trajectory = 0;   ///< handed-in trajectory: points dropped
  std::size_t local_map_evictions = 0;         ///< map points dropped by the local-map window
  std::size_t scans_good = 0, scans_quality_degenerate = 0, scans_suspect = 0, scans_lost = 0;  ///< by ScanQuality
  std::size_t scans_not_inserted = 0;   ///< scans kept out of the map (quality, map hygiene)
  std::vector<QualityInterval> bad_intervals;  ///< stretches of non-kGood scans, in time order
  std::vector<std::string> warnings;
  double total_time_s = 0;       ///< [s] processing wall time
  double total_cpu_s = 0;        ///< [s] process CPU time (all threads)
  double data_duration_s = 0;    ///< [s] covered by the processed scans
  bool camera_given = false;     ///< images were given to the odometry (the camera aid)
  VisualAidStats visual;         ///< what the camera aid did
  bool smoothed = false;           ///< the outputs carry the smoothed trajectory (LioOptions::smooth)
  double max_smoothing_correction_m = 0;  ///< [m] largest move of a scan-end position by the smoothing
  double max_smoothing_correction_rel_s = 0;  ///< [s] its time, since the first IMU sample
};

class LidarInertialOdometry {
 public:
  /// Throws std::invalid_argument for bad options (names the field).
  LidarInertialOdometry(const LioOptions& options, const Pose& T_imu_lidar);

  /// IMU samples must arrive in time order; older or duplicate ones are dropped and counted.
  void addImu(const ImuSample& sample);
  /// Turns on the camera aid (LioOptions::visual_*; lio/visual_aid.h); without LioOptions::
  /// visual_aid the images are ignored. T_imu_camera: p_imu = T p_camera; t_imu = t_camera + offset.
  void setCamera(const CameraModel& camera, const Pose& T_imu_camera, double camera_time_offset_s);
  /// An image for the camera aid; it must arrive before the scan whose interval holds its time.
  void addImage(const ImageFrame& frame);
  bool usesCamera() const { return visual_ != nullptr; }
  /// Processes a scan. The IMU samples up to the scan's last point time must have been added
  /// (otherwise kSkippedAfterImu). Scans must come in time order.
  ScanOutput processScan(const LidarScan& scan, std::size_t index = 0);

  bool initialized() const { return initialized_; }
  const NavState& state() const { return x_; }
  const Eigen::MatrixXd& covariance() const { return P_; }
  const VoxelMap& map() const { return map_; }
  const RunReport& report() const { return report_; }
  const LioOptions& options() const { return o_; }
  /// Every scan with a pose, as the backward pass needs it (only with LioOptions::smooth).
  const std::vector<FilterStep>& steps() const { return steps_; }
  TimeNs timeOrigin() const { return t_origin_; }  ///< the first IMU sample's time

 private:
  struct Segment {  // constant-input piece of the forward propagation (for undistortion)
    double t0;      // [s] relative to t_origin_
    Mat3 R;
    Vec3 p, v, a_world, w;
  };
  bool initialize();
  bool stillBetween(double t0, double t1) const;  // IMU at rest over [t0, t1] [s, relative]
  void assessQuality(ScanStats& st) const;
  void recordQuality(const ScanStats& st);
  void propagateTo(double t, ScanStats& stats, std::vector<Segment>* segs,
                   std::vector<std::pair<double, Pose>>* poses);
  /// Camera residuals of one image in the update: matches, and the camera in the IMU frame at
  /// the scan end (T_imu_end_camera = the IMU motion from the scan end to the image time, then
  /// T_imu_camera).
  struct VisualTerm {
    std::vector<VisualObservation> obs;
    Pose T_imu_end_camera = Pose::Identity();
  };
  void update(const std::vector<Vec3>& pts_lidar, ScanStats& stats, bool zupt, const VisualTerm* visual = nullptr);
  /// Normal equations (H^T W H, H^T W r) of the camera residuals over the pose error (rot, pos).
  void visualNormalEquations(const VisualTerm& v, const NavState& x, Eigen::Matrix<double, 6, 6>& HtH,
                             Eigen::Matrix<double, 6, 1>& Htz) const;
  double rel(TimeNs t) const { return toSeconds(t - t_origin_); }

  LioOptions o_;
  Pose T_imu_lidar_init_;
  std::vector<ImuSample> imu_;
  std::size_t imu_cursor_ = 0;  // last sample with t <= t_state_
  std::size_t last_gap_counted_ = static_cast<std::size_t>(-1);
  bool initialized_ = false;
  bool init_failed_ = false;
  TimeNs t_origin_ = 0;
  double t_state_ = 0;    // [s] time of x_
  double acc_scale_ = 1.0;
  int dim_ = kBaseDim;
  NavState x_;
  Eigen::MatrixXd P_;
  VoxelMap map_;
  RunReport report_;
  bool have_prev_scan_ = false;
  double prev_end_ = 0;
  int skipped_inserts_ = 0;    // consecutive scans kept out of the map
  bool onset_gate_ = false;     // after a still spell, until the LiDAR moved map_onset_motion_m
  Vec3 still_t_wl_ = Vec3::Zero();  // LiDAR pose of the last still scan
  Mat3 still_R_wl_ = Mat3::Identity();
  bool last_quality_bad_ = false;  // the previous scan with a pose was not kGood
  bool have_window_ = false;
  Vec3 window_center_ = Vec3::Zero();  // LiDAR position at the last local-map eviction
  // Scratch reused across scans (capacity kept): range-filtered points, their times and
  // intensities, the update's planes, the world-frame update points.
  std::vector<Vec3> buf_pts_, buf_upd_world_;
  std::vector<double> buf_times_;
  std::vector<float> buf_intens_;
  std::vector<Plane> buf_planes_;
  std::vector<char> buf_has_plane_;
  std::unique_ptr<VisualTracker> visual_;
  std::vector<FilterStep> steps_;  // LioOptions::smooth
  std::deque<std::pair<double, std::vector<Vec3>>> unmapped_;  // [s] end, world points of recent scans kept out of the map
  Eigen::Matrix<double, kBaseDim, kBaseDim> phi_;  // transition since the last posterior
};

/// Appends the run-level warnings (skipped scans, IMU gaps, ill-conditioned updates) to r.warnings.
void addRunWarnings(RunReport& r);

/// Everything a run produces (the CLI writes it through lio/outputs.h).
struct OdometryResult {
  std::vector<ScanStats> scans;
  Trajectory imu_trajectory;    ///< T_world_imu at IMU rate
  Trajectory lidar_trajectory;  ///< T_world_imu at every scan end
  /// With LioOptions::smooth: the dense points' placement (ScanOutput::placement_poses, each
  /// scan moved with its smoothing correction). Mapping the scans with it (TrajectoryMapRun)
  /// gives the filter's own points moved scan by scan with the smoothing.
  Trajectory map_trajectory;
  DensePoints dense;            ///< every undistorted point (options.keep_dense_points)
  std::vector<std::uint32_t> dense_scan;  ///< scan index of each dense point
  RunReport report;
};

/// Receives each scan's undistorted world points with the scan's index, as the filter produces
/// them, instead of OdometryResult::dense (a long recording's map need not be held).
using DenseSink = std::function<void(const DensePoints& points, std::uint32_t scan)>;

/// runOdometry fed one item at a time, for recordings streamed from disk: every IMU sample
/// first, then the scans in order; finish() returns what runOdometry returns. With a sink the
/// dense points go to it and OdometryResult::dense stays empty.
class OdometryRun {
 public:
  OdometryRun(const LioOptions& options, const Pose& T_imu_lidar, DenseSink sink = {});
  void addImu(const ImuSample& sample) { lio_.addImu(sample); }
  /// The camera aid (LidarInertialOdometry::setCamera). Then a scan is processed once an image
  /// later than its end has come (or 5 s of later scans, or at finish), so that the image of its
  /// interval is there.
  void setCamera(const CameraModel& camera, const Pose& T_imu_camera, double camera_time_offset_s);
  void addImage(const ImageFrame& frame);
  void addScan(const LidarScan& scan);
  std::size_t scans() const { return index_; }
  /// The filter's T_imu_lidar at the end (the given one unless LioOptions::estimate_extrinsic).
  Pose T_imu_lidar() const { return lio_.state().T_imu_lidar(); }
  /// With LioOptions::smooth, trajectories and held dense points are the smoothed ones (the
  /// constructor refuses a dense sink then: its points would be the filter's).
  OdometryResult finish();

 private:
  void process(const LidarScan& scan);
  LidarInertialOdometry lio_;
  bool defer_ = false;
  double camera_time_offset_s_ = 0;
  std::deque<std::pair<LidarScan, TimeNs>> pending_;  ///< scans waiting for their image, with their end [ns, IMU clock]
  DenseSink sink_;
  OdometryResult res_;
  std::vector<StampedPose> imu_poses_, lidar_poses_;
  std::vector<std::pair<std::uint32_t, StampedPose>> placement_;  // scan index, pose
  std::size_t index_ = 0;
};

/// The backward pass (lio/smoother.h) over a run's steps (LidarInertialOdometry::steps()): the
/// lidar-rate trajectory becomes the smoothed scan-end poses, the IMU-rate one and the held dense
/// points (by OdometryResult::dense_scan) are moved with the corrections; the report says so.
/// `placement` (scan index, ScanOutput::placement_poses), each moved with its scan's
/// correction, becomes OdometryResult::map_trajectory.
void applySmoothing(const std::vector<FilterStep>& steps, TimeNs t_origin, OdometryResult& res,
                    const std::vector<std::pair<std::uint32_t, StampedPose>>& placement = {});

/// Offline run over a whole recording (IMU first, then the scans in order).
OdometryResult runOdometry(const std::vector<LidarScan>& scans, const std::vector<ImuSample>& imu,
                           const Pose& T_imu_lidar, const LioOptions& options,
                           const ProgressCallback& progress = {});

}  // namespace crackscan::lio
