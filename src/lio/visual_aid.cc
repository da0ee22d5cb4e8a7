#include "lio/visual_aid.h"

#include "core/grey.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/video/tracking.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace crackscan::lio {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;

cv::Mat toGrey8(const cv::Mat& img) {
  cv::Mat g = greyOf(img);
  if (g.depth() == CV_16U) g.convertTo(g, CV_8U, 1.0 / 256.0);
  return g;
}

}  // namespace

VisualTracker::VisualTracker(const LioOptions& options, const CameraModel& camera, const Pose& T_imu_camera,
                             double camera_time_offset_s)
    : o_(options), camera_(camera), T_imu_camera_(T_imu_camera), time_offset_s_(camera_time_offset_s) {
  camera_.check();
  options.check();
  scale_ = std::min(1.0, o_.visual_image_width_px / static_cast<double>(camera_.width));
  reduced_ = camera_.scaled(scale_);
}

void VisualTracker::addImage(const ImageFrame& frame) {
  ++stats_.images;
  if (frame.image.empty()) {
    ++dropped_;
    return;
  }
  if (frame.image.cols != camera_.width || frame.image.rows != camera_.height) {
    ++dropped_;  // another camera's size: the calibration does not apply
    return;
  }
  cv::Mat grey = toGrey8(frame.image);
  VisualFrame f;
  f.t_imu = frame.stamp + fromSeconds(time_offset_s_);
  if (scale_ < 1.0)
    cv::resize(grey, f.grey, cv::Size(reduced_.width, reduced_.height), 0, 0, cv::INTER_AREA);
  else
    f.grey = grey.clone();
  if (o_.visual_highpass_sigma_px > 0) {
    // Texture without the light: a headlight that moves with the rig (tunnels, under decks) and
    // vignetting change each surface point's brightness between images, and on faint concrete
    // texture that slow gradient, not the grain, is what Lucas-Kanade then follows.
    cv::Mat low;
    cv::GaussianBlur(f.grey, low, cv::Size(0, 0), o_.visual_highpass_sigma_px);
    cv::Mat hp;
    cv::addWeighted(f.grey, o_.visual_highpass_gain, low, -o_.visual_highpass_gain, 128.0, hp, CV_8U);
    f.grey = hp;
  }
  queue_.push_back(std::move(f));
  // A queue that is never taken (no scans) must not grow without bound.
  if (queue_.size() > 16) {
    queue_.erase(queue_.begin());
    ++stats_.images_no_scan;
  }
}

std::optional<VisualFrame> VisualTracker::takeFrame(TimeNs t0, TimeNs t1) {
  std::optional<VisualFrame> out;
  std::size_t k = 0;
  for (; k < queue_.size() && queue_[k].t_imu <= t1; ++k) {
    if (queue_[k].t_imu <= t0) {
      ++stats_.images_no_scan;
      continue;
    }
    if (out) ++stats_.images_no_scan;  // two images in one scan: the later one is used
    out = std::move(queue_[k]);
  }
  queue_.erase(queue_.begin(), queue_.begin() + static_cast<std::ptrdiff_t>(k));
  return out;
}

