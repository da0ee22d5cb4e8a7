#include "fusion/visibility.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

extern "C" {
#include <libqhull_r/qhull_ra.h>
}

namespace crackscan::fusion {
namespace {

/// Largest squared undistorted normalised radius of the image border (plus 10 %), so points
/// far outside the field of view are culled before the distortion polynomial folds them back
/// into the image. Infinite when the border cannot be unprojected in front of the camera.
double maxNormalisedRadius2(const CameraModel& cam) {
  double r2 = 0;
  const int steps = 32;
  for (int i = 0; i <= steps; ++i) {
    const double a = static_cast<double>(i) / steps;
    const Vec2 border[4] = {{a * (cam.width - 1), 0.0},
                            {a * (cam.width - 1), cam.height - 1.0},
                            {0.0, a * (cam.height - 1)},
                            {cam.width - 1.0, a * (cam.height - 1)}};
    for (const Vec2& px : border) {
      const auto ray = cam.unproject(px);
      if (!ray || ray->z() < 0.05) return std::numeric_limits<double>::infinity();
      r2 = std::max(r2, (ray->x() * ray->x() + ray->y() * ray->y()) / (ray->z() * ray->z()));
    }
  }
  return r2 * 1.21;
}

}  // namespace

FrustumPoints frustumCull(const std::vector<Eigen::Vector3f>& p_world, const Pose& T_world_camera,
                          const CameraModel& camera, const FusionOptions& options) {
  FrustumPoints out;
  const std::size_t n = p_world.size();
  if (n == 0) return out;
  const Pose T_camera_world = T_world_camera.inverse();
  const Eigen::Matrix3d R = T_camera_world.linear();
  const Eigen::Vector3d t = T_camera_world.translation();
  const double r2_max = maxNormalisedRadius2(camera);
  std::vector<std::uint8_t> keep(n, 0);
  std::vector<Eigen::Vector3f> pc(n);
  std::vector<Eigen::Vector2f> px(n);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      const Eigen::Vector3d p = R * p_world[i].cast<double>() + t;
      if (!(p.z() >= options.min_depth_m && p.z() <= options.max_depth_m)) continue;
      if ((p.x() * p.x() + p.y() * p.y()) > r2_max * p.z() * p.z()) continue;
      const auto uv = camera.project(p, options.min_depth_m);
      if (!uv || !camera.inImage(*uv, options.image_border_px)) continue;
      keep[i] = 1;
      pc[i] = p.cast<float>();
      px[i] = uv->cast<float>();
    }
  });
  const std::size_t m = static_cast<std::size_t>(std::count(keep.begin(), keep.end(), 1));
  out.index.reserve(m);
  out.p_camera.reserve(m);
  out.pixel.reserve(m);
  for (std::size_t i = 0; i < n; ++i) {
    if (!keep[i]) continue;
    out.index.push_back(static_cast<std::uint32_t>(i));
    out.p_camera.push_back(pc[i]);
    out.pixel.push_back(px[i]);
  }
  return out;
}

VisibilityResult hiddenPointRemoval(const std::vector<Eigen::Vector3f>& p_camera, double gamma) {
  VisibilityResult res;
  const std::size_t n = p_camera.size();
  res.visible.assign(n, 0);
  if (n < 4) {
    std::fill(res.visible.begin(), res.visible.end(), 1);
    res.num_visible = n;
    return res;
  }
  double max_norm = 0;
  for (const auto& p : p_camera) max_norm = std::max(max_norm, static_cast<double>(p.norm()));
  const double R = max_norm * std::pow(10.0, gamma);
  // Flipped points (Katz 2007, eq. 1) followed by the camera at the origin.
  std::vector<coordT> pts(3 * (n + 1));
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = p_camera[i].cast<double>();
    const double d = std::max(p.norm(), 1e-12);
    const Eigen::Vector3d f = p * (2.0 * R / d - 1.0);  // p + 2 (R - |p|) p / |p|
    pts[3 * i] = f.x();
    pts[3 * i + 1] = f.y();
    pts[3 * i + 2] = f.z();
  }
  pts[3 * n] = pts[3 * n + 1] = pts[3 * n + 2] = 0.0;

  // qhull reports into a FILE*; collect it in memory so the library prints nothing.
  char* err_buf = nullptr;
  std::size_t err_len = 0;
  FILE* err = open_memstream(&err_buf, &err_len);
  qhT qh_storage;
  qhT* qh = &qh_storage;
  qh_zero(qh, err);
  char cmd[] = "qhull Qt";  // triangulated output; vertices are the hull's extreme points
  const int code = qh_new_qhull(qh, 3, static_cast<int>(n + 1), pts.data(), False, cmd, nullptr, err);
  if (code == 0) {
    vertexT* vertex;
    FORALLvertices {
      const int id = qh_pointid(qh, vertex->point);
      if (id >= 0 && static_cast<std::size_t>(id) < n) res.visible[id] = 1;
    }
  }
  qh_freeqhull(qh, !qh_ALL);
  int curlong = 0, totlong = 0;
  qh_memfreeshort(qh, &curlong, &totlong);
  if (err) std::fclose(err);
  if (code != 0) {
    res.ok = false;
    res.error = err_buf ? std::string(err_buf, err_len) : std::string("qhull error ") + std::to_string(code);
    std::fill(res.visible.begin(), res.visible.end(), 1);
  }
  std::free(err_buf);
  res.num_visible = static_cast<std::size_t>(std::count(res.visible.begin(), res.visible.end(), 1));
  return res;
}

