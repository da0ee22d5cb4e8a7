#pragma once
// Per-view crack width measurement (paper section 3.4) and the robust combination over views.
//
// For one keyframe: skeleton of the final crack mask -> samples every sample_step_px along each
// skeleton branch -> per sample: crack direction from the structure tensor of Gaussian-smoothed
// Sobel gradients, left/right edges along the normal (from the mask, and sub-pixel from the
// grey-level profile), local plane fitted to the semantic cloud around the sample, the edge pixels'
// camera rays intersected with that plane -> width = distance of the two 3D edge points.
#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/pose.h"
#include "measure/geometry.h"
#include "measure/width_profile.h"

namespace crackscan::measure {

/// Which edges give the width.
enum class WidthMethod {
  kMask,     ///< first pixel outside the mask on each side (quantised to the pixel grid)
  kProfile,  ///< dip-area estimator on the grey-level profile across the crack (sub-pixel)
};
std::string toString(WidthMethod m);
WidthMethod widthMethodFromString(const std::string& s);  ///< "mask" or "profile"; throws otherwise
inline void parseOption(const std::string& s, WidthMethod& m) { m = widthMethodFromString(s); }

struct StationOptions {
  // Stations and skeleton.
  double spacing_mm = 10.0;         ///< [mm] station spacing along the 3D crack (paper: ~10 mm)
  int sample_step_px = 2;           ///< [px] per-view samples along each skeleton branch
  int min_branch_px = 8;            ///< [px] shorter skeleton branches are ignored
  // Direction (reference code: Gaussian sigma 3, 9 x 9 window).
  double direction_sigma_px = 3.0;  ///< [px] Gaussian smoothing before the Sobel gradients
  int direction_window_px = 9;      ///< [px] structure-tensor window side (odd)
  // Edges.
  double max_half_width_px = 40.0;  ///< [px] edge search limit on each side of the skeleton
  WidthMethod method = WidthMethod::kProfile;
  /// Dip-area estimator. crack_reflectance 0.2: the simulator's crack shading (radiance factor
  /// 0.06 + 0.94 / (1 + 1.5 depth / width) across a V groove) averages 0.18-0.23 over the walkway
  /// cracks; the real gauge profiles (docs/measurement.md) favour 0.1 (--crack-reflectance 0.1).
  WidthProfileOptions profile = [] {
    WidthProfileOptions p;
    p.crack_reflectance = 0.2;
    return p;
  }();
  int profile_lines = 5;            ///< [-] parallel profiles averaged along the crack (odd)
  double profile_margin_px = 6.0;   ///< [px] background samples beyond the mask edge on each side
  bool linearize_srgb = true;       ///< convert 8-bit sRGB grey to linear before the profile
  // Local plane.
  double plane_radius_mm = 25.0;    ///< [mm] cloud points within this radius of the sample (noisy LiDAR clouds need ~25)
  std::size_t min_plane_points = 8; ///< [-] fewer: no plane, the sample is flagged "no-cloud"
  double max_plane_rms_mm = 3.0;    ///< [mm] worse fits are flagged "bad-plane"
  /// [mm] the crack centre on the local plane must lie this close to the depth-buffer point of its
  /// pixel; farther means the plane belongs to another surface (an edge, an occluder): "bad-depth"
  double max_depth_offset_mm = 10.0;
  /// [-] depth buffer for the first depth guess, fraction of the image; 0 = automatic: a cell is two
  /// cloud point spacings at the view's median depth, so the front surface fills every cell (a
  /// finer buffer lets points of a farther face show through the gaps of a sparse nearer one).
  double zbuffer_scale = 0.0;
  /// [cells] every point also fills the cells within this Chebyshev radius, so a sparse nearer
  /// surface (a face seen at a grazing angle) has no holes for a farther one to show through.
  int zbuffer_splat = 1;
  /// The cloud's normals point out of the surface (the fusion stage orients them towards the
  /// LiDAR): points facing away from the camera (cos < -0.1) stay out of the depth buffer, so the
  /// far side of the member never gives the depth of a pixel. False: normals are not used there.
  bool normals_outward = false;
  double visibility_tolerance_mm = 10.0;  ///< [mm] a station is visible when within this of the depth buffer
  // View quality (stations seen only worse than this are flagged, not guessed).
  double max_footprint_mm_per_px = 0.5;   ///< [mm/px] across the crack, on the plane
  double max_view_angle_deg = 75.0;       ///< [deg] between the viewing ray and the plane normal
  double min_footprint_ratio = 0.0;       ///< [-] reserved
  // Combination over views.
  double match_radius_mm = 1.5;     ///< [mm] a view's sample within this of a station measures it
  std::size_t max_views = 20;       ///< [-] best views kept per station

