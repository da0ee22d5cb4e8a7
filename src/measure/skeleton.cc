#include "measure/skeleton.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

#include "refine/mask_ops.h"

namespace crackscan::measure {
namespace {

// Neighbours in the order P2..P9 of Zhang & Suen (1984): N, NE, E, SE, S, SW, W, NW.
constexpr std::array<int, 8> kDx{0, 1, 1, 1, 0, -1, -1, -1};
constexpr std::array<int, 8> kDy{-1, -1, 0, 1, 1, 1, 0, -1};

}  // namespace

cv::Mat skeletonize(const cv::Mat& mask) {
  if (mask.empty()) return cv::Mat();
  if (mask.type() != CV_8UC1) throw std::invalid_argument("skeletonize: mask must be 8UC1");
  return refine::thin(mask);
}

std::vector<SkeletonPiece> traceSkeleton(const cv::Mat& skeleton, int min_pixels) {
  std::vector<SkeletonPiece> out;
  if (skeleton.empty()) return out;
  if (skeleton.type() != CV_8UC1) throw std::invalid_argument("traceSkeleton: skeleton must be 8UC1");
  cv::Mat sk;
  cv::copyMakeBorder(skeleton > 0, sk, 1, 1, 1, 1, cv::BORDER_CONSTANT, 0);
  std::vector<cv::Point> pts;
  cv::findNonZero(sk, pts);
  // Crossing number (0 -> 1 transitions around the 8-neighbourhood): 1 = end point, >= 3 = junction.
  // Unlike the neighbour count it does not see junctions in the staircases of 8-connected lines.
  cv::Mat deg = cv::Mat::zeros(sk.size(), CV_8UC1);
  for (const cv::Point& p : pts) {
    std::array<int, 8> v;
    int n = 0;
    for (int k = 0; k < 8; ++k) n += v[k] = sk.at<std::uint8_t>(p.y + kDy[k], p.x + kDx[k]) > 0;
    int t = 0;
    for (int k = 0; k < 8; ++k) t += (v[k] == 0 && v[(k + 1) % 8] == 1);
    deg.at<std::uint8_t>(p) = static_cast<std::uint8_t>(n == 0 ? 0 : t);
  }
  cv::Mat visited = cv::Mat::zeros(sk.size(), CV_8UC1);
  auto isJunction = [&](const cv::Point& p) { return deg.at<std::uint8_t>(p) >= 3; };
  // Walk from `start` (already in the piece) along unvisited non-junction pixels.
  auto walk = [&](SkeletonPiece& piece, cv::Point cur) {
    for (;;) {
      cv::Point next(-1, -1);
      cv::Point junction(-1, -1);
      for (int pass = 0; pass < 2 && next.x < 0; ++pass)
        for (int k = pass; k < 8; k += 2) {  // 4-neighbours first, then diagonals
          const cv::Point q(cur.x + kDx[k], cur.y + kDy[k]);
          if (!sk.at<std::uint8_t>(q) || visited.at<std::uint8_t>(q)) continue;
          if (isJunction(q)) {
            if (junction.x < 0) junction = q;
            continue;
          }
          next = q;
          break;
        }
      if (next.x < 0) {
        if (junction.x >= 0 && piece.pixels.size() > 0 && !(junction == piece.pixels.front()))
          piece.pixels.push_back(junction);  // end on the junction (not marked: other branches use it)
        return;
      }
      visited.at<std::uint8_t>(next) = 1;
      piece.pixels.push_back(next);
      cur = next;
    }
  };
  auto finish = [&](SkeletonPiece& piece) {
    for (auto& p : piece.pixels) p -= cv::Point(1, 1);
    if (static_cast<int>(piece.pixels.size()) >= min_pixels) out.push_back(std::move(piece));
  };
  // 1. Branches from end points.
  for (const cv::Point& p : pts) {
    if (deg.at<std::uint8_t>(p) > 1 || visited.at<std::uint8_t>(p)) continue;
    SkeletonPiece piece;
    visited.at<std::uint8_t>(p) = 1;
    piece.pixels.push_back(p);
    walk(piece, p);
    finish(piece);
  }
  // 2. Branches leaving junctions.
  for (const cv::Point& j : pts) {
    if (!isJunction(j)) continue;
    for (int k = 0; k < 8; ++k) {
      const cv::Point q(j.x + kDx[k], j.y + kDy[k]);
      if (!sk.at<std::uint8_t>(q) || visited.at<std::uint8_t>(q) || isJunction(q)) continue;
      SkeletonPiece piece;
      piece.pixels.push_back(j);
      piece.pixels.push_back(q);
      visited.at<std::uint8_t>(q) = 1;
      walk(piece, q);
      finish(piece);
    }
  }
  // 3. Loops (no end points, no junctions).
  for (const cv::Point& p : pts) {
    if (visited.at<std::uint8_t>(p) || isJunction(p)) continue;
    SkeletonPiece piece;
    piece.closed = true;
    visited.at<std::uint8_t>(p) = 1;
    piece.pixels.push_back(p);
    walk(piece, p);
    finish(piece);
  }
  return out;
}

double polylineLength(const std::vector<Vec3>& polyline) {
  double l = 0;
  for (std::size_t i = 1; i < polyline.size(); ++i) l += (polyline[i] - polyline[i - 1]).norm();
  return l;
}

std::vector<PolylineStation> stationsAlongPolyline(const std::vector<Vec3>& polyline, double spacing_m,
                                                   double offset_m) {
  std::vector<PolylineStation> out;
  if (polyline.size() < 2 || !(spacing_m > 0)) return out;
  const double total = polylineLength(polyline);
  std::size_t seg = 0;
  double seg_start = 0;  // arc length at polyline[seg]
  for (double s = std::max(offset_m, 0.0); s <= total + 1e-12; s += spacing_m) {
    while (seg + 2 < polyline.size() && seg_start + (polyline[seg + 1] - polyline[seg]).norm() < s) {
      seg_start += (polyline[seg + 1] - polyline[seg]).norm();
      ++seg;
    }
    const Vec3 d = polyline[seg + 1] - polyline[seg];
    const double len = d.norm();
    const double a = len > 0 ? std::clamp((s - seg_start) / len, 0.0, 1.0) : 0.0;
    PolylineStation st;
    st.s_m = s;
    st.p = polyline[seg] + a * d;
    st.tangent = len > 0 ? Vec3(d / len) : Vec3::UnitX();
    st.segment = seg;
    out.push_back(st);
  }
  return out;
}

}  // namespace crackscan::measure
