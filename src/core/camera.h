#pragma once
// Camera models. Camera frame: x right, y down, z forward (OpenCV convention).
//  - pinhole + radial-tangential (OpenCV/Kalibr "radtan"): k1 k2 p1 p2 k3
//  - equidistant fisheye (OpenCV fisheye/Kalibr "equidistant"): k1..k4 on theta
#include <array>
#include <optional>
#include <string>

#include "core/pose.h"

namespace crackscan {

enum class DistortionModel { kRadTan, kEquidistant };

std::string toString(DistortionModel m);
/// Accepts "radtan", "plumb_bob", "pinhole-radtan", "equidistant", "fisheye"; throws otherwise.
DistortionModel distortionModelFromString(const std::string& s);

struct CameraModel {
  int width = 0;   ///< [px]
  int height = 0;  ///< [px]
  double fx = 0, fy = 0, cx = 0, cy = 0;  ///< [px]
  DistortionModel model = DistortionModel::kRadTan;
  /// radtan: k1 k2 p1 p2 k3; equidistant: k1 k2 k3 k4 (5th unused).
  std::array<double, 5> dist{0, 0, 0, 0, 0};

  /// Throws std::invalid_argument naming the bad field.
  void check() const;

  /// Normalised undistorted (x/z, y/z) -> normalised distorted coordinates.
  Vec2 distort(const Vec2& xn) const;
  /// Inverse of distort (Gauss-Newton); returns nullopt if it does not converge.
  std::optional<Vec2> undistort(const Vec2& xd) const;

  /// Point in the camera frame -> pixel. nullopt when z <= min_depth or (for fisheye) behind.
  /// Does not check the image bounds; see inImage().
  std::optional<Vec2> project(const Vec3& p_camera, double min_depth = 1e-6) const;
  /// Pixel -> unit-length viewing ray in the camera frame.
  std::optional<Vec3> unproject(const Vec2& pixel) const;
  /// Pixel in the distorted image -> pixel in the ideal pinhole image with the same K.
  std::optional<Vec2> undistortPixel(const Vec2& pixel) const;
  bool inImage(const Vec2& pixel, double border = 0.0) const;
  /// Scales intrinsics for an image resized by `factor` (0.5 = half size).
  CameraModel scaled(double factor) const;
};

}  // namespace crackscan