  void check() const;  ///< throws std::invalid_argument naming the field
};

/// The YAML keys of StationOptions (the measurement section; core/field_visitor.h).
template <class V>
void visitFields(StationOptions& o, V& v) {
  v("spacing_mm", o.spacing_mm, "[mm] station spacing along the 3D crack (paper ~10 mm)");
  v("sample_step_px", o.sample_step_px, "[px] per-view samples along each skeleton branch");
  v("min_branch_px", o.min_branch_px, "[px] shorter skeleton branches are ignored");
  v("direction_sigma_px", o.direction_sigma_px, "[px] Gaussian smoothing before the Sobel gradients");
  v("direction_window_px", o.direction_window_px, "[px] structure-tensor window (odd)");
  v("max_half_width_px", o.max_half_width_px, "[px] edge search limit on each side");
  v("method", o.method, "profile (sub-pixel grey-level profile) | mask (mask edges)");
  v("profile_crack_reflectance", o.profile.crack_reflectance, "rho: crack interior / background brightness");
  v("profile_dip_threshold", o.profile.dip_threshold, "dip = samples deeper than this fraction of the deepest");
  v("profile_dip_extension", o.profile.dip_extension, "[samples] added on each side of the dip");
  v("profile_background_fraction", o.profile.background_fraction, "outer share of samples for the background");
  v("profile_centre_search", o.profile.centre_search, "[samples] deepest point searched this far from the centre");
  v("profile_lines", o.profile_lines, "parallel profiles averaged along the crack (odd)");
  v("profile_margin_px", o.profile_margin_px, "[px] background samples beyond the mask edge");
  v("linearize_srgb", o.linearize_srgb, "sRGB grey to linear before the profile");
  v("plane_radius_mm", o.plane_radius_mm, "[mm] cloud points for the local plane");
  v("min_plane_points", o.min_plane_points, "fewer: no plane (no-cloud)");
  v("max_plane_rms_mm", o.max_plane_rms_mm, "[mm] worse plane fits are flagged");
  v("max_depth_offset_mm", o.max_depth_offset_mm, "[mm] crack centre on the plane vs its depth-buffer point (bad-depth)");
  v("zbuffer_scale", o.zbuffer_scale, "depth buffer / image resolution");
  v("zbuffer_splat", o.zbuffer_splat, "[cells] each cloud point also fills its neighbours within this radius (no holes)");
  v("visibility_tolerance_mm", o.visibility_tolerance_mm, "[mm] station visibility against the depth buffer");
  v("max_footprint_mm_per_px", o.max_footprint_mm_per_px, "[mm/px] coarser views are not used");
  v("max_view_angle_deg", o.max_view_angle_deg, "[deg] more oblique views are not used");
  v("match_radius_mm", o.match_radius_mm, "[mm] a view's sample this close to a station measures it");
  v("max_views", o.max_views, "best views kept per station");
}

/// One width sample in one view.
struct ViewSample {
  int view = 0;             ///< index into the run's views
  int piece = 0;            ///< skeleton branch index within the view
  Vec2 pixel = Vec2::Zero();        ///< [px] skeleton point (crack centre)
  Vec2 normal_px = Vec2::UnitX();   ///< unit direction across the crack in the image
  Vec2 edge_left_px = Vec2::Zero(), edge_right_px = Vec2::Zero();  ///< [px] edges used for the width
  double width_mask_px = 0;         ///< [px] mask edge distance
  double width_profile_px = 0;      ///< [px] dip-area estimate (0 when no dip)
  bool profile_ok = false;
  Vec3 p_world = Vec3::Zero();      ///< [m] centre pixel on the local plane
  Vec3 n_world = Vec3::UnitZ();     ///< plane normal, towards the camera
  Vec3 edge_left_world = Vec3::Zero(), edge_right_world = Vec3::Zero();  ///< [m]
  double width_mask_mm = 0;         ///< [mm] from the mask edges
  double width_profile_mm = 0;      ///< [mm] from the profile edges
  double width_mm = 0;              ///< [mm] by StationOptions::method
  double footprint_mm_per_px = 0;   ///< [mm/px] across the crack on the plane
  double view_angle_deg = 0;        ///< [deg] ray vs plane normal
  double range_m = 0;               ///< [m] camera to p_world
  double crack_prob = 1;            ///< mean probability on the skeleton point (1 without a map)
  double plane_rms_mm = 0;
  /// "ok", "no-cloud", "bad-plane", "bad-depth", "no-edge", "coarse", "oblique"
  std::string status = "ok";
  bool good() const { return status == "ok"; }
};

/// Input of one keyframe.
struct MeasureView {
  Pose T_world_camera = Pose::Identity();
  CameraModel camera;       ///< of this image (same size)
  cv::Mat image;            ///< 8UC3 BGR or 8UC1 grey (16-bit accepted, scaled)
  cv::Mat mask;             ///< final crack mask, 8UC1 (> 0 = crack), same size
  cv::Mat prob;             ///< optional crack probability (8U / 16U scaled), same size; may be empty
  std::string name;         ///< for messages
};

/// Everything measured in one view.
struct ViewMeasurement {
  std::vector<ViewSample> samples;
  std::vector<std::vector<int>> pieces;  ///< per skeleton branch: indices into samples, in order
  std::size_t skeleton_pixels = 0, cloud_points_in_view = 0;
  std::size_t back_facing_points = 0;  ///< frustum points left out of the depth buffer (normals_outward)
  double seconds = 0;
};

/// Measures every skeleton branch of one view. `cloud` positions [m] world and `grid` over them.
/// Throws std::invalid_argument naming the view when mask/image sizes differ.
/// `normals` (optional, per cloud point): plane points must agree with the nearest point's normal
/// within 30 deg, so a plane next to an edge of the object is fitted to one face only.
ViewMeasurement measureView(const MeasureView& view, int view_index, const std::vector<Eigen::Vector3f>& cloud,
                            const PointGrid& grid, const StationOptions& options,
                            const std::vector<Eigen::Vector3f>* normals = nullptr);

/// Width across the crack at one pixel of one view: direction, edges, plane, rays (the per-sample
/// step of measureView, exposed for tests and for measuring at given pixels).
ViewSample measureAtPixel(const MeasureView& view, const cv::Mat& grey_linear, const cv::Mat& mask_f,
                          const Vec2& pixel, const std::vector<Eigen::Vector3f>& cloud, const PointGrid& grid,
                          const Vec3& p_world_guess, const StationOptions& options,
                          const std::vector<Eigen::Vector3f>* normals = nullptr);

/// Grey image as float [0,1] (linearised from sRGB when requested), as measureAtPixel expects.
cv::Mat greyForProfile(const cv::Mat& image, bool linearize_srgb);
/// Mask as float [0,1], as measureAtPixel expects.
cv::Mat maskToFloat(const cv::Mat& mask);

/// Crack direction at a pixel: unit normal across the crack from the structure tensor of Sobel
/// gradients of the Gaussian-smoothed (sigma_px) float image, summed over a window_px square (the
/// dominant gradient direction). `coherence` = (l1 - l2) / (l1 + l2) in [0,1]. UnitX when flat.
Vec2 crackNormalAt(const cv::Mat& image_f, const Vec2& pixel, double sigma_px, int window_px,
                   double* coherence = nullptr);

/// Weighted median of values (weights > 0); NaN for empty input.
double weightedMedian(std::vector<double> values, std::vector<double> weights);
/// Weighted median absolute deviation about `centre`, times 1.4826 (a sigma for Gaussian data).
double weightedMad(const std::vector<double>& values, const std::vector<double>& weights, double centre);

}  // namespace crackscan::measure
