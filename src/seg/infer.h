#pragma once
// Full-resolution inference: optional internal downscale, overlapping tiles blended with
// raised-cosine weights, probability map at the input resolution.
#include <opencv2/core.hpp>

#include <vector>

#include "core/progress.h"
#include "seg/dataset.h"
#include "seg/shape_filter.h"
#include "seg/metrics.h"
#include "seg/model.h"

namespace crackscan::seg {

struct PredictOptions {
  int tile = 1024;        ///< tile side [px, after downscale]; images no larger run whole
  int overlap = 128;      ///< minimum overlap between neighbouring tiles [px]
  double downscale = 1;   ///< run the network at 1/downscale resolution (> 0; < 1 upsamples)
  int tile_batch = 1;     ///< tiles per forward pass
  /// Test-time augmentation: average over 1 (off), 2 (+ mirror), 4 (+ flips) or 8 (+ transposes)
  /// views of the dihedral group; costs that many forward passes.
  int tta = 1;
  bool shape_filter = false;  ///< binaryMask: remove straight lines and compact blobs
  ShapeFilterOptions shape_filter_options;
  void check() const;
};

/// BGR 8-bit image -> normalised RGB float tensor [1, 3, H, W].
torch::Tensor imageToTensor(const cv::Mat& bgr, const Normalization& norm);

/// Crack probability (CV_32F in [0, 1], the input's size). `net` should be in eval mode.
cv::Mat predictProbability(DeepLabV3Plus& net, const Normalization& norm, const cv::Mat& bgr,
                           const PredictOptions& opt = {});

/// Binary mask (0/255) of `prob > threshold`, non-crack shapes removed when opt.shape_filter.
cv::Mat binaryMask(const cv::Mat& prob, float threshold, const PredictOptions& opt = {});

/// Tile origins along one axis of length `n` (tile `t`, minimum overlap `o`), evenly spread.
std::vector<int> tileOrigins(int n, int t, int o);

/// Predicts every sample and accumulates metrics at `threshold`.
SegMetrics evaluate(DeepLabV3Plus& net, const Normalization& norm, const std::vector<Sample>& data,
                    float threshold, const PredictOptions& opt = {},
                    const ProgressCallback& progress = {});

}  // namespace crackscan::seg
