#pragma once
// Crack-aware prompt generation (paper algorithm 1, completed; method.md section 1):
// key areas = clusters of base-mask crack pixels after dilation -> crops around each key area,
// sized for the crack width -> per crop: EDT -> ridge (skeleton) points -> top-k by EDT ->
// distance-based sampling -> positive point prompts, optional negatives on confident background.
#include <opencv2/core.hpp>

#include <vector>

#include "refine/prompt_segmenter.h"

namespace crackscan::refine {

struct PromptOptions {
  // Key areas.
  int cluster_dilation_px = 10;   ///< [px] radius of the elliptic dilation that groups crack pixels
                                  ///< into key areas (reference code: 3x3 kernel, 10 iterations)
  int min_cluster_pixels = 20;    ///< [px] key areas with fewer base crack pixels are dropped
  // Crops.
  int crop_margin_px = 32;        ///< [px] margin added around a key area's box (reference: 200 px
                                  ///< on 4096 x 3000 frames)
  int min_crop_px = 128;          ///< [px] smallest crop side (grown about the centre, clamped)
  int max_crop_px = 512;          ///< [px] largest crop side; larger key areas are tiled
  int segmenter_side_px = 1024;   ///< [px] long side the segmenter resizes a crop to (SAM: 1024)
  double target_width_px = 8;     ///< [px] crack width wanted after that resize: the crop side is
                                  ///< at most segmenter_side * crack width / target_width
  double tile_overlap = 0.25;     ///< overlap fraction between tiles of a split key area
  // Positive prompts (per crop).
  int top_k = 256;                ///< ridge points kept by EDT value before sampling (0 = all)
  double min_spacing_px = 24;     ///< [px] minimum distance between two positive prompts
  int max_positive = 16;          ///< most positive prompts per crop (reference code: 20)
  int min_positive = 1;           ///< a crop with fewer positives is skipped
  // Negative prompts (per crop), on confident background.
  int max_negative = 0;           ///< most negative prompts per crop (0 = none, the default)
  float negative_max_prob = 0.05f;     ///< negatives only where the base probability is below
  double negative_min_dist_px = 16;    ///< [px] negatives at least this far from base crack pixels
  double negative_spacing_px = 48;     ///< [px] minimum distance between two negatives
  void check() const;  ///< throws std::invalid_argument naming the field
};

/// The YAML keys of PromptOptions (core/field_visitor.h).
template <class V>
void visitFields(PromptOptions& o, V& v) {
  v("cluster_dilation_px", o.cluster_dilation_px, "[px] dilation grouping crack pixels into key areas");
  v("min_cluster_pixels", o.min_cluster_pixels, "[px] smaller key areas are dropped");
  v("crop_margin_px", o.crop_margin_px, "[px] margin around a key area");
  v("min_crop_px", o.min_crop_px, "[px] smallest crop side");
  v("max_crop_px", o.max_crop_px, "[px] largest crop side (larger areas are tiled)");
  v("top_k", o.top_k, "ridge points kept by EDT before sampling (0 = all)");
  v("min_spacing_px", o.min_spacing_px, "[px] minimum distance between positive prompts");
  v("max_positive", o.max_positive, "positive prompts per crop");
  v("max_negative", o.max_negative, "negative prompts per crop");
}

/// A key area: one cluster of base crack pixels.
struct KeyArea {
  cv::Rect box;            ///< bounding box of the dilated cluster [image px]
  int pixels = 0;          ///< base crack pixels in the cluster
  double width_px = 0;     ///< crack width estimate: 2 * median EDT on the skeleton - 1 [px]
};

/// A crop and its prompts.
struct Crop {
  cv::Rect roi;                      ///< [image px], inside the image
  int key_area = -1;                 ///< index into PromptPlan::areas
  std::vector<PromptPoint> prompts;  ///< crop coordinates; positives first
  int positives() const;
};

struct PromptPlan {
  std::vector<KeyArea> areas;
  std::vector<Crop> crops;
  /// CV_32S, image size: key-area index + 1 on the dilated cluster pixels of kept areas, else 0.
  cv::Mat area_labels;
};

/// Plans crops and prompts for one image. `base_mask`: CV_8U, non-zero = crack. `base_prob`:
/// CV_32F in [0, 1] of the same size, used for negatives (may be empty when max_negative = 0).
/// An empty mask gives an empty plan. Throws std::invalid_argument on a size/type mismatch.
PromptPlan planPrompts(const cv::Mat& base_mask, const cv::Mat& base_prob, const PromptOptions& opt);

/// Positive prompts for one crop's mask (crop coordinates): skeleton points ranked by EDT,
/// top-k, then greedy sampling in EDT order keeping `min_spacing_px` between points.
std::vector<PromptPoint> positivePrompts(const cv::Mat& mask_crop, const PromptOptions& opt);

/// Negative prompts for one crop: pixels with base probability below `negative_max_prob` and at
/// least `negative_min_dist_px` from the crop's crack pixels, spread by `negative_spacing_px`,
/// nearest to the crack first (the background that matters is next to it).
std::vector<PromptPoint> negativePrompts(const cv::Mat& mask_crop, const cv::Mat& prob_crop,
                                         const PromptOptions& opt);

/// Tiles [lo, hi) into windows of at most `side` with `overlap` fraction; returns window starts
/// (each window has length min(side, hi - lo)).
std::vector<int> tileStarts(int lo, int hi, int side, double overlap);

}  // namespace crackscan::refine