void VisualTracker::track(const VisualFrame& frame, const std::vector<std::size_t>& idx, std::vector<cv::Point2f> p1,
                          std::vector<cv::Point3d>& X, std::vector<cv::Point2d>& x) const {
  // Pyramidal Lucas-Kanade from the anchor image into this one, from the initial flow p1, and
  // back (forward-backward check).
  X.clear();
  x.clear();
  std::vector<cv::Point2f> p0;
  p0.reserve(idx.size());
  for (std::size_t i : idx) p0.emplace_back(static_cast<float>(anchor_->px[i].x()), static_cast<float>(anchor_->px[i].y()));
  if (static_cast<int>(p0.size()) < o_.visual_min_inliers) return;
  const cv::Size win(o_.visual_window_px, o_.visual_window_px);
  const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
  std::vector<uchar> st1, st2;
  std::vector<float> err;
  cv::calcOpticalFlowPyrLK(anchor_->grey, frame.grey, p0, p1, st1, err, win, o_.visual_pyramid_levels, term,
                           cv::OPTFLOW_USE_INITIAL_FLOW);
  std::vector<cv::Point2f> back = p0;
  cv::calcOpticalFlowPyrLK(frame.grey, anchor_->grey, p1, back, st2, err, win, o_.visual_pyramid_levels, term,
                           cv::OPTFLOW_USE_INITIAL_FLOW);
  const double fb2 = o_.visual_fb_max_px * o_.visual_fb_max_px;
  for (std::size_t k = 0; k < p0.size(); ++k) {
    if (!st1[k] || !st2[k]) continue;
    const double dx = back[k].x - p0[k].x, dy = back[k].y - p0[k].y;
    if (dx * dx + dy * dy > fb2) continue;
    const Vec2 q(p1[k].x, p1[k].y);
    if (!reduced_.inImage(q, 1.0)) continue;
    const auto u = reduced_.undistort(Vec2((q.x() - reduced_.cx) / reduced_.fx, (q.y() - reduced_.cy) / reduced_.fy));
    if (!u) continue;
    const Vec3& P = anchor_->p_world[idx[k]];
    X.emplace_back(P.x(), P.y(), P.z());
    x.emplace_back(u->x(), u->y());
  }
}

bool VisualTracker::solvePose(const std::vector<cv::Point3d>& X, const std::vector<cv::Point2d>& x, const Pose& T_cw,
                              std::vector<int>& inliers) const {
  inliers.clear();
  if (static_cast<int>(X.size()) < o_.visual_min_inliers) return false;
  // PnP-RANSAC in normalised coordinates, started from the predicted pose.
  cv::Mat rvec, tvec;
  {
    const Mat3 R = T_cw.rotation();
    cv::Mat Rm(3, 3, CV_64F);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) Rm.at<double>(r, c) = R(r, c);
    cv::Rodrigues(Rm, rvec);
    tvec = (cv::Mat_<double>(3, 1) << T_cw.translation().x(), T_cw.translation().y(), T_cw.translation().z());
  }
  const double f = featureFocal();
  const bool ok = cv::solvePnPRansac(X, x, cv::Mat::eye(3, 3, CV_64F), cv::noArray(), rvec, tvec, true, 200,
                                     static_cast<float>(o_.visual_ransac_px / f), 0.999, inliers, cv::SOLVEPNP_ITERATIVE);
  if (!ok || static_cast<int>(inliers.size()) < o_.visual_min_inliers) return false;
  // The RANSAC pose must agree with the prediction in rotation (the IMU's rotation is good over a
  // second): a pose far off means tracks on a repeated pattern.
  cv::Mat Rm;
  cv::Rodrigues(rvec, Rm);
  Mat3 R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = Rm.at<double>(r, c);
  return logSO3(R * T_cw.rotation().transpose()).norm() <= o_.visual_max_rotation_deg * kDegToRad;
}

