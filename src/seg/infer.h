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
  /// Cascade (0 = off): a coarse pass at 1/cascade_factor of the network's resolution first, then
  /// the network's resolution only on tiles (cascade_tile) where the coarse probability reaches
  /// cascade_threshold within cascade_margin; elsewhere the coarse probability, upsampled. Used
  /// only when the input at the network's resolution is at least cascade_min_px on its long side.
  int cascade_factor = 0;
  double cascade_threshold = 0.1;   ///< [-] coarse probability that marks a tile for the fine pass
  /// [px, network resolution] fine tile side (multiple of 16): 448 with 32 px overlap tiles
  /// 2048 x 1500 with 1.3 x its area; 256 lost 1.1 IoU points to the smaller context.
  int cascade_tile = 448;
  int cascade_overlap = 32;         ///< [px] fine tile overlap (blended)
  int cascade_margin = 32;          ///< [px] candidates are grown by this much before picking tiles
  int cascade_min_px = 1536;        ///< [px] smaller inputs run in one pass
  int cascade_batch = 8;            ///< fine tiles per forward pass
  /// Feed the network NHWC (channels-last) tensors; pair with toChannelsLast(net).
  bool channels_last = false;
  void check() const;
};

/// What the last cascaded prediction did (for profiles and tests).
struct CascadeStats {
  int tiles = 0;      ///< fine tiles in the grid (summed over test-time views)
  int fine_tiles = 0; ///< of them run at the network's resolution
};

/// predictProbability, also saying how much of the cascade's fine grid ran.
cv::Mat predictProbability(DeepLabV3Plus& net, const Normalization& norm, const cv::Mat& bgr,
                           const PredictOptions& opt, CascadeStats* stats);

/// Stores the net's 4-D weights channels-last (NHWC), the layout oneDNN's convolutions prefer.
void toChannelsLast(DeepLabV3Plus& net);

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
