#include "measure/stations.h"

#include <opencv2/imgproc.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "core/grey.h"
#include "core/srgb.h"
#include "fusion/fusion.h"
#include "fusion/visibility.h"
#include "measure/skeleton.h"

namespace crackscan::measure {
namespace {

constexpr double kPi = 3.14159265358979323846;

void require(bool ok, const std::string& field, const std::string& what) {
  if (!ok) throw std::invalid_argument("StationOptions." + field + " " + what);
}

/// Bilinear sample of a CV_32FC1 image, pixel centres at integers, edges clamped.
float bilinear(const cv::Mat& f, double x, double y) {
  x = std::clamp(x, 0.0, f.cols - 1.0);
  y = std::clamp(y, 0.0, f.rows - 1.0);
  const int x0 = std::min(static_cast<int>(x), f.cols - 2 < 0 ? 0 : f.cols - 2);
  const int y0 = std::min(static_cast<int>(y), f.rows - 2 < 0 ? 0 : f.rows - 2);
  const int x1 = std::min(x0 + 1, f.cols - 1), y1 = std::min(y0 + 1, f.rows - 1);
  const float ax = static_cast<float>(x - x0), ay = static_cast<float>(y - y0);
  const float* r0 = f.ptr<float>(y0);
  const float* r1 = f.ptr<float>(y1);
  return (1 - ay) * ((1 - ax) * r0[x0] + ax * r0[x1]) + ay * ((1 - ax) * r1[x0] + ax * r1[x1]);
}

/// Distance t >= 0 along dir from c where the mask falls below 0.5 (linear between 0.25 px steps);
/// negative when it stays inside up to max_t.
double edgeDistance(const cv::Mat& mask_f, const Vec2& c, const Vec2& dir, double max_t) {
  constexpr double step = 0.25;
  double prev_t = 0, prev_v = bilinear(mask_f, c.x(), c.y());
  if (prev_v < 0.5) return 0.0;
  for (double t = step; t <= max_t; t += step) {
    const Vec2 q = c + t * dir;
    if (q.x() < 0 || q.y() < 0 || q.x() > mask_f.cols - 1 || q.y() > mask_f.rows - 1) return -1;
    const double v = bilinear(mask_f, q.x(), q.y());
    if (v < 0.5) return prev_t + (prev_v - 0.5) / std::max(prev_v - v, 1e-9) * (t - prev_t);
    prev_t = t;
    prev_v = v;
  }
  return -1;
}

/// Plane fitted to the cloud around p: normal-consistent neighbours, one inlier refit.
std::optional<Plane> localPlane(const Vec3& p, const std::vector<Eigen::Vector3f>& cloud, const PointGrid& grid,
                                const std::vector<Eigen::Vector3f>* normals, const StationOptions& o) {
  const double r = o.plane_radius_mm * 1e-3;
  std::vector<std::uint32_t> idx = grid.radius(p, r);
  if (idx.size() < o.min_plane_points) return std::nullopt;
  if (normals && normals->size() == cloud.size()) {
    // Reference normal: the nearest point's.
    std::uint32_t best = idx[0];
    double bd = std::numeric_limits<double>::infinity();
    for (std::uint32_t i : idx) {
      const double d = (cloud[i].cast<double>() - p).squaredNorm();
      if (d < bd && (*normals)[i].norm() > 0.5) {
        bd = d;
        best = i;
      }
    }
    const Eigen::Vector3f n0 = (*normals)[best].normalized();
    if (n0.allFinite() && n0.norm() > 0.5) {
      std::vector<std::uint32_t> keep;
      for (std::uint32_t i : idx) {
        const Eigen::Vector3f& n = (*normals)[i];
        if (!(n.norm() > 0.5) || std::abs(n.normalized().dot(n0)) >= 0.866f) keep.push_back(i);
      }
      idx.swap(keep);
    }
  }
  std::vector<Vec3> pts;
  pts.reserve(idx.size());
  for (std::uint32_t i : idx) pts.push_back(cloud[i].cast<double>());
  auto pl = fitPlane(pts);
  if (!pl) return std::nullopt;
  const double tol = std::max(2.5 * pl->rms_m, 0.5e-3);
  std::vector<Vec3> in;
  for (const Vec3& q : pts)
    if (std::abs(pl->signedDistance(q)) <= tol) in.push_back(q);
  if (in.size() >= o.min_plane_points && in.size() < pts.size())
    if (auto pl2 = fitPlane(in)) pl = pl2;
  if (pl->points < o.min_plane_points) return std::nullopt;
  return pl;
}

std::vector<double> srgbToLinearLut() {
  std::vector<double> lut(256);
  for (int i = 0; i < 256; ++i) {
    const double c = i / 255.0;
    lut[i] = srgbToLinear(c);
  }
  return lut;
}

}  // namespace

std::string toString(WidthMethod m) { return m == WidthMethod::kMask ? "mask" : "profile"; }

WidthMethod widthMethodFromString(const std::string& s) {
  if (s == "mask") return WidthMethod::kMask;
  if (s == "profile") return WidthMethod::kProfile;
  throw std::invalid_argument("width method must be 'mask' or 'profile', got '" + s + "'");
}

void StationOptions::check() const {
  require(spacing_mm > 0, "spacing_mm", "must be positive");
  require(sample_step_px >= 1, "sample_step_px", "must be >= 1");
  require(min_branch_px >= 1, "min_branch_px", "must be >= 1");
  require(direction_sigma_px > 0, "direction_sigma_px", "must be positive");
  require(direction_window_px >= 3 && direction_window_px % 2 == 1, "direction_window_px", "must be odd and >= 3");
  require(max_half_width_px > 0, "max_half_width_px", "must be positive");
  profile.check();
  require(profile_lines >= 1 && profile_lines % 2 == 1, "profile_lines", "must be odd and >= 1");
  require(profile_margin_px >= 1, "profile_margin_px", "must be >= 1");
  require(plane_radius_mm > 0, "plane_radius_mm", "must be positive");
  require(min_plane_points >= 3, "min_plane_points", "must be >= 3");
  require(max_plane_rms_mm > 0, "max_plane_rms_mm", "must be positive");
  require(max_depth_offset_mm > 0, "max_depth_offset_mm", "must be positive");
  require(zbuffer_splat >= 0 && zbuffer_splat <= 8, "zbuffer_splat", "must be in [0, 8]");
  require(zbuffer_scale >= 0 && zbuffer_scale <= 1, "zbuffer_scale", "must be in [0, 1]");
  require(visibility_tolerance_mm > 0, "visibility_tolerance_mm", "must be positive");
  require(max_footprint_mm_per_px > 0, "max_footprint_mm_per_px", "must be positive");
  require(max_view_angle_deg > 0 && max_view_angle_deg <= 90, "max_view_angle_deg", "must be in (0, 90]");
  require(match_radius_mm > 0, "match_radius_mm", "must be positive");
  require(max_views >= 1, "max_views", "must be >= 1");
}

cv::Mat greyForProfile(const cv::Mat& image, bool linearize_srgb) {
  if (image.empty()) return cv::Mat();
  const cv::Mat g = greyOf(image);
  cv::Mat f;
  if (g.depth() == CV_8U) {
    if (linearize_srgb) {
      static const std::vector<double> lut = srgbToLinearLut();
      f.create(g.size(), CV_32FC1);
      for (int y = 0; y < g.rows; ++y) {
        const auto* s = g.ptr<std::uint8_t>(y);
        auto* d = f.ptr<float>(y);
        for (int x = 0; x < g.cols; ++x) d[x] = static_cast<float>(lut[s[x]]);
      }
      return f;
    }
    g.convertTo(f, CV_32F, 1.0 / 255.0);
  } else if (g.depth() == CV_16U) {
    g.convertTo(f, CV_32F, 1.0 / 65535.0);
    if (linearize_srgb)
      for (int y = 0; y < f.rows; ++y) {
        auto* d = f.ptr<float>(y);
        for (int x = 0; x < f.cols; ++x)
          d[x] = d[x] <= 0.04045f ? d[x] / 12.92f : std::pow((d[x] + 0.055f) / 1.055f, 2.4f);
      }
  } else {
    g.convertTo(f, CV_32F);
  }
  return f;
}

cv::Mat maskToFloat(const cv::Mat& mask) {
  if (mask.empty()) return cv::Mat();
  cv::Mat m = mask;
  if (m.channels() > 1) cv::extractChannel(mask, m, 0);
  cv::Mat f;
  cv::Mat bin = m > 0;
  bin.convertTo(f, CV_32F, 1.0 / 255.0);
  return f;
}

Vec2 crackNormalAt(const cv::Mat& image_f, const Vec2& pixel, double sigma_px, int window_px, double* coherence) {
  if (coherence) *coherence = 0;
  const int cx = static_cast<int>(std::lround(pixel.x())), cy = static_cast<int>(std::lround(pixel.y()));
  const int half = window_px / 2;
  const int pad = half + static_cast<int>(std::ceil(3 * sigma_px)) + 2;
  const cv::Rect roi = cv::Rect(cx - pad, cy - pad, 2 * pad + 1, 2 * pad + 1) & cv::Rect(0, 0, image_f.cols, image_f.rows);
  if (roi.width < 3 || roi.height < 3) return Vec2::UnitX();
  cv::Mat crop, gx, gy;
  cv::GaussianBlur(image_f(roi), crop, cv::Size(0, 0), sigma_px, sigma_px, cv::BORDER_REPLICATE);
  cv::Sobel(crop, gx, CV_32F, 1, 0, 3, 1, 0, cv::BORDER_REPLICATE);
  cv::Sobel(crop, gy, CV_32F, 0, 1, 3, 1, 0, cv::BORDER_REPLICATE);
  double jxx = 0, jxy = 0, jyy = 0;
  for (int y = cy - half; y <= cy + half; ++y)
    for (int x = cx - half; x <= cx + half; ++x) {
      const int lx = x - roi.x, ly = y - roi.y;
      if (lx < 0 || ly < 0 || lx >= roi.width || ly >= roi.height) continue;
      const double a = gx.at<float>(ly, lx), b = gy.at<float>(ly, lx);
      jxx += a * a;
      jxy += a * b;
      jyy += b * b;
    }
  const double tr = jxx + jyy;
  if (!(tr > 1e-12)) return Vec2::UnitX();
  // Eigenvector of the larger eigenvalue of [[jxx, jxy], [jxy, jyy]]: angle 0.5 atan2(2 jxy, jxx - jyy).
  const double theta = 0.5 * std::atan2(2 * jxy, jxx - jyy);
  const double disc = std::sqrt((jxx - jyy) * (jxx - jyy) + 4 * jxy * jxy);
  if (coherence) *coherence = disc / tr;
  return Vec2(std::cos(theta), std::sin(theta));
}

ViewSample measureAtPixel(const MeasureView& view, const cv::Mat& grey, const cv::Mat& mask_f, const Vec2& pixel,
                          const std::vector<Eigen::Vector3f>& cloud, const PointGrid& grid, const Vec3& guess,
                          const StationOptions& o, const std::vector<Eigen::Vector3f>* normals) {
  ViewSample s;
  s.pixel = pixel;
  // 1. Direction across the crack.
  const Vec2 n = crackNormalAt(mask_f, pixel, o.direction_sigma_px, o.direction_window_px);
  s.normal_px = n;
  // 2. Mask edges.
  const double tp = edgeDistance(mask_f, pixel, n, o.max_half_width_px);
  const double tm = edgeDistance(mask_f, pixel, -n, o.max_half_width_px);
  if (tp < 0 || tm < 0) {
    s.status = "no-edge";
    return s;
  }
  s.width_mask_px = tp + tm;
  const Vec2 mid = pixel + 0.5 * (tp - tm) * n;
  const Vec2 mask_l = pixel - tm * n, mask_r = pixel + tp * n;
  // 3. Grey-level profile across the crack, averaged over parallel lines.
  Vec2 prof_l = mid, prof_r = mid;
  if (!grey.empty()) {
    const Vec2 tv(-n.y(), n.x());
    const double hw = 0.5 * s.width_mask_px;
    const int L = static_cast<int>(
        std::ceil(std::max(hw + o.profile_margin_px, (hw + 2.0) / (1.0 - o.profile.background_fraction))));
    std::vector<double> prof(2 * L + 1, 0.0);
    const int m = o.profile_lines / 2;
    for (int k = -L; k <= L; ++k) {
      double acc = 0;
      for (int j = -m; j <= m; ++j) {
        const Vec2 q = mid + k * n + j * tv;
        acc += bilinear(grey, q.x(), q.y());
      }
      prof[k + L] = acc / (2 * m + 1);
    }
    const WidthProfileResult r = estimateWidthFromProfile(prof, o.profile);
    if (r.valid && r.detected) {
      s.profile_ok = true;
      s.width_profile_px = r.width_px;
      prof_l = mid - 0.5 * r.width_px * n;
      prof_r = mid + 0.5 * r.width_px * n;
    }
  }
  // 4. Local plane from the cloud.
  std::optional<Plane> pl = localPlane(guess, cloud, grid, normals, o);
  if (!pl) {
    s.status = "no-cloud";
    return s;
  }
  auto p_mid = pixelToPlane(view.camera, view.T_world_camera, mid, *pl);
  if (p_mid && (*p_mid - guess).norm() > 0.5e-3 * o.plane_radius_mm) {
    if (auto pl2 = localPlane(*p_mid, cloud, grid, normals, o)) {
      pl = pl2;
      p_mid = pixelToPlane(view.camera, view.T_world_camera, mid, *pl);
    }
  }
  if (!p_mid) {
    s.status = "bad-plane";
    return s;
  }
  s.plane_rms_mm = pl->rms_m * 1e3;
  if ((*p_mid - guess).norm() > o.max_depth_offset_mm * 1e-3) {
    s.status = "bad-depth";
    return s;
  }
  const Vec3 cam = view.T_world_camera.translation();
  if (pl->n.dot(cam - *p_mid) < 0) pl->n = -pl->n, pl->d = -pl->d;
  s.p_world = *p_mid;
  s.n_world = pl->n;
  s.range_m = (cam - *p_mid).norm();
  s.view_angle_deg = std::acos(std::clamp(pl->n.dot((cam - *p_mid).normalized()), -1.0, 1.0)) * 180.0 / kPi;
  if (s.plane_rms_mm > o.max_plane_rms_mm) {
    s.status = "bad-plane";
    return s;
  }
  // 5. Edges onto the plane.
  const auto ml = pixelToPlane(view.camera, view.T_world_camera, mask_l, *pl);
  const auto mr = pixelToPlane(view.camera, view.T_world_camera, mask_r, *pl);
  const auto pl_l = pixelToPlane(view.camera, view.T_world_camera, prof_l, *pl);
  const auto pl_r = pixelToPlane(view.camera, view.T_world_camera, prof_r, *pl);
  const auto p_step = pixelToPlane(view.camera, view.T_world_camera, mid + n, *pl);
  const auto p_along = pixelToPlane(view.camera, view.T_world_camera, mid + Vec2(-n.y(), n.x()), *pl);
  if (!ml || !mr || !pl_l || !pl_r || !p_step || !p_along) {
    s.status = "bad-plane";
    return s;
  }
  // The image normal of an obliquely seen crack is not the image of its 3D normal: the two edge
  // points lie on the crack's two (locally parallel) 3D edge lines, so the width is their distance
  // across the 3D crack direction, perp = plane normal x 3D tangent.
  const Vec3 t3 = (*p_along - *p_mid).normalized();
  const Vec3 perp = pl->n.cross(t3).normalized();
  s.width_mask_mm = std::abs((*ml - *mr).dot(perp)) * 1e3;
  s.width_profile_mm = std::abs((*pl_l - *pl_r).dot(perp)) * 1e3;
  s.footprint_mm_per_px = std::abs((*p_step - *p_mid).dot(perp)) * 1e3;
  const bool use_profile = o.method == WidthMethod::kProfile && s.profile_ok;
  s.width_mm = use_profile ? s.width_profile_mm : s.width_mask_mm;
  s.edge_left_px = use_profile ? prof_l : mask_l;
  s.edge_right_px = use_profile ? prof_r : mask_r;
  s.edge_left_world = use_profile ? *pl_l : *ml;
  s.edge_right_world = use_profile ? *pl_r : *mr;
  if (!view.prob.empty()) {
    cv::Mat pf;
    const int x = std::clamp(static_cast<int>(std::lround(pixel.x())), 0, view.prob.cols - 1);
    const int y = std::clamp(static_cast<int>(std::lround(pixel.y())), 0, view.prob.rows - 1);
    s.crack_prob = view.prob.depth() == CV_16U ? view.prob.at<std::uint16_t>(y, x) / 65535.0
                                               : view.prob.at<std::uint8_t>(y, x) / 255.0;
  }
  if (s.footprint_mm_per_px > o.max_footprint_mm_per_px)
    s.status = "coarse";
  else if (s.view_angle_deg > o.max_view_angle_deg)
    s.status = "oblique";
  return s;
}

ViewMeasurement measureView(const MeasureView& view, int view_index, const std::vector<Eigen::Vector3f>& cloud,
                            const PointGrid& grid, const StationOptions& o,
                            const std::vector<Eigen::Vector3f>* normals) {
  const auto t0 = std::chrono::steady_clock::now();
  o.check();
  ViewMeasurement out;
  if (view.mask.empty()) return out;
  const cv::Size size(view.camera.width, view.camera.height);
  if (view.mask.size() != size)
    throw std::invalid_argument(view.name + ": mask is " + std::to_string(view.mask.cols) + "x" +
                                std::to_string(view.mask.rows) + ", camera is " + std::to_string(size.width) + "x" +
                                std::to_string(size.height));
  if (!view.image.empty() && view.image.size() != size)
    throw std::invalid_argument(view.name + ": image size differs from the camera model");
  if (!view.prob.empty() && view.prob.size() != size)
    throw std::invalid_argument(view.name + ": probability map size differs from the camera model");
  cv::Mat m8 = view.mask;
  if (m8.channels() > 1) cv::extractChannel(view.mask, m8, 0);
  m8 = m8 > 0;
  if (cv::countNonZero(m8) == 0) return out;
  const cv::Mat mask_f = maskToFloat(m8);
  const cv::Mat grey = greyForProfile(view.image, o.linearize_srgb);
  const cv::Mat sk = skeletonize(m8);
  const std::vector<SkeletonPiece> pieces = traceSkeleton(sk, o.min_branch_px);
  out.skeleton_pixels = static_cast<std::size_t>(cv::countNonZero(sk));

  // Depth buffer of the cloud for the first depth guess of each sample.
  fusion::FusionOptions fo;
  const fusion::FrustumPoints fp = fusion::frustumCull(cloud, view.T_world_camera, view.camera, fo);
  out.cloud_points_in_view = fp.index.size();
  double sc = o.zbuffer_scale;
  if (!(sc > 0)) {
    // Median nearest-neighbour spacing of up to 300 frustum points.
    std::vector<double> nn;
    const std::size_t stride = std::max<std::size_t>(1, fp.index.size() / 300);
    for (std::size_t i = 0; i < fp.index.size(); i += stride) {
      const Vec3 p = cloud[fp.index[i]].cast<double>();
      double best = std::numeric_limits<double>::infinity();
      for (std::uint32_t j : grid.radius(p, 0.01))
        if (j != fp.index[i]) best = std::min(best, (cloud[j].cast<double>() - p).norm());
      if (std::isfinite(best)) nn.push_back(best);
    }
    double spacing = 0.002;
    if (!nn.empty()) {
      std::nth_element(nn.begin(), nn.begin() + nn.size() / 2, nn.end());
      spacing = std::max(nn[nn.size() / 2], 1e-5);
    }
    sc = fusion::autoZBufferScale(fp.p_camera, view.camera, spacing, 0.5);
  }
  const int bw = std::max(1, static_cast<int>(std::ceil(size.width * sc))),
            bh = std::max(1, static_cast<int>(std::ceil(size.height * sc)));
  cv::Mat zbuf(bh, bw, CV_32FC1, cv::Scalar(std::numeric_limits<float>::infinity()));
  const Eigen::Vector3f cam_centre = view.T_world_camera.translation().cast<float>();
  constexpr float kBackFaceTolerance = 0.1f;  // as fusion's default back_face_tolerance
  const bool cull = o.normals_outward && normals && normals->size() == cloud.size();
  std::size_t culled = 0;
  for (std::size_t i = 0; i < fp.index.size(); ++i) {
    if (cull && (*normals)[fp.index[i]].norm() > 0.5 &&
        fusion::isBackFacing((*normals)[fp.index[i]], cloud[fp.index[i]] - cam_centre, kBackFaceTolerance)) {
      ++culled;
      continue;
    }
    const int x = std::clamp(static_cast<int>(fp.pixel[i].x() * sc), 0, bw - 1);
    const int y = std::clamp(static_cast<int>(fp.pixel[i].y() * sc), 0, bh - 1);
    const float zi = fp.p_camera[i].z();
    for (int yy = std::max(0, y - o.zbuffer_splat); yy <= std::min(bh - 1, y + o.zbuffer_splat); ++yy)
      for (int xx = std::max(0, x - o.zbuffer_splat); xx <= std::min(bw - 1, x + o.zbuffer_splat); ++xx) {
        float& z = zbuf.at<float>(yy, xx);
        z = std::min(z, zi);
      }
  }
  out.back_facing_points = culled;
  auto depthAt = [&](const Vec2& px) -> double {
    const int x = static_cast<int>(px.x() * sc), y = static_cast<int>(px.y() * sc);
    for (int r = 0; r <= 3; ++r) {
      float best = std::numeric_limits<float>::infinity();
      for (int yy = y - r; yy <= y + r; ++yy)
        for (int xx = x - r; xx <= x + r; ++xx)
          if (xx >= 0 && yy >= 0 && xx < bw && yy < bh) best = std::min(best, zbuf.at<float>(yy, xx));
      if (std::isfinite(best)) return best;
    }
    return -1;
  };

  for (std::size_t pi = 0; pi < pieces.size(); ++pi) {
    const auto& px = pieces[pi].pixels;
    std::vector<int> idx;
    for (std::size_t k = 0; k < px.size(); k += static_cast<std::size_t>(o.sample_step_px)) {
      const Vec2 pixel(px[k].x, px[k].y);
      ViewSample s;
      const double z = depthAt(pixel);
      const auto ray = view.camera.unproject(pixel);
      if (z <= 0 || !ray || !((*ray).z() > 1e-6)) {
        s.pixel = pixel;
        s.status = "no-cloud";
      } else {
        const Vec3 guess = view.T_world_camera * (*ray * (z / ray->z()));
        s = measureAtPixel(view, grey, mask_f, pixel, cloud, grid, guess, o, normals);
      }
      s.view = view_index;
      s.piece = static_cast<int>(pi);
      idx.push_back(static_cast<int>(out.samples.size()));
      out.samples.push_back(s);
    }
    out.pieces.push_back(std::move(idx));
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

double weightedMedian(std::vector<double> values, std::vector<double> weights) {
  if (values.empty() || values.size() != weights.size()) return std::numeric_limits<double>::quiet_NaN();
  std::vector<std::size_t> order(values.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return values[a] < values[b]; });
  double total = 0;
  for (double w : weights) total += std::max(w, 0.0);
  if (!(total > 0)) return std::numeric_limits<double>::quiet_NaN();
  double acc = 0;
  for (std::size_t k = 0; k < order.size(); ++k) {
    acc += std::max(weights[order[k]], 0.0);
    if (acc >= 0.5 * total - 1e-12 * total) {
      // Exactly half: average with the next value (the usual even-count median).
      if (std::abs(acc - 0.5 * total) <= 1e-12 * total && k + 1 < order.size())
        return 0.5 * (values[order[k]] + values[order[k + 1]]);
      return values[order[k]];
    }
  }
  return values[order.back()];
}

double weightedMad(const std::vector<double>& values, const std::vector<double>& weights, double centre) {
  std::vector<double> dev(values.size());
  for (std::size_t i = 0; i < values.size(); ++i) dev[i] = std::abs(values[i] - centre);
  return 1.4826 * weightedMedian(dev, weights);
}

}  // namespace crackscan::measure
