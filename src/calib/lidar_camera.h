#pragma once
// Targetless camera-LiDAR extrinsic refinement: LiDAR intensity projected into camera images is
// compared with the image grey values by the normalised information distance (nid.h), which is
// minimised over the 6 pose parameters of T_lidar_camera with Nelder-Mead (nelder_mead.h),
// coarse-to-fine over image blur levels, from several perturbed starts (method.md section 2).
#include <opencv2/core.hpp>

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "calib/nelder_mead.h"
#include "calib/nid.h"
#include "calib/observability.h"
#include "core/camera.h"
#include "core/pose.h"

namespace crackscan::calib {

/// One image with the LiDAR points seen around its time, expressed in the LiDAR frame at the
/// image time (a single scan, or a map aggregated with a trajectory: lidar_map.h).
struct CalibFrame {
  std::string name;                            ///< file or stamp, used in messages
  cv::Mat image;                               ///< 8U/16U, 1 or 3 channels; size == camera size
  cv::Mat mask;                                ///< optional 8UC1, 0 = pixel not usable
  std::vector<Eigen::Vector3f> points_lidar;   ///< [m]
  std::vector<float> intensity;                ///< sensor units, one per point
};

struct LidarCameraOptions {
  NidOptions nid;                                   ///< 32 soft bins
  /// On levels blurred by at least this [px], the LiDAR intensity is smoothed alike: averaged
  /// over cubes of 3 sigma * depth / fx (the median depth of the frame at the guess), so both
  /// signals compared are equally smooth (a heavily blurred image against sharp intensities made
  /// new minima). 0: never.
  double smooth_intensity_from_px = 2.0;
  /// [px] coarse-to-fine Gaussian blur of the grey image (px of the image as given: the CLI
  /// first scales images to about 820 px wide). 0.5 px last: 1 px left the minimum 6 mm off
  /// along the optical axis on the simulated walkway (docs/results/calibration.md).
  /// The coarsest level must reach across the start error: 5 cm at 0.6 m is about 50 px.
  std::vector<double> blur_sigmas_px{16.0, 6.0, 2.0, 0.5};
  int min_points = 300;            ///< frames with fewer projected, unoccluded points are skipped
  double min_depth_m = 0.3;        ///< [m] points nearer than this (camera z) are ignored
  double max_depth_m = 200.0;      ///< [m]
  double border_px = 2.0;          ///< [px] points this close to the image edge are ignored
  /// z-buffer: only the nearest surface per image cell is sampled.
  /// - kEveryPose: at every evaluated pose, among the frame's kept points.
  /// - kReferenceAndEveryPose: also once at the reference pose (the guess) with all points, before
  ///   the random subset is drawn (occlusion depends only on the camera centre, so a guess a few
  ///   cm off is enough): the sparse subset alone lets background points show through a surface.
  /// A test at the reference alone was tried: its visible set stays tied to the guess,
  /// and 3 of 8 simulated walkway trials stopped 0.5-7 deg away.
  enum class Occlusion { kNone, kEveryPose, kReferenceAndEveryPose };
  Occlusion occlusion = Occlusion::kReferenceAndEveryPose;
  int zbuffer_cell_px = 4;         ///< [px] z-buffer cell size
  int zbuffer_splat_cells = 1;     ///< a point occludes this many cells around its own (point size)
  double occlusion_margin = 0.05;  ///< relative depth margin behind the nearest point still accepted
  double intensity_percentiles[2] = {1.0, 99.0};  ///< [%] LiDAR intensity mapped to [0, 1] between these
  double fov_margin = 0.3;         ///< points outside the image enlarged by this fraction (at the reference pose) are dropped
  std::size_t max_points_per_frame = 15000;  ///< random subset kept after the field-of-view cut (cost per evaluation)
  int starts = 4;                  ///< multi-start: the initial guess plus starts-1 perturbed copies (coarsest level)
  /// The best `carry` coarse results are each refined through the finer levels; the lowest final
  /// NID wins (1 = only the best coarse result, as before: a coarse minimum can sit in the wrong
  /// fine-level basin; on the simulated demo 3 trials went from 0.96 / 4.6 / 0.09 deg to 0.54 /
  /// 0.40 / 0.09 deg with 4 carried, docs/calibration-lidar-camera.md). Every carried start
  /// ends at the finest level, so their agreement is also the observability test.
  int carry = 4;
  double start_rotation_deg = 1.0;     ///< [deg] perturbation of the extra starts
  double start_translation_m = 0.03;   ///< [m]
  /// Trust region around the guess: poses further than this from T_initial cost 1 + the excess
  /// (NID is at most 1), so the search cannot wander off to a pose that sees a small, easy part of
  /// the scene (a simulated trial reached NID 0.847 at 67 deg with 46 k of 110 k points).
  double max_rotation_deg = 10.0;      ///< [deg]
  double max_translation_m = 0.25;     ///< [m]
  double simplex_rotation_deg = 1.0;   ///< [deg] initial simplex step (halved per finer level)
  double simplex_translation_m = 0.03; ///< [m]
  NelderMeadOptions nelder_mead{1500, 2e-3, 1e-7, 1};  ///< x in [deg] and [cm]
  /// Overlap guard: a pose that sees fewer than this fraction of the points the guess sees costs
  /// the shortfall on top of its NID. Histogram entropies of few samples are biased low, so
  /// without it the search drifts to poses that see a small, easy part of the map (a simulated
  /// tunnel lining went from 6 000 points at the truth to 600, 5 deg away, at a lower NID).
  double min_overlap = 0.6;
  /// After the search, how well each axis is constrained (observability.h); axes not observed are
  /// put back to the guess rather than moved along a flat or biased valley.
  ObservabilityOptions observability;
  bool assess_observability = true;
  bool hold_unobserved = true;
  std::uint64_t seed = 1;          ///< for the perturbed starts
  /// Throws std::invalid_argument naming the bad field.
  void check() const;
};

/// NID at one pose with the bookkeeping that explains it.
struct NidEvaluation {
  double nid = 1.0;
  std::size_t points = 0;   ///< samples in the histogram
  int frames_used = 0;      ///< frames with >= min_points samples
  std::vector<std::size_t> points_per_frame;
};

struct StartResult {
  Pose T_start = Pose::Identity();
  Pose T_final = Pose::Identity();
  double nid = 1.0;  ///< at the coarsest level
  int evaluations = 0;
};

struct LidarCameraResult {
  Pose T_initial = Pose::Identity();
  Pose T_lidar_camera = Pose::Identity();  ///< refined; axes not observed are the guess's
  Pose T_optimum = Pose::Identity();       ///< the cost's minimum found, before axes were held
  double nid_initial = 1.0;   ///< finest level, at T_initial
  double nid_final = 1.0;     ///< finest level, at the result
  NidEvaluation final_evaluation;
  std::vector<StartResult> starts;
  int evaluations = 0;
  bool converged = false;     ///< the last Nelder-Mead run met its tolerances
  double rotation_change_deg = 0;     ///< between T_initial and the result
  double translation_change_m = 0;
  /// Every carried start refined to the finest level, with its finest-level cost.
  std::vector<std::pair<Pose, double>> finals;
  /// Split-half check: the finest level refined from T_optimum on each half of the data alone.
  std::vector<Pose> halves;
  double starts_max_rotation_deg = 0;    ///< worst pairwise disagreement of `finals`
  double starts_max_translation_m = 0;
  bool observability_assessed = false;
  Observability observability;           ///< at T_optimum (when assessed)
  std::vector<std::string> warnings;     ///< disagreement of the starts, axes held at the guess
};

/// Where refine() is: `done` of `total` Nelder-Mead runs (coarse starts, then each carried start
/// through the finer levels, then the observability samples), with an estimate of the time left.
struct RefineProgress {
  std::string step;        ///< e.g. "level 1/3, start 2/4"
  int done = 0, total = 0;
  int evaluations = 0;     ///< cost evaluations so far
  double elapsed_s = 0, remaining_s = 0;
};
using RefineProgressCallback = std::function<void(const RefineProgress&)>;

/// Cost landscape along one axis of the pose, around a centre pose.
struct LandscapeAxis {
  std::string name;             ///< "rx" "ry" "rz" [deg], "tx" "ty" "tz" [m] (camera frame)
  std::vector<double> offsets;  ///< [deg] or [m]
  std::vector<double> nid;
};

/// Holds the frames prepared for fast cost evaluation (grey pyramids, normalised intensity).
class NidCalibrator {
 public:
  /// Throws std::invalid_argument when there are no frames, a frame has no points, the point and
  /// intensity counts differ, or an image/mask size differs from the camera's (naming the frame).
  /// `T_reference` only selects the points near the camera's field of view.
  NidCalibrator(std::vector<CalibFrame> frames, CameraModel camera, const Pose& T_reference,
                LidarCameraOptions options = {});