std::vector<VisualObservation> VisualTracker::match(const VisualFrame& frame, const Pose& T_world_camera) {
  std::vector<VisualObservation> obs;
  if (!anchor_ || anchor_->p_world.size() < static_cast<std::size_t>(o_.visual_min_inliers) || frame.grey.empty())
    return obs;
  // First from where the predicted pose puts the anchor's points.
  const Pose T_cw = T_world_camera.inverse();
  std::vector<cv::Point2f> p1;
  std::vector<std::size_t> idx;
  for (std::size_t i = 0; i < anchor_->p_world.size(); ++i) {
    const auto q = reduced_.project(T_cw * anchor_->p_world[i], 0.05);
    if (!q || !reduced_.inImage(*q, 2.0)) continue;
    p1.emplace_back(static_cast<float>(q->x()), static_cast<float>(q->y()));
    idx.push_back(i);
  }
  std::vector<cv::Point3d> X;
  std::vector<cv::Point2d> x;
  std::vector<int> inliers;
  track(frame, idx, p1, X, x);
  bool ok = solvePose(X, x, T_cw, inliers);
  // A weak set (most tracks rejected by RANSAC) from a prediction that is off by more than the
  // pyramid reaches can still pass: corners that slid onto look-alike texture agree on a wrong
  // translation (a tunnel at 1 Hz camera rate: 17-35 inliers of 60-140 tracks).
  const bool weak =
      !ok || static_cast<double>(inliers.size()) < o_.visual_weak_inlier_share * static_cast<double>(X.size());
  if (weak && o_.visual_global_shift_fallback) {
    // Try again from the whole image's shift (phase correlation of the two feature images,
    // high-passed by default): after a moving start the velocity is unknown, and in a tunnel
    // nothing else corrects it. The set with more inliers wins.
    cv::Mat a, b;
    anchor_->grey.convertTo(a, CV_32F);
    frame.grey.convertTo(b, CV_32F);
    const cv::Point2d shift = cv::phaseCorrelate(a, b);
    std::vector<cv::Point2f> q1;
    std::vector<std::size_t> qidx;
    for (std::size_t i = 0; i < anchor_->px.size(); ++i) {
      const Vec2 q(anchor_->px[i].x() + shift.x, anchor_->px[i].y() + shift.y);
      if (!reduced_.inImage(q, 2.0)) continue;
      q1.emplace_back(static_cast<float>(q.x()), static_cast<float>(q.y()));
      qidx.push_back(i);
    }
    ++stats_.shift_fallbacks;
    std::vector<cv::Point3d> X2;
    std::vector<cv::Point2d> x2;
    std::vector<int> inliers2;
    track(frame, qidx, q1, X2, x2);
    if (solvePose(X2, x2, T_cw, inliers2) && (!ok || inliers2.size() > inliers.size())) {
      ok = true;
      X = std::move(X2);
      x = std::move(x2);
      inliers = std::move(inliers2);
    }
  }
  if (!ok) return obs;
  obs.reserve(inliers.size());
  for (int i : inliers) obs.push_back({Vec3(X[i].x, X[i].y, X[i].z), Vec2(x[i].x, x[i].y)});
  ++stats_.matched_images;
  inlier_sum_ += static_cast<double>(inliers.size());
  stats_.mean_inliers = inlier_sum_ / static_cast<double>(stats_.matched_images);
  return obs;
}

