#include "seg/shape_filter.h"

#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace crackscan::seg {

void ShapeFilterOptions::check() const {
  auto require = [](bool ok, const char* name, double v) {
    if (!ok)
      throw std::invalid_argument(std::string("ShapeFilterOptions.") + name + " invalid: " + std::to_string(v));
  };
  require(min_length_fraction >= 0 && min_length_fraction <= 1, "min_length_fraction", min_length_fraction);
  require(min_length_px >= 8, "min_length_px", min_length_px);
  require(max_deviation_px > 0, "max_deviation_px", max_deviation_px);
  require(component_fraction > 0 && component_fraction <= 1, "component_fraction", component_fraction);
  require(min_piece_px >= 0, "min_piece_px", min_piece_px);
  require(angle_step_deg > 0 && angle_step_deg <= 5, "angle_step_deg", angle_step_deg);
  require(max_lines >= 1, "max_lines", max_lines);
  require(max_half_width_px > 0, "max_half_width_px", max_half_width_px);
  require(min_elongation >= 0, "min_elongation", min_elongation);
}

namespace {

struct Line {
  cv::Point2d point, normal;  ///< the line: (x - point) . normal = 0
  double distance(const cv::Point& p) const {
    return std::abs((p.x - point.x) * normal.x + (p.y - point.y) * normal.y);
  }
};

/// Total least squares through the points (principal axis).
Line fitLine(const std::vector<cv::Point>& pts) {
  cv::Vec4f f;
  cv::fitLine(pts, f, cv::DIST_L2, 0, 0.01, 0.01);
  return {{f[2], f[3]}, {-f[1], f[0]}};
}

}  // namespace

ShapeFilterOptions scaledShapeFilterOptions(ShapeFilterOptions opt, double factor) {
  if (!(factor > 0) || !std::isfinite(factor))
    throw std::invalid_argument("scaledShapeFilterOptions: factor must be > 0, got " + std::to_string(factor));
  opt.min_length_px *= factor;
  opt.max_deviation_px *= factor;
  opt.min_piece_px *= factor;
  opt.max_half_width_px *= factor;
  return opt;
}

