#pragma once
// Crack-class metrics: one confusion matrix accumulated over a whole set (reference-code-facts:
// IoU = sum of intersections / sum of unions), plus per-image IoU for the mean.
#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

namespace crackscan::seg {

struct BinaryConfusion {
  std::int64_t tp = 0, fp = 0, fn = 0, tn = 0;

  /// Adds one image: `pred` and `truth` are CV_8U, non-zero = crack, same size (throws otherwise).
  void add(const cv::Mat& pred, const cv::Mat& truth);
  void add(const BinaryConfusion& o);
  /// Crack-class IoU tp / (tp + fp + fn); 1 when there is no crack in either (empty union).
  double iou() const;
  double precision() const;  ///< 1 when nothing was predicted
  double recall() const;     ///< 1 when there is no crack in the truth
  double f1() const;
};

/// Set-level summary.
struct SegMetrics {
  BinaryConfusion total;           ///< accumulated over all images
  std::vector<double> image_iou;   ///< per image, same order as added
  double iou() const { return total.iou(); }
  double meanImageIou() const;     ///< mean of image_iou (0 when empty)
  void addImage(const cv::Mat& pred, const cv::Mat& truth);
};

}  // namespace crackscan::seg