void VisualTracker::anchor(VisualFrame frame, const Pose& T_world_camera, const std::vector<Vec3>& points_camera,
                           const std::function<std::vector<Vec3>()>& map_points_camera) {
  // Corners to track (Shi-Tomasi on the reduced image, spread by a minimum distance).
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(frame.grey, corners, o_.visual_max_features, 0.001, o_.visual_window_px / 2.0);
  std::vector<Vec2> px, xn;
  for (const auto& c : corners) {
    const Vec2 p(c.x, c.y);
    const auto u = reduced_.undistort(Vec2((p.x() - reduced_.cx) / reduced_.fx, (p.y() - reduced_.cy) / reduced_.fy));
    if (!u) continue;
    px.push_back(p);
    xn.push_back(*u);
  }
  std::vector<Vec3> pc =
      depthFromPoints(px, xn, reduced_, points_camera, o_.visual_depth_radius_px, 6, o_.visual_depth_max_rms_m);
  const auto depth_count = [&] {
    return static_cast<int>(std::count_if(pc.begin(), pc.end(), [](const Vec3& p) { return p.allFinite(); }));
  };
  const int with_depth = depth_count();
  const std::vector<Vec3> map_pc = o_.visual_map_depth && with_depth < o_.visual_map_depth_below_points && map_points_camera
                                        ? map_points_camera()
                                        : std::vector<Vec3>{};
  if (!map_pc.empty()) {
    std::vector<Vec2> mpx, mxn;
    std::vector<std::size_t> which;
    for (std::size_t i = 0; i < pc.size(); ++i) {
      if (pc[i].allFinite()) continue;
      mpx.push_back(px[i]);
      mxn.push_back(xn[i]);
      which.push_back(i);
    }
    const std::vector<Vec3> pm = depthFromPoints(mpx, mxn, reduced_, map_pc, o_.visual_map_depth_radius_px, 6,
                                                 o_.visual_depth_max_rms_m, o_.visual_map_front_layer_m);
    std::size_t filled = 0;
    for (std::size_t k = 0; k < pm.size(); ++k)
      if (pm[k].allFinite()) {
        pc[which[k]] = pm[k];
        ++filled;
      }
    if (filled > 0) ++stats_.map_depth_images;
    stats_.map_depth_points += filled;
  }
  if (o_.visual_surface_depth && !map_pc.empty() && depth_count() < o_.visual_min_inliers) {
    // The map has no points in the image either: interpolate across the blind spot.
    std::vector<Vec2> sxn;
    std::vector<std::size_t> which;
    for (std::size_t i = 0; i < pc.size(); ++i)
      if (!pc[i].allFinite()) {
        sxn.push_back(xn[i]);
        which.push_back(i);
      }
    const std::vector<Vec3> ps = depthFromSurface(sxn, map_pc, o_.visual_surface_radius_m, o_.visual_map_front_layer_m,
                                                  o_.visual_depth_max_rms_m);
    std::size_t filled = 0;
    for (std::size_t k = 0; k < ps.size(); ++k)
      if (ps[k].allFinite()) {
        pc[which[k]] = ps[k];
        ++filled;
      }
    if (filled >= static_cast<std::size_t>(o_.visual_min_inliers)) ++stats_.surface_depth_images;
    stats_.surface_depth_points += filled;
  }
  frame.px.clear();
  frame.p_world.clear();
  for (std::size_t i = 0; i < pc.size(); ++i) {
    if (!pc[i].allFinite()) continue;
    frame.px.push_back(px[i]);
    frame.p_world.push_back(T_world_camera * pc[i]);
  }
  const bool enough = frame.p_world.size() >= static_cast<std::size_t>(o_.visual_min_inliers);
  const bool stale = !anchor_ || toSeconds(frame.t_imu - anchor_->t_imu) > o_.visual_max_anchor_age_s;
  if (enough) ++stats_.anchored_images;
  if (enough || stale) anchor_ = std::move(frame);
}