ShapeFilterResult filterCrackShapes(const cv::Mat& mask, const ShapeFilterOptions& opt) {
  opt.check();
  if (mask.empty() || mask.type() != CV_8UC1)
    throw std::invalid_argument("filterCrackShapes: mask must be a non-empty 8-bit single-channel image");
  ShapeFilterResult res;
  const cv::Mat bin = mask > 0;
  res.removed = cv::Mat::zeros(mask.size(), CV_8U);
  res.mask = bin.clone();
  const double min_len =
      std::max(opt.min_length_px, opt.min_length_fraction * std::min(mask.cols, mask.rows));
  if (cv::countNonZero(bin) == 0) return res;

  // Thinning per component inside its bounding box: masks are sparse, and thinning iterates
  // over every pixel of the image it is given.
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(bin, labels, stats, centroids, 8, CV_32S);
  cv::Mat skeleton = cv::Mat::zeros(bin.size(), CV_8U);
  for (int c = 1; c < n; ++c) {
    const cv::Rect box = cv::Rect(stats.at<int>(c, cv::CC_STAT_LEFT) - 1, stats.at<int>(c, cv::CC_STAT_TOP) - 1,
                                  stats.at<int>(c, cv::CC_STAT_WIDTH) + 2, stats.at<int>(c, cv::CC_STAT_HEIGHT) + 2) &
                         cv::Rect(0, 0, bin.cols, bin.rows);
    cv::Mat piece = labels(box) == c, thin;
    cv::ximgproc::thinning(piece, thin, cv::ximgproc::THINNING_GUOHALL);
    skeleton(box) |= thin;
  }
  std::vector<cv::Point> skel_pts;
  cv::findNonZero(skeleton, skel_pts);
  cv::Mat dist;
  cv::distanceTransform(bin, dist, cv::DIST_L2, 3);
  // 90th percentile of the half-width at the given centreline pixels: a crossing crack's blob
  // should not widen a line's band.
  auto halfWidth = [&](const std::vector<cv::Point>& pts) {
    std::vector<float> w;
    for (const auto& p : pts) w.push_back(dist.at<float>(p));
    if (w.empty()) return 0.f;
    auto it = w.begin() + static_cast<std::ptrdiff_t>(0.9 * (w.size() - 1));
    std::nth_element(w.begin(), it, w.end());
    return *it;
  };
  // Hough votes are centreline pixels in a 1 px rho bin; the refit band is wider.
  std::vector<cv::Vec3f> hough;
  if (opt.lines && static_cast<double>(skel_pts.size()) >= min_len)
    cv::HoughLines(skeleton, hough, 1.0, opt.angle_step_deg * CV_PI / 180.0,
                   std::max(8, static_cast<int>(0.6 * min_len)));
  std::vector<Line> lines;
  std::vector<double> band;  // half-width of each line's removal band [px]
  for (const auto& h : hough) {
    if (static_cast<int>(lines.size()) >= opt.max_lines) break;
    const double rho = h[0], theta = h[1];
    Line l{{rho * std::cos(theta), rho * std::sin(theta)}, {std::cos(theta), std::sin(theta)}};
    std::vector<cv::Point> on;
    for (int pass = 0; pass < 2; ++pass) {  // gather, refit, gather again
      on.clear();
      for (const auto& p : skel_pts)
        if (l.distance(p) <= opt.max_deviation_px + (pass == 0 ? 0.5 : 0.0)) on.push_back(p);
      if (on.size() < 2) break;
      l = fitLine(on);
    }
    if (static_cast<double>(on.size()) < min_len) continue;
    const double hw = halfWidth(on);
    if (hw > opt.max_half_width_px) continue;  // a wide crack's smooth centreline, not a joint
    bool duplicate = false;  // HoughLines returns neighbouring bins of one line too
    for (const auto& k : lines)
      if (std::abs(k.normal.dot(l.normal)) > std::cos(2.0 * CV_PI / 180.0) && k.distance(cv::Point(l.point)) < 3.0)
        duplicate = true;
    if (!duplicate) {
      lines.push_back(l);
      band.push_back(hw + opt.max_deviation_px);
    }
  }
  res.lines = static_cast<int>(lines.size());
  if (lines.empty() && !opt.blobs) return res;

  std::vector<int> skel_count(n, 0), on_count(n, 0);
  auto onAnyLine = [&](const cv::Point& p) {
    for (const auto& l : lines)
      if (l.distance(p) <= opt.max_deviation_px) return true;
    return false;
  };
  for (const auto& p : skel_pts) {
    const int c = labels.at<int>(p);
    ++skel_count[c];
    if (onAnyLine(p)) ++on_count[c];
  }
  auto box = [&](int c) {
    return cv::Rect(stats.at<int>(c, cv::CC_STAT_LEFT), stats.at<int>(c, cv::CC_STAT_TOP),
                    stats.at<int>(c, cv::CC_STAT_WIDTH), stats.at<int>(c, cv::CC_STAT_HEIGHT));
  };
  // Each component is visited inside its bounding box only.
  for (int c = 1; c < n; ++c) {
    const cv::Rect b = box(c);
    // Compact blob: centreline length (pixel count) against the largest width (2 x max distance).
    bool whole = false;
    if (opt.blobs) {
      double max_dist = 0;
      cv::minMaxLoc(dist(b), nullptr, &max_dist, nullptr, nullptr, labels(b) == c);
      whole = skel_count[c] < opt.min_elongation * 2.0 * max_dist;
      res.blobs += whole;
    }
    if (!whole && on_count[c] == 0) continue;
    whole = whole || on_count[c] >= opt.component_fraction * skel_count[c];
    const bool band_only = !whole && on_count[c] >= opt.min_piece_px;
    if (!whole && !band_only) continue;
    for (int y = b.y; y < b.y + b.height; ++y)
      for (int x = b.x; x < b.x + b.width; ++x) {
        if (labels.at<int>(y, x) != c) continue;
        bool drop = whole;
        for (std::size_t i = 0; i < lines.size() && !drop; ++i) drop = lines[i].distance({x, y}) <= band[i];
        if (drop) {
          res.removed.at<uchar>(y, x) = 255;
          res.mask.at<uchar>(y, x) = 0;
        }
      }
  }
  return res;
}

}  // namespace crackscan::seg