VisibilityResult zbufferVisibility(const std::vector<Eigen::Vector3f>& p_camera,
                                   const std::vector<Eigen::Vector2f>& pixel, const CameraModel& camera,
                                   const FusionOptions& options, const std::vector<Eigen::Vector3f>* n_camera) {
  VisibilityResult res;
  const std::size_t n = p_camera.size();
  res.visible.assign(n, 0);
  if (n == 0) return res;
  const double s = options.zbuffer_scale > 0 ? options.zbuffer_scale : 0.25;  // auto is resolved by the caller
  const int W = std::max(1, static_cast<int>(std::ceil(camera.width * s)));
  const int H = std::max(1, static_cast<int>(std::ceil(camera.height * s)));
  const int r = options.zbuffer_splat_px;
  std::vector<float> zbuf(static_cast<std::size_t>(W) * H, std::numeric_limits<float>::infinity());
  std::vector<int> cell(n);
  // Pixel centres: image pixel u covers [u - 0.5, u + 0.5); buffer cell = floor((u + 0.5) s).
  for (std::size_t i = 0; i < n; ++i) {
    const int bx = std::clamp(static_cast<int>(std::floor((pixel[i].x() + 0.5) * s)), 0, W - 1);
    const int by = std::clamp(static_cast<int>(std::floor((pixel[i].y() + 0.5) * s)), 0, H - 1);
    cell[i] = by * W + bx;
    const float z = p_camera[i].z();
    for (int y = std::max(0, by - r); y <= std::min(H - 1, by + r); ++y)
      for (int x = std::max(0, bx - r); x <= std::min(W - 1, bx + r); ++x) {
        float& b = zbuf[static_cast<std::size_t>(y) * W + x];
        if (z < b) b = z;
      }
  }
  const double cell_per_z = 1.0 / (std::max(camera.fx, camera.fy) * s);  // [m] buffer cell at z = 1 m
  const double tan_max = std::tan(80.0 * M_PI / 180.0);
  const bool slope = n_camera && n_camera->size() == n;
  for (std::size_t i = 0; i < n; ++i) {
    const double z = p_camera[i].z();
    double tol = options.zbuffer_tolerance_m + options.zbuffer_tolerance_rel * z;
    if (slope && (*n_camera)[i].squaredNorm() > 0) {
      const double c = std::abs((*n_camera)[i].dot(p_camera[i])) / std::max(1e-9f, p_camera[i].norm());
      const double t = c > 1e-6 ? std::min(tan_max, std::sqrt(std::max(0.0, 1 - c * c)) / c) : tan_max;
      tol += (r + 1) * cell_per_z * z * t;
    }
    if (z <= zbuf[cell[i]] + tol) {
      res.visible[i] = 1;
      ++res.num_visible;
    }
  }
  return res;
}

double autoZBufferScale(const std::vector<Eigen::Vector3f>& p_camera, const CameraModel& camera, double spacing_m,
                        double cells_per_spacing) {
  if (p_camera.empty() || !(spacing_m > 0)) return 0.25;
  std::vector<float> z;
  const std::size_t stride = std::max<std::size_t>(1, p_camera.size() / 10000);
  for (std::size_t i = 0; i < p_camera.size(); i += stride) z.push_back(p_camera[i].z());
  std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
  const double spacing_px = std::max(camera.fx, camera.fy) * spacing_m / z[z.size() / 2];
  return std::clamp(cells_per_spacing / spacing_px, 1.0 / 64, 1.0);
}

VisibilityResult visibility(const FrustumPoints& points, const CameraModel& camera, const FusionOptions& options,
                            const std::vector<Eigen::Vector3f>* n_camera) {
  if (options.visibility == VisibilityMethod::kHpr) return hiddenPointRemoval(points.p_camera, options.hpr_gamma);
  return zbufferVisibility(points.p_camera, points.pixel, camera, options, n_camera);
}

}  // namespace crackscan::fusion
