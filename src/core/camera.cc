#include "core/camera.h"

#include <cmath>
#include <stdexcept>

namespace crackscan {

std::string toString(DistortionModel m) {
  return m == DistortionModel::kRadTan ? "radtan" : "equidistant";
}

DistortionModel distortionModelFromString(const std::string& s) {
  if (s == "radtan" || s == "plumb_bob" || s == "pinhole-radtan" || s == "rational_polynomial")
    return DistortionModel::kRadTan;
  if (s == "equidistant" || s == "fisheye" || s == "pinhole-equi" || s == "equi")
    return DistortionModel::kEquidistant;
  throw std::invalid_argument("unknown distortion model '" + s +
                              "' (expected radtan or equidistant)");
}

void CameraModel::check() const {
  if (width <= 0 || height <= 0)
    throw std::invalid_argument("camera: resolution must be positive, got " +
                                std::to_string(width) + "x" + std::to_string(height));
  if (!(fx > 0) || !(fy > 0))
    throw std::invalid_argument("camera: focal lengths must be positive (fx=" +
                                std::to_string(fx) + ", fy=" + std::to_string(fy) + ")");
  for (double d : dist)
    if (!std::isfinite(d)) throw std::invalid_argument("camera: non-finite distortion coefficient");
}

Vec2 CameraModel::distort(const Vec2& xn) const {
  const double x = xn.x(), y = xn.y();
  if (model == DistortionModel::kRadTan) {
    const double k1 = dist[0], k2 = dist[1], p1 = dist[2], p2 = dist[3], k3 = dist[4];
    const double r2 = x * x + y * y;
    const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
    return {x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
            y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y};
  }
  // Equidistant: theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8).
  const double r = std::sqrt(x * x + y * y);
  if (r < 1e-12) return xn;
  const double th = std::atan(r);
  const double t2 = th * th;
  const double thd = th * (1 + t2 * (dist[0] + t2 * (dist[1] + t2 * (dist[2] + t2 * dist[3]))));
  return xn * (thd / r);
}

std::optional<Vec2> CameraModel::undistort(const Vec2& xd) const {
  if (model == DistortionModel::kEquidistant) {
    const double rd = xd.norm();
    if (rd < 1e-12) return xd;
    // Newton on theta: f(theta) = theta*(1+k1 t^2+...) - rd.
    double th = rd;
    for (int i = 0; i < 30; ++i) {
      const double t2 = th * th;
      const double f = th * (1 + t2 * (dist[0] + t2 * (dist[1] + t2 * (dist[2] + t2 * dist[3])))) - rd;
      const double df = 1 + t2 * (3 * dist[0] + t2 * (5 * dist[1] + t2 * (7 * dist[2] + t2 * 9 * dist[3])));
      if (std::abs(df) < 1e-12) return std::nullopt;
      const double step = f / df;
      th -= step;
      if (std::abs(step) < 1e-14) break;
    }
    if (!(th >= 0) || th >= M_PI / 2) return std::nullopt;
    return xd * (std::tan(th) / rd);
  }
  // Radtan: Gauss-Newton with the analytic Jacobian of distort().
  Vec2 x = xd;
  for (int i = 0; i < 50; ++i) {
    const Vec2 e = distort(x) - xd;
    if (e.squaredNorm() < 1e-28) return x;
    const double h = 1e-7;
    Eigen::Matrix2d J;
    J.col(0) = (distort(x + Vec2(h, 0)) - distort(x - Vec2(h, 0))) / (2 * h);
    J.col(1) = (distort(x + Vec2(0, h)) - distort(x - Vec2(0, h))) / (2 * h);
    const Vec2 step = J.partialPivLu().solve(e);
    if (!step.allFinite()) return std::nullopt;
    x -= step;
  }
  if ((distort(x) - xd).norm() > 1e-9) return std::nullopt;
  return x;
}

std::optional<Vec2> CameraModel::project(const Vec3& p, double min_depth) const {
  if (!(p.z() > min_depth)) return std::nullopt;
  const Vec2 xd = distort(Vec2(p.x() / p.z(), p.y() / p.z()));
  return Vec2(fx * xd.x() + cx, fy * xd.y() + cy);
}

std::optional<Vec3> CameraModel::unproject(const Vec2& pixel) const {
  const Vec2 xd((pixel.x() - cx) / fx, (pixel.y() - cy) / fy);
  auto xn = undistort(xd);
  if (!xn) return std::nullopt;
  return Vec3(xn->x(), xn->y(), 1.0).normalized();
}

std::optional<Vec2> CameraModel::undistortPixel(const Vec2& pixel) const {
  auto ray = unproject(pixel);
  if (!ray) return std::nullopt;
  return Vec2(fx * ray->x() / ray->z() + cx, fy * ray->y() / ray->z() + cy);
}

bool CameraModel::inImage(const Vec2& px, double border) const {
  // Pixel centres are at integer coordinates; the image covers [-0.5, w-0.5).
  return px.x() >= -0.5 + border && px.y() >= -0.5 + border && px.x() < width - 0.5 - border &&
         px.y() < height - 0.5 - border;
}

CameraModel CameraModel::scaled(double f) const {
  CameraModel c = *this;
  c.width = static_cast<int>(std::lround(width * f));
  c.height = static_cast<int>(std::lround(height * f));
  c.fx *= f;
  c.fy *= f;
  // Keep pixel-centre convention: centre of pixel 0 stays at 0 -> (c + 0.5) * f - 0.5.
  c.cx = (cx + 0.5) * f - 0.5;
  c.cy = (cy + 0.5) * f - 0.5;
  return c;
}

}  // namespace crackscan
