#include "refine/ridge_tracking.h"

#include <Eigen/Geometry>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/pose.h"

namespace crackscan::refine {
namespace {

constexpr double kDeg = M_PI / 180.0;

Vec2 rotated(const Vec2& a, double rad) { return Eigen::Rotation2Dd(rad) * a; }

/// Bilinear grey value of an 8-bit image (clamped to the image).
float sample(const cv::Mat& g, const Vec2& p) {
  const double x = std::clamp(p.x(), 0.0, g.cols - 1.001), y = std::clamp(p.y(), 0.0, g.rows - 1.001);
  const int ix = static_cast<int>(x), iy = static_cast<int>(y);
  const float fx = static_cast<float>(x - ix), fy = static_cast<float>(y - iy);
  const std::uint8_t* r0 = g.ptr<std::uint8_t>(iy) + ix;
  const std::uint8_t* r1 = g.ptr<std::uint8_t>(iy + 1) + ix;
  return (1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]);
}

/// Mean and unit principal axis of the points within `radius` of `centre`.
void principalAxis(const std::vector<Vec2>& pts, const Vec2& centre, double radius, Vec2& mean, Vec2& axis) {
  mean.setZero();
  double n = 0;
  for (const Vec2& p : pts)
    if ((p - centre).norm() <= radius) mean = mean + p, ++n;
  mean /= std::max(1.0, n);
  double sxx = 0, sxy = 0, syy = 0;
  for (const Vec2& p : pts)
    if ((p - centre).norm() <= radius) {
      const Vec2 d = p - mean;
      sxx += d.x() * d.x(), sxy += d.x() * d.y(), syy += d.y() * d.y();
    }
  const double ang = 0.5 * std::atan2(2 * sxy, sxx - syy);
  axis = Vec2(std::cos(ang), std::sin(ang));
}

/// Ridge contrast at p across direction d: (darker side's background - centre) / background;
/// negative when one side is not brighter than the centre (an edge, not a line).
double contrastAt(const cv::Mat& g, const Vec2& p, const Vec2& d, double side) {
  const Vec2 n(-d.y(), d.x());
  const double c = sample(g, p);
  const double l = 0.5 * (sample(g, p + side * n) + sample(g, p + (side + 1) * n));
  const double r = 0.5 * (sample(g, p - side * n) + sample(g, p - (side + 1) * n));
  const double b = std::min(l, r);
  return b > 1e-3 ? (b - c) / b : -1.0;
}

}  // namespace

void RidgeTrackOptions::check() const {
  auto bad = [](const std::string& f, const std::string& why) {
    throw std::invalid_argument("RidgeTrackOptions." + f + ": " + why);
  };
  if (!(smoothing_px >= 0)) bad("smoothing_px", "must be >= 0");
  if (!(step_px > 0)) bad("step_px", "must be > 0");
  if (!(max_turn_deg >= 0 && max_turn_deg < 90)) bad("max_turn_deg", "must be in [0, 90)");
  if (!(side_px >= 1)) bad("side_px", "must be >= 1");
  if (!(min_contrast > 0)) bad("min_contrast", "must be > 0");
  if (window < 1) bad("window", "must be >= 1");
  if (max_misses < 0) bad("max_misses", "must be >= 0");
  if (!(max_length_px > 0)) bad("max_length_px", "must be > 0");
  if (!(end_window_px >= 2)) bad("end_window_px", "must be >= 2");
  if (min_component_px < 2) bad("min_component_px", "must be >= 2");
  if (line_width_px < 1) bad("line_width_px", "must be >= 1");
}

