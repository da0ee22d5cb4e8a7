#pragma once
// 2D crack skeleton: thinning of a binary mask, tracing into pixel polylines, and stations at
// equal arc length along a polyline.
#include <opencv2/core.hpp>

#include <vector>

#include "core/pose.h"

namespace crackscan::measure {

/// One-pixel-wide 8-connected skeleton (Zhang-Suen thinning) of mask > 0; 8UC1 0/255.
cv::Mat skeletonize(const cv::Mat& mask);

/// A traced skeleton branch: pixel centres in order (x = column, y = row).
struct SkeletonPiece {
  std::vector<cv::Point> pixels;
  bool closed = false;  ///< a loop without end points
};

/// Splits the skeleton at junctions into branches; drops branches shorter than min_pixels.
std::vector<SkeletonPiece> traceSkeleton(const cv::Mat& skeleton, int min_pixels = 5);

/// Arc length positions s_k = offset + k * spacing (<= total length) along a 3D polyline and the
/// points there (linear interpolation). Empty for fewer than 2 points or spacing <= 0.
struct PolylineStation {
  double s_m = 0;       ///< [m] arc length from the first point
  Vec3 p = Vec3::Zero();
  Vec3 tangent = Vec3::UnitX();  ///< unit, along the polyline
  std::size_t segment = 0;       ///< index i of the segment [i, i+1]
};
std::vector<PolylineStation> stationsAlongPolyline(const std::vector<Vec3>& polyline, double spacing_m,
                                                   double offset_m = 0.0);
/// Total length [m].
double polylineLength(const std::vector<Vec3>& polyline);

}  // namespace crackscan::measure