std::vector<Vec3> depthFromPoints(const std::vector<Vec2>& px, const std::vector<Vec2>& xn, const CameraModel& cam,
                                  const std::vector<Vec3>& points_camera, double radius_px, int min_points,
                                  double max_rms_m, double front_layer_m) {
  std::vector<Vec3> out(px.size(), Vec3::Constant(kNaN));
  if (px.empty() || points_camera.empty() || radius_px <= 0) return out;
  // Grid of the projected points, cell = radius.
  const double cell = radius_px;
  const int gw = static_cast<int>(std::ceil(cam.width / cell)) + 1, gh = static_cast<int>(std::ceil(cam.height / cell)) + 1;
  std::vector<std::vector<int>> grid(static_cast<std::size_t>(gw * gh));
  std::vector<Vec2> proj(points_camera.size());
  for (std::size_t i = 0; i < points_camera.size(); ++i) {
    const auto p = cam.project(points_camera[i], 0.05);
    if (!p || !cam.inImage(*p, -radius_px)) continue;
    proj[i] = *p;
    const int gx = std::clamp(static_cast<int>(std::floor(p->x() / cell)), 0, gw - 1);
    const int gy = std::clamp(static_cast<int>(std::floor(p->y() / cell)), 0, gh - 1);
    grid[static_cast<std::size_t>(gy * gw + gx)].push_back(static_cast<int>(i));
  }
  const double r2 = radius_px * radius_px;
  std::vector<int> near;
  for (std::size_t k = 0; k < px.size(); ++k) {
    const int gx = static_cast<int>(std::floor(px[k].x() / cell)), gy = static_cast<int>(std::floor(px[k].y() / cell));
    near.clear();
    for (int y = gy - 1; y <= gy + 1; ++y)
      for (int x = gx - 1; x <= gx + 1; ++x) {
        if (x < 0 || y < 0 || x >= gw || y >= gh) continue;
        for (int i : grid[static_cast<std::size_t>(y * gw + x)])
          if ((proj[static_cast<std::size_t>(i)] - px[k]).squaredNorm() <= r2) near.push_back(i);
      }
    if (static_cast<int>(near.size()) < min_points) continue;
    if (std::isfinite(front_layer_m)) {  // the visible surface: points near the nearest depth
      double zmin = std::numeric_limits<double>::infinity();
      for (int i : near) zmin = std::min(zmin, points_camera[static_cast<std::size_t>(i)].z());
      near.erase(std::remove_if(near.begin(), near.end(),
                                [&](int i) { return points_camera[static_cast<std::size_t>(i)].z() > zmin + front_layer_m; }),
                 near.end());
      if (static_cast<int>(near.size()) < min_points) continue;
    }
    // Plane through the neighbours (PCA); it must span 2D (not one LiDAR ring) and be flat.
    Vec3 c = Vec3::Zero();
    for (int i : near) c += points_camera[static_cast<std::size_t>(i)];
    c /= static_cast<double>(near.size());
    Mat3 C = Mat3::Zero();
    for (int i : near) {
      const Vec3 d = points_camera[static_cast<std::size_t>(i)] - c;
      C.noalias() += d * d.transpose();
    }
    C /= static_cast<double>(near.size());
    Eigen::SelfAdjointEigenSolver<Mat3> es(C);
    const Vec3 ev = es.eigenvalues();  // ascending
    if (std::sqrt(std::max(0.0, ev(0))) > max_rms_m) continue;
    if (std::sqrt(std::max(0.0, ev(1))) < 3.0 * std::sqrt(std::max(0.0, ev(0))) + 1e-4) continue;  // a line
    const Vec3 n = es.eigenvectors().col(0);
    const Vec3 ray(xn[k].x(), xn[k].y(), 1.0);
    const double den = n.dot(ray);
    if (std::abs(den) < 0.2 * ray.norm()) continue;  // grazing: depth too uncertain
    const double z = n.dot(c) / den;
    if (!(z > 0.05)) continue;
    out[k] = ray * z;
  }
  return out;
}