RidgeTrackResult extendAlongRidges(const cv::Mat& mask, const cv::Mat& image, const RidgeTrackOptions& opt) {
  opt.check();
  if (mask.empty() || image.empty()) throw std::invalid_argument("extendAlongRidges: empty mask or image");
  if (mask.size() != image.size())
    throw std::invalid_argument("extendAlongRidges: mask " + std::to_string(mask.cols) + "x" +
                                std::to_string(mask.rows) + " but image " + std::to_string(image.cols) + "x" +
                                std::to_string(image.rows));
  if (mask.type() != CV_8UC1 || image.depth() != CV_8U)
    throw std::invalid_argument("extendAlongRidges: need an 8-bit one-channel mask and an 8-bit image");
  RidgeTrackResult res;
  res.added = cv::Mat::zeros(mask.size(), CV_8U);
  const cv::Mat on = mask > 0;
  // Components are labelled inside the mask's bounding box only (a sparse mask in a 12 MP frame).
  const cv::Rect box = cv::boundingRect(on);
  if (box.area() == 0) return res;
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(on(box), labels, stats, centroids, 8, CV_32S);
  if (n <= 1) return res;
  auto labelAt = [&](const Vec2& p) {
    const int x = static_cast<int>(std::lround(p.x())) - box.x, y = static_cast<int>(std::lround(p.y())) - box.y;
    return x < 0 || y < 0 || x >= box.width || y >= box.height ? 0 : labels.at<int>(y, x);
  };
  // 8-bit grey, smoothed: float copies of a 12 MP frame cost more than the tracking.
  cv::Mat grey;
  if (image.channels() == 3)
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else
    grey = image.clone();
  if (opt.smoothing_px > 0) cv::GaussianBlur(grey, grey, cv::Size(), opt.smoothing_px, opt.smoothing_px);

  // Pixels of each component.
  std::vector<std::vector<Vec2>> pixels(static_cast<std::size_t>(n));
  for (int y = 0; y < labels.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    for (int x = 0; x < labels.cols; ++x)
      if (l[x] > 0)
        pixels[static_cast<std::size_t>(l[x])].emplace_back(x + box.x, y + box.y);
  }
  const double margin = opt.side_px + 2;
  const int turns = static_cast<int>(std::floor(opt.max_turn_deg / 5.0));
  for (int c = 1; c < n; ++c) {
    const auto& px = pixels[static_cast<std::size_t>(c)];
    if (static_cast<int>(px.size()) < opt.min_component_px) continue;
    // Principal axis of the component; its two extreme pixels along it are the ends.
    Vec2 mean, axis;
    principalAxis(px, px.front(), std::numeric_limits<double>::infinity(), mean, axis);
    std::size_t lo = 0, hi = 0;
    for (std::size_t i = 0; i < px.size(); ++i) {
      if ((px[i] - mean).dot(axis) < (px[lo] - mean).dot(axis)) lo = i;
      if ((px[i] - mean).dot(axis) > (px[hi] - mean).dot(axis)) hi = i;
    }
    for (const std::size_t e : {lo, hi}) {
      ++res.ends;
      const Vec2 end = px[e];
      // Local direction: principal axis of the pixels near the end, pointing out of the mask.
      Vec2 lm, dir;
      principalAxis(px, end, opt.end_window_px, lm, dir);
      const Vec2 out = end - lm;
      if (dir.dot(out.norm() > 1 ? out : (e == hi ? axis : Vec2(-axis))) < 0) dir = -1.0 * dir;

      // Track: the darkest ridge point a step ahead within the allowed turn, re-centred across.
      std::vector<Vec2> track{end};
      std::vector<double> recent;
      Vec2 p = end;
      std::size_t accepted = 1;  // track[0 .. accepted) is kept
      int misses = 0;
      double length = 0;
      while (length < opt.max_length_px) {
        double best_c = -1e9;
        Vec2 best_q = p, best_d = dir;
        for (int t = -turns; t <= turns; ++t) {
          const Vec2 d = rotated(dir, t * 5.0 * kDeg);
          const Vec2 nrm(-d.y(), d.x());
          Vec2 q = p + opt.step_px * d;
          // Re-centre on the darkest point within +-1 px across the track.
          double darkest = 1e9;
          Vec2 qc = q;
          for (double o = -1.0; o <= 1.0; o += 0.5) {
            const Vec2 s = q + o * nrm;
            const double v = sample(grey, s);
            if (v < darkest) darkest = v, qc = s;
          }
          const double c = contrastAt(grey, qc, d, opt.side_px) - 0.001 * std::abs(t);  // prefer straight
          if (c > best_c) best_c = c, best_q = qc, best_d = (qc - p).normalized();
        }
        if (best_q.x() < margin || best_q.y() < margin || best_q.x() > grey.cols - 1 - margin ||
            best_q.y() > grey.rows - 1 - margin)
          break;
        recent.push_back(best_c);
        if (static_cast<int>(recent.size()) > opt.window) recent.erase(recent.begin());
        double mean_c = 0;
        for (double v : recent) mean_c += v;
        mean_c /= static_cast<double>(recent.size());
        const bool strong = best_c >= 0.5 * opt.min_contrast && mean_c >= opt.min_contrast;
        length += (best_q - p).norm();
        p = best_q;
        dir = (0.7 * dir + 0.3 * best_d).normalized();
        // Back into its own component: the track turned round; stop before it.
        const int lab = labelAt(p);
        if (lab == c) break;
        track.push_back(p);
        if (strong) {
          accepted = track.size();
          misses = 0;
        } else if (++misses > opt.max_misses) {
          break;
        }
        if (lab > 0) break;  // reached another part of the mask: the gap is bridged
      }
      if (accepted < 3) continue;  // nothing beyond the end itself
      double kept = 0;
      for (std::size_t i = 1; i < accepted; ++i) {
        cv::line(res.added, cv::Point(static_cast<int>(std::lround(track[i - 1].x())), static_cast<int>(std::lround(track[i - 1].y()))),
                 cv::Point(static_cast<int>(std::lround(track[i].x())), static_cast<int>(std::lround(track[i].y()))),
                 cv::Scalar(255), opt.line_width_px, cv::LINE_8);
        kept += (track[i] - track[i - 1]).norm();
      }
      ++res.extended;
      res.length_px += kept;
    }
  }
  res.added.setTo(0, on);
  return res;
}

}  // namespace crackscan::refine
