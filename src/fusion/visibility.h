#pragma once
// Visibility of cloud points from one camera: frustum culling, then Hidden Point Removal
// (Katz, Tal, Basri 2007) or a z-buffer test.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/camera.h"
#include "fusion/options.h"

namespace crackscan::fusion {

/// The points of a cloud inside one camera's frustum.
struct FrustumPoints {
  std::vector<std::uint32_t> index;       ///< into the cloud
  std::vector<Eigen::Vector3f> p_camera;  ///< [m] camera frame
  std::vector<Eigen::Vector2f> pixel;     ///< [px] distorted image coordinates
};

/// Transforms the cloud into the camera frame and keeps the points with depth in
/// [min_depth_m, max_depth_m] that project (with distortion) inside the image.
FrustumPoints frustumCull(const std::vector<Eigen::Vector3f>& p_world, const Pose& T_world_camera,
                          const CameraModel& camera, const FusionOptions& options);

struct VisibilityResult {
  std::vector<std::uint8_t> visible;  ///< per input point, 1 = visible
  std::size_t num_visible = 0;
  bool ok = true;                     ///< false when qhull failed (visible is then all 1)
  std::string error;                  ///< qhull's message when !ok
};

/// HPR: spherical flip p' = p + 2 (R - |p|) p / |p| about the camera (the origin), R = max|p| *
/// 10^gamma; the points whose flips are vertices of conv(flipped points ∪ origin) are visible.
/// Fewer than 4 points are all visible.
VisibilityResult hiddenPointRemoval(const std::vector<Eigen::Vector3f>& p_camera, double gamma);

/// Z-buffer: per buffer pixel the nearest camera z, each point splatted over (2 r + 1)^2 pixels
/// of a buffer at `zbuffer_scale` of the image; visible when z <= buffer + tolerance, with
/// tolerance = tol_abs + tol_rel z, plus, when normals (camera frame) are given, the depth change
/// of a surface inclined by theta over the splat: (r + 1) * cell(z) * tan(min(theta, 80 deg)).
/// Without that term a splat hides the farther points of the same oblique surface.
VisibilityResult zbufferVisibility(const std::vector<Eigen::Vector3f>& p_camera,
                                   const std::vector<Eigen::Vector2f>& pixel, const CameraModel& camera,
                                   const FusionOptions& options,
                                   const std::vector<Eigen::Vector3f>* n_camera = nullptr);

/// The automatic z-buffer scale: cell = spacing / cells_per_spacing projected at the median depth.
double autoZBufferScale(const std::vector<Eigen::Vector3f>& p_camera, const CameraModel& camera, double spacing_m,
                        double cells_per_spacing);

/// The camera sees the surface from behind: its outward normal and the camera-to-point ray point
/// the same way, cos(normal, ray) > tolerance (FusionOptions::back_face_tolerance). Normals of
/// unknown direction (zero) are never back-facing.
inline bool isBackFacing(const Eigen::Vector3f& normal, const Eigen::Vector3f& ray_camera_to_point, float tolerance) {
  const float nn = normal.norm(), rn = ray_camera_to_point.norm();
  return nn > 0 && rn > 0 && normal.dot(ray_camera_to_point) > tolerance * nn * rn;
}
/// Dispatches on options.visibility; n_camera as for zbufferVisibility (unused by HPR).
VisibilityResult visibility(const FrustumPoints& points, const CameraModel& camera, const FusionOptions& options,
                            const std::vector<Eigen::Vector3f>* n_camera = nullptr);

}  // namespace crackscan::fusion