std::vector<Vec3> depthFromSurface(const std::vector<Vec2>& xn, const std::vector<Vec3>& points_camera,
                                   double radius_m, double front_layer_m, double max_rms_m) {
  std::vector<Vec3> out(xn.size(), Vec3::Constant(kNaN));
  if (xn.empty() || points_camera.empty() || !(radius_m > 0)) return out;
  // Candidates across the optical axis, binned by sector (8) and ring (10 cm) around it; per bin
  // the nearest layer only (the far side of a tunnel lies behind the same directions).
  constexpr int kSectors = 8;
  constexpr double kRing = 0.1;
  const int rings = static_cast<int>(std::ceil(radius_m / kRing));
  const auto bin = [&](const Vec3& p) {
    const double a = std::atan2(p.y(), p.x()) + kPi;  // [0, 2 pi]
    const int s = std::min(kSectors - 1, static_cast<int>(a / (2 * kPi) * kSectors));
    const int r = std::min(rings - 1, static_cast<int>(std::hypot(p.x(), p.y()) / kRing));
    return r * kSectors + s;
  };
  std::vector<double> zmin(static_cast<std::size_t>(rings * kSectors), std::numeric_limits<double>::infinity());
  std::vector<std::pair<const Vec3*, int>> cand;  // point, bin
  for (const Vec3& p : points_camera) {
    if (!(p.z() > 0.05) || std::hypot(p.x(), p.y()) > radius_m) continue;
    cand.emplace_back(&p, bin(p));
    auto& z = zmin[static_cast<std::size_t>(cand.back().second)];
    z = std::min(z, p.z());
  }
  std::vector<const Vec3*> pts;
  std::array<int, kSectors> per_sector{};
  for (const auto& [p, b] : cand)
    if (p->z() <= zmin[static_cast<std::size_t>(b)] + front_layer_m) {
      pts.push_back(p);
      ++per_sector[static_cast<std::size_t>(b % kSectors)];
    }
  // The points must bracket the axis (two opposite sectors; a spinning LiDAR's band maps only
  // the sides of a blind spot), and each ray must meet the surface within their extent.
  constexpr int kMinPerSector = 3;
  bool bracketed = false;
  for (int s = 0; s < kSectors / 2; ++s)
    bracketed |= per_sector[static_cast<std::size_t>(s)] >= kMinPerSector &&
                 per_sector[static_cast<std::size_t>(s + kSectors / 2)] >= kMinPerSector;
  if (!bracketed) return out;
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const Vec3* p : pts) {
    lo = lo.cwiseMin(p->head<2>());
    hi = hi.cwiseMax(p->head<2>());
  }
  // z = c0 + c1 x + c2 y + c3 x^2 + c4 x y + c5 y^2 (least squares; twice more without the points
  // beyond 3 RMS).
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  const auto basis = [](double x, double y) {
    Vec6 b;
    b << 1, x, y, x * x, x * y, y * y;
    return b;
  };
  std::vector<char> keep(pts.size(), 1);
  std::vector<double> residual(pts.size(), 0.0);
  Vec6 c = Vec6::Zero();
  double rms = 0;
  for (int round = 0; round < 3; ++round) {
    Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
    Vec6 rhs = Vec6::Zero();
    std::size_t n = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      if (!keep[i]) continue;
      const Vec6 b = basis(pts[i]->x(), pts[i]->y());
      A.noalias() += b * b.transpose();
      rhs += b * pts[i]->z();
      ++n;
    }
    if (n < 12) return out;
    Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(A);
    if (ldlt.info() != Eigen::Success || ldlt.rcond() < 1e-12) return out;
    c = ldlt.solve(rhs);
    double ss = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      residual[i] = pts[i]->z() - basis(pts[i]->x(), pts[i]->y()).dot(c);
      if (keep[i]) ss += residual[i] * residual[i];
    }
    rms = std::sqrt(ss / static_cast<double>(n));
    const double cut = std::max(3.0 * rms, 0.002);
    for (std::size_t i = 0; i < pts.size(); ++i) keep[i] = std::abs(residual[i]) <= cut;
  }
  if (!(rms <= max_rms_m)) return out;
  // Each ray z (xn, 1) meets the surface where z = f(z xn): fixed-point iteration from the axis.
  for (std::size_t k = 0; k < xn.size(); ++k) {
    double z = c(0);
    bool converged = false;
    for (int it = 0; it < 30 && z > 0.05; ++it) {
      const double zn = basis(z * xn[k].x(), z * xn[k].y()).dot(c);
      converged = std::abs(zn - z) < 1e-7;
      z = zn;
      if (converged) break;
    }
    if (!converged || !(z > 0.05)) continue;
    const double x = z * xn[k].x(), y = z * xn[k].y();
    if (x < lo.x() || x > hi.x() || y < lo.y() || y > hi.y()) continue;
    // Surface normal (-dz/dx, -dz/dy, 1): not grazing.
    const Vec3 n(-(c(1) + 2 * c(3) * x + c(4) * y), -(c(2) + c(4) * x + 2 * c(5) * y), 1.0);
    const Vec3 ray(xn[k].x(), xn[k].y(), 1.0);
    if (std::abs(n.dot(ray)) < 0.2 * n.norm() * ray.norm()) continue;
    out[k] = ray * z;
  }
  return out;
}

}  // namespace crackscan::lio
