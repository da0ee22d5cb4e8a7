#pragma once
// Multi-frame multi-modal fusion (paper section 3.3): per view, frustum culling and visibility,
// projection with the full distortion model, bilinear sampling of colour and crack probability,
// per point the top-N views by w = l1 S1 + l2 S2, weighted mean colour and crack probability.
#include <opencv2/core.hpp>

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/pose.h"
#include "fusion/options.h"
#include "io/point_cloud.h"

namespace crackscan::fusion {

/// One image to fuse.
struct ViewInput {
  Pose T_world_camera = Pose::Identity();
  CameraModel camera;  ///< model of `image` (same size)
  cv::Mat image;       ///< 8UC3 BGR, 8UC1 grey, or 16-bit of either
  /// Optional crack probability (8UC1 / 16UC1 scaled by 255 / 65535) or binary mask (0/255, or
  /// 0/1); same size as `image`; empty = no label information from this view.
  cv::Mat crack;
  std::string name;        ///< for error messages (image file or stamp)
  std::string crack_name;  ///< for error messages (mask file)
};

/// What one view contributed.
struct ViewStats {
  std::size_t frustum_points = 0;  ///< inside the frustum
  std::size_t visible_points = 0;  ///< passed the visibility test (and incidence limit)
  std::size_t back_facing = 0;     ///< visible in the depth test but seen from behind (culled)
  bool hpr_failed = false;         ///< qhull failed; the z-buffer was used for this view
  double zbuffer_scale = 0;        ///< z-buffer resolution used (0 = not used)
  std::string hpr_error;
  double seconds = 0;              ///< wall time of addView
};

struct FusionResult {
  std::vector<std::array<std::uint8_t, 3>> rgb;  ///< weighted mean colour (0 where unobserved)
  std::vector<Eigen::Vector3f> normals;          ///< given or estimated; outward, else towards the best view
  std::vector<float> crack_prob;                 ///< [0, 1] weighted over the top views with labels
  std::vector<std::uint8_t> crack_label;         ///< crack_prob >= label_threshold
  std::vector<std::uint16_t> view_count;         ///< views that saw the point (not only the top N)
  std::vector<std::uint8_t> label_views;         ///< top views that carried a crack map

  std::size_t points = 0, observed_points = 0, crack_points = 0;
  std::size_t views = 0;
  std::uint64_t visibility_tests = 0;  ///< point-view pairs tested for visibility
  bool normals_estimated = false;
  bool back_face_culling = false;      ///< whether back-facing views were ignored (outward normals known)
  std::uint64_t back_facing = 0;       ///< point-view pairs rejected as back-facing
  double median_spacing_m = 0;         ///< from the normal estimation (0 when normals were given)
  std::vector<ViewStats> view_stats;
  std::vector<std::string> warnings;
};

/// Stateful fusion: add views one at a time (a recording's images need not be held in memory),
/// then finish(). Throws std::invalid_argument for bad options or a bad view (naming it).
class FusionAccumulator {
 public:
  /// Uses the cloud's nx ny nz when present, else estimates normals (PCA over k neighbours).
  FusionAccumulator(const io::PointCloud& cloud, const FusionOptions& options);
  ViewStats addView(const ViewInput& view);
  FusionResult finish();
  std::size_t size() const { return xyz_.size(); }
  const std::vector<Eigen::Vector3f>& points() const { return xyz_; }

 private:
  struct Obs {
    float w;
    float prob;  // < 0: the view had no crack map
    float r, g, b;
  };
  FusionOptions opt_;
  std::vector<Eigen::Vector3f> xyz_;
  FusionResult res_;
  double spacing_m_ = 0;              // median point spacing, for the automatic z-buffer scale
  std::vector<Obs> top_;              // top_views slots per point, sorted by w descending
  std::vector<std::uint8_t> ntop_;    // filled slots per point
};

/// Fuses all views at once (a convenience over FusionAccumulator).
FusionResult fuseViews(const io::PointCloud& cloud, const std::vector<ViewInput>& views, const FusionOptions& options);

/// Paper weights for a point at p_camera [m] (camera frame): S1 = cos of the angle between the
/// camera-to-point ray and the optical axis, S2 = exp(-(|p| - d0)^2 / (2 sigma^2)).
double viewWeight(const Eigen::Vector3d& p_camera, const FusionOptions& options, double* s1 = nullptr,
                  double* s2 = nullptr);

/// Bilinear sample of channel c of an 8U/16U image at pixel (u, v) (pixel centres at integers),
/// scaled to [0, 1]; edge pixels are clamped.
float sampleBilinear(const cv::Mat& image, double u, double v, int c);

/// The output cloud: x y z red green blue (uchar) nx ny nz crack_prob (float) crack_label (uchar)
/// view_count (ushort).
io::PointCloud toPointCloud(const std::vector<Eigen::Vector3f>& xyz, const FusionResult& result);

}  // namespace crackscan::fusion
