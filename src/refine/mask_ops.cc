#include "refine/mask_ops.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <stdexcept>
#include <vector>

namespace crackscan::refine {

cv::Mat toBinary(const cv::Mat& mask) {
  if (mask.empty()) return cv::Mat();
  if (mask.channels() != 1) throw std::invalid_argument("mask must have one channel");
  return mask != 0;
}

cv::Mat crackEdt(const cv::Mat& mask) {
  cv::Mat d;
  if (mask.empty()) return cv::Mat();
  cv::distanceTransform(toBinary(mask), d, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  return d;
}

double maxEdt(const cv::Mat& mask) {
  if (mask.empty() || cv::countNonZero(mask) == 0) return 0;
  double mx = 0;
  cv::minMaxLoc(crackEdt(mask), nullptr, &mx);
  return mx;
}

cv::Mat thin(const cv::Mat& mask) {
  // Zhang & Suen (1984): two sub-iterations deleting boundary pixels with 2..6 neighbours and one
  // 0->1 transition, with the (P2,P4,P6)/(P4,P6,P8) and (P2,P4,P8)/(P2,P6,P8) conditions.
  if (mask.empty()) return cv::Mat();
  // Neighbours P2..P9 clockwise from north: N, NE, E, SE, S, SW, W, NW.
  static constexpr int kDx[8] = {0, 1, 1, 1, 0, -1, -1, -1};
  static constexpr int kDy[8] = {-1, -1, 0, 1, 1, 1, 0, -1};
  // A padded 0/1 copy so neighbour reads never leave the image.
  cv::Mat img;
  cv::copyMakeBorder(toBinary(mask) / 255, img, 1, 1, 1, 1, cv::BORDER_CONSTANT, 0);
  std::vector<cv::Point> fg;  // the pixels still set, in row-major order (the scan order)
  cv::findNonZero(img, fg);
  std::vector<cv::Point> del;
  bool changed = true;
  while (changed) {
    changed = false;
    for (int pass = 0; pass < 2; ++pass) {
      del.clear();
      for (const cv::Point& q : fg) {
        if (!img.at<uchar>(q)) continue;
        int p[8];
        int b = 0, a = 0;
        for (int i = 0; i < 8; ++i) b += p[i] = img.at<uchar>(q.y + kDy[i], q.x + kDx[i]);
        for (int i = 0; i < 8; ++i) a += !p[i] && p[(i + 1) % 8];
        if (b < 2 || b > 6 || a != 1) continue;
        const bool c1 = pass == 0 ? !(p[0] && p[2] && p[4]) : !(p[0] && p[2] && p[6]);
        const bool c2 = pass == 0 ? !(p[2] && p[4] && p[6]) : !(p[0] && p[4] && p[6]);
        if (c1 && c2) del.push_back(q);
      }
      for (const auto& q : del) img.at<uchar>(q) = 0;
      if (!del.empty()) changed = true;
    }
    std::size_t w = 0;
    for (const cv::Point& q : fg)
      if (img.at<uchar>(q)) fg[w++] = q;
    fg.resize(w);
  }
  return img(cv::Rect(1, 1, mask.cols, mask.rows)) * 255;
}

int countHoles(const cv::Mat& mask, double min_area_px) {
  if (mask.empty()) return 0;
  std::vector<std::vector<cv::Point>> contours;
  std::vector<cv::Vec4i> hierarchy;
  cv::Mat m = toBinary(mask).clone();
  cv::findContours(m, contours, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_NONE);
  int holes = 0;
  for (size_t i = 0; i < contours.size(); ++i) {
    if (hierarchy[i][3] < 0) continue;  // outer boundary
    if (min_area_px > 0) {
      // The hole's contour runs on the crack pixels around it: count the background inside.
      const cv::Rect box = cv::boundingRect(contours[i]);
      cv::Mat inside = cv::Mat::zeros(box.size(), CV_8U);
      cv::drawContours(inside, contours, static_cast<int>(i), cv::Scalar(255), cv::FILLED, cv::LINE_8,
                       cv::noArray(), 0, -box.tl());
      if (cv::countNonZero(inside & (m(box) == 0)) < min_area_px) continue;
    }
    ++holes;
  }
  return holes;
}

cv::Mat fillSmallHoles(const cv::Mat& mask, double max_area_px) {
  cv::Mat m = toBinary(mask);
  if (m.empty() || max_area_px <= 0) return m;
  std::vector<std::vector<cv::Point>> contours;
  std::vector<cv::Vec4i> hierarchy;
  cv::findContours(m.clone(), contours, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_NONE);
  cv::Mat out = m.clone();
  for (size_t i = 0; i < contours.size(); ++i) {
    if (hierarchy[i][3] < 0) continue;
    const cv::Rect box = cv::boundingRect(contours[i]);
    cv::Mat inside = cv::Mat::zeros(box.size(), CV_8U);
    cv::drawContours(inside, contours, static_cast<int>(i), cv::Scalar(255), cv::FILLED, cv::LINE_8,
                     cv::noArray(), 0, -box.tl());
    const cv::Mat hole = inside & (m(box) == 0);
    if (cv::countNonZero(hole) <= max_area_px) out(box).setTo(255, hole);
  }
  return out;
}

int countComponents(const cv::Mat& mask) {
  if (mask.empty()) return 0;
  cv::Mat labels;
  return cv::connectedComponents(toBinary(mask), labels, 8, CV_32S) - 1;
}

Fragmentation fragmentation(const cv::Mat& pred, const cv::Mat& truth) {
  Fragmentation f;
  if (truth.empty()) return f;
  if (pred.size() != truth.size()) throw std::invalid_argument("fragmentation: masks differ in size");
  cv::Mat lt, lp;
  const int nt = cv::connectedComponents(toBinary(truth), lt, 8, CV_32S);
  cv::connectedComponents(toBinary(pred), lp, 8, CV_32S);
  f.truth_cracks = nt - 1;
  std::vector<std::vector<int>> touching(nt);  // predicted labels per truth label
  for (int y = 0; y < lt.rows; ++y) {
    const int* a = lt.ptr<int>(y);
    const int* b = lp.ptr<int>(y);
    for (int x = 0; x < lt.cols; ++x)
      if (a[x] && b[x]) touching[a[x]].push_back(b[x]);
  }
  for (int t = 1; t < nt; ++t) {
    auto& v = touching[t];
    if (v.empty()) continue;
    std::sort(v.begin(), v.end());
    ++f.cracks_hit;
    f.fragments += static_cast<int>(std::unique(v.begin(), v.end()) - v.begin());
  }
  return f;
}

}  // namespace crackscan::refine
