#pragma once
// Small binary-mask operations shared by prompt generation, quality assessment and the classic
// refiner. Masks are CV_8U, non-zero = crack.
#include <opencv2/core.hpp>

namespace crackscan::refine {

/// Euclidean distance transform of the crack pixels (CV_32F): distance of every non-zero pixel
/// to the nearest zero pixel (1 on a one-pixel line), 0 outside. The image border counts as
/// crack-free only through the pixels themselves (a mask touching the border is not cut there).
cv::Mat crackEdt(const cv::Mat& mask);

/// Maximum of crackEdt (0 for an empty mask).
double maxEdt(const cv::Mat& mask);

/// One-pixel-wide 8-connected skeleton (Zhang-Suen thinning), CV_8U 0/255.
cv::Mat thin(const cv::Mat& mask);

/// Holes = contours that have a parent in the two-level contour hierarchy (paper, section 2);
/// holes with area below `min_area_px` are not counted.
int countHoles(const cv::Mat& mask, double min_area_px = 0);

/// Fills the holes (as counted by countHoles) of at most `max_area_px` background pixels.
cv::Mat fillSmallHoles(const cv::Mat& mask, double max_area_px);

/// Connected components of the crack pixels (8-connectivity).
int countComponents(const cv::Mat& mask);

/// Fragmentation of a prediction against the truth: for every truth crack (8-connected
/// component) that the prediction touches, the number of predicted components touching it.
struct Fragmentation {
  int truth_cracks = 0;   ///< truth components
  int cracks_hit = 0;     ///< truth components touched by the prediction
  int fragments = 0;      ///< sum over the hit cracks of predicted components touching them
  double perCrack() const { return cracks_hit > 0 ? static_cast<double>(fragments) / cracks_hit : 0; }
};
Fragmentation fragmentation(const cv::Mat& pred, const cv::Mat& truth);

/// Non-zero -> 255, CV_8U.
cv::Mat toBinary(const cv::Mat& mask);

}  // namespace crackscan::refine