  int levels() const { return static_cast<int>(options_.blur_sigmas_px.size()); }
  /// NID at T_lidar_camera on blur level `level` (-1: finest).
  /// `half` 0 or 1: only half of the data (every other frame; with one frame, every other
  /// point), for the split-half check of the observability.
  NidEvaluation evaluate(const Pose& T_lidar_camera, int level = -1, int half = -1) const;
  /// Full refinement from T_initial. Throws std::runtime_error when no frame has min_points
  /// points in the image at T_initial (names the best frame and its count). Axes not observed
  /// take their value from T_hold (default: T_initial; the trials pass the user's guess).
  LidarCameraResult refine(const Pose& T_initial, const RefineProgressCallback& progress = {},
                           const std::optional<Pose>& T_hold = std::nullopt) const;
  /// Samples the finest-level NID along each axis: rotations +-rot_deg, translations +-trans_m.
  std::vector<LandscapeAxis> landscape(const Pose& T_centre, double rot_deg = 2.0, double trans_m = 0.05,
                                       int samples = 21) const;
  /// Grey image with the LiDAR points drawn coloured by depth (near red, far blue), z-buffered.
  cv::Mat overlay(int frame, const Pose& T_lidar_camera, int point_radius_px = 1) const;
  const std::vector<CalibFrame>& frames() const { return frames_; }
  const CameraModel& camera() const { return camera_; }
  const LidarCameraOptions& options() const { return options_; }

