#pragma once
// Camera renderer: ray casting through the distorted camera model with (adaptive) supersampling,
// Lambertian shading (directional light + ambient + a head light on the rig), exposure noise,
// optional defocus and motion blur, and the ground-truth crack mask (any supersample) and crack
// coverage (fraction of supersamples) from the same supersamples.
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "core/camera.h"
#include "sim/scene_spec.h"

namespace crackscan::sim {

struct RenderStats {
  std::uint64_t rays = 0;                 ///< primary rays cast
  std::uint64_t pixels = 0;
  std::uint64_t supersampled_pixels = 0;  ///< pixels that got supersampling^2 rays
  std::uint64_t crack_pixels = 0;         ///< mask pixels
  double seconds = 0;                     ///< wall time of render()
};

struct RenderedImage {
  cv::Mat bgr;         ///< 8UC3, sRGB
  cv::Mat crack_mask;  ///< 8UC1, 255 where a supersample of the pixel footprint hit a crack
  /// 8UC1, the fraction of the pixel's supersamples that hit a crack (0..255): the sub-pixel
  /// ground truth (a crack edge crossing the pixel gives its covered fraction, not 255).
  cv::Mat crack_coverage;
  RenderStats stats;
};

class Renderer {
 public:
  /// `camera` is the model of the rendered image (already scaled, see CameraModel::scaled).
  Renderer(const Scene& scene, const CameraModel& camera, const RigSpec& rig, const LightSpec& light);

  /// Renders one image. `T_world_camera` holds the camera poses across the exposure (one pose:
  /// no motion blur; several: the supersamples are spread over them). `seed` drives jitter and
  /// noise, hashed per pixel, so the result does not depend on the thread schedule.
  RenderedImage render(const std::vector<Pose>& T_world_camera, std::uint64_t seed) const;

  /// Linear radiance along one world ray (the sky where nothing is hit); also reports the crack flag.
  Vec3 shade(const Ray& ray, bool* is_crack = nullptr) const;
  /// Viewing ray in the camera frame for a (sub)pixel position, from the undistortion table.
  Vec3 rayCamera(double u, double v) const;
  const CameraModel& camera() const { return camera_; }

 private:
  const Scene& scene_;
  CameraModel camera_;
  RigSpec rig_;
  LightSpec light_;
  int lut_step_ = 4;      // [px] spacing of the undistortion table
  int lut_w_ = 0, lut_h_ = 0;
  std::vector<Vec2> lut_;  // normalised undistorted (x/z, y/z) at the table nodes
};

}  // namespace crackscan::sim
