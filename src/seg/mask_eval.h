#pragma once
// Pixel agreement of binary masks, strict and with a distance tolerance (the pipeline report's 2D
// segmentation rows). OpenCV only and header-only: usable without LibTorch (the pipeline without seg).
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdint>

namespace crackscan::seg {

/// Pixel-level agreement of binary masks.
struct PixelCounts {
  std::uint64_t tp = 0, fp = 0, fn = 0;
  double iou() const { return tp + fp + fn ? static_cast<double>(tp) / (tp + fp + fn) : 0.0; }
  double precision() const { return tp + fp ? static_cast<double>(tp) / (tp + fp) : 0.0; }
  double recall() const { return tp + fn ? static_cast<double>(tp) / (tp + fn) : 0.0; }
};

/// Adds one image pair (non-zero = crack) to the strict counts and, with `tol` px of tolerance
/// (elliptic dilation of 2 tol + 1), to the tolerant ones: a prediction within tol of the truth is
/// right, a true pixel within tol of a prediction is found; tp = the smaller of the two.
inline void countMasks(const cv::Mat& pred, const cv::Mat& gt, int tol, PixelCounts* strict, PixelCounts* tolerant) {
  const cv::Mat p = pred > 0, g = gt > 0;
  strict->tp += cv::countNonZero(p & g);
  strict->fp += cv::countNonZero(p & ~g);
  strict->fn += cv::countNonZero(~p & g);
  const cv::Mat k = cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * tol + 1, 2 * tol + 1});
  cv::Mat pd, gd;
  cv::dilate(p, pd, k);
  cv::dilate(g, gd, k);
  const std::uint64_t tp_p = cv::countNonZero(p & gd), tp_g = cv::countNonZero(g & pd);
  tolerant->tp += std::min(tp_p, tp_g);
  tolerant->fp += cv::countNonZero(p) - tp_p;
  tolerant->fn += cv::countNonZero(g) - tp_g;
}

}  // namespace crackscan::seg