 private:
  struct Prepared {
    std::vector<cv::Mat> grey;                 // CV_32F in [0, 1], one per level
    std::vector<Eigen::Vector3f> points;       // pre-filtered
    std::vector<std::vector<float>> value;     // normalised intensity [0, 1], one per level
    cv::Mat mask;
  };
  /// Projects frame f's points; returns (pixel, depth, point index) of those in the image (and,
  /// with `occlusion`, not behind a nearer point).
  void visible(const Prepared& p, const Pose& T_camera_lidar, bool occlusion, std::vector<Eigen::Vector3f>& uvz,
               std::vector<int>& index) const;
  std::vector<CalibFrame> frames_;
  CameraModel camera_;
  LidarCameraOptions options_;
  std::vector<Prepared> prepared_;
};

/// T * [expSO3(rotation), translation]: a perturbation in the camera frame.
Pose perturbPose(const Pose& T, const Vec3& rotation_rad, const Vec3& translation_m);
/// Random perturbation of exactly `rot_deg` about a random axis and `trans_m` in a random direction.
Pose randomPerturbation(const Pose& T, double rot_deg, double trans_m, std::uint64_t seed);
/// Rotation angle [deg] and translation distance [m] between two poses.
double rotationDifferenceDeg(const Pose& a, const Pose& b);
double translationDifferenceM(const Pose& a, const Pose& b);

/// Self-consistency check: refine from `trials` random perturbations of T_centre.
struct TrialsResult {
  std::vector<LidarCameraResult> trials;
  Pose T_median = Pose::Identity();       ///< trial result closest to all others (medoid)
  double max_pairwise_rotation_deg = 0;   ///< worst disagreement between two trials
  double max_pairwise_translation_m = 0;
  double median_rotation_to_medoid_deg = 0, median_translation_to_medoid_m = 0;
};
TrialsResult runPerturbationTrials(const NidCalibrator& calibrator, const Pose& T_centre, int trials,
                                   double rot_deg, double trans_m, std::uint64_t seed = 7);

/// Draws the landscape axes as a small plot image (one panel per axis).
cv::Mat drawLandscape(const std::vector<LandscapeAxis>& axes);

}  // namespace crackscan::calib
