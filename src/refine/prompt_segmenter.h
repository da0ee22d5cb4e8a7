#pragma once
// The seam between prompt-based refinement (src/refine) and a promptable segmenter such as
// Segment Anything (src/sam): refine produces point prompts per crop, a PromptSegmenter turns
// one crop plus its prompts into candidate masks.
#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace crackscan::refine {

/// One point prompt in crop pixel coordinates (x right, y down, pixel centres at integers).
struct PromptPoint {
  cv::Point2f xy;
  int label = 1;  ///< 1 = crack (positive), 0 = background (negative)
};

/// One candidate mask for a crop.
struct PromptMask {
  cv::Mat mask;            ///< CV_8U 0/255, the crop's size
  cv::Mat logits;          ///< optional CV_32F, the crop's size (empty if the segmenter has none)
  float predicted_iou = 0; ///< the segmenter's own quality estimate (SAM's IoU head), 0 if none
};

/// A promptable segmenter. Implementations: SAM / MobileSAM (src/sam), the weight-free
/// ClassicSegmenter (src/refine/classic_segmenter.h).
class PromptSegmenter {
 public:
  virtual ~PromptSegmenter() = default;
  /// Short name for logs and reports ("sam-vit_b", "mobile-sam").
  virtual std::string name() const = 0;
  /// Encodes one crop (BGR CV_8UC3). Called once per crop; `segment` may then be called many times.
  virtual void setImage(const cv::Mat& bgr_crop) = 0;
  /// Optional: the base model's crack probability for the crop last given to `setImage`
  /// (CV_32F in [0, 1], the crop's size), given right after it. Segmenters that cannot use it
  /// (SAM with point prompts only) keep this no-op; the classic refiner grows along it.
  virtual void setBasePrior(const cv::Mat& prob_crop) { (void)prob_crop; }
  /// Masks for the prompts on the image last given to `setImage`: one mask, or the multimask
  /// candidates (SAM: 3) when `multimask` is true, best first by predicted IoU.
  virtual std::vector<PromptMask> segment(const std::vector<PromptPoint>& points,
                                          bool multimask) = 0;
};

}  // namespace crackscan::refine
