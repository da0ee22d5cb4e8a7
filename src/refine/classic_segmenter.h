#pragma once
// A promptable crack segmenter without foundation-model weights (issue 5, "classic"): a
// multi-scale Hessian line filter (Frangi vesselness for dark ridges) combined with the base
// probability into a crackness map; geodesic growth from the positive prompts over crackness
// (hysteresis, limited to a band around the base mask and to pixels darker than their local
// background, since the line filter's response is wider than the crack); minimal paths (Dijkstra over
// 1 - crackness) that bridge the gaps between crack fragments.
#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "refine/prompt_segmenter.h"

namespace crackscan::refine {

struct ClassicOptions {
  std::vector<double> scales_px = {1.0, 1.5, 2.0, 3.0};  ///< [px] Gaussian scales of the Hessian
  double frangi_beta = 0.5;       ///< blob suppression (ratio of the eigenvalues)
  double frangi_c = 6;            ///< [grey levels] structure sensitivity (scale-normalised Hessian)
  bool dark_cracks = true;        ///< cracks darker than the surface (true) or brighter
  double prior_weight = 0.5;      ///< crackness = w * base prob + (1 - w) * vesselness (w = 0
                                  ///< without a prior)
  double grow_threshold = 0.5;    ///< growth joins 8-neighbours with crackness >= this
  double grow_band_px = 4;        ///< [px] growth stays within this distance of base crack pixels
  double min_contrast = 0.1;      ///< growth outside the base mask also needs the pixel this much
                                  ///< darker (brighter) than its local background (fraction)
  int background_px = 15;         ///< [px] median window of the local background (odd)
  bool gate_base = true;          ///< base pixels must reach grow_threshold too (prunes weak,
                                  ///< non-line-like base pixels; false = they always join)
  double fill_holes_px = 0;       ///< [px] holes up to this area in the output are filled (0 = off)
  int max_gap_px = 40;            ///< [px] longest bridge between two fragments (path length)
  double bridge_min_crackness = 0.2;  ///< mean crackness along an accepted bridge
  int min_fragment_px = 8;        ///< [px] smaller fragments are not bridged
  double negative_radius_px = 3;  ///< [px] negative prompts block growth and bridges within this radius
  void check() const;             ///< throws std::invalid_argument naming the field
};

/// The YAML keys of ClassicOptions (core/field_visitor.h).
template <class V>
void visitFields(ClassicOptions& o, V& v) {
  v("scales_px", o.scales_px, "[px] Hessian scales of the line filter");
  v("prior_weight", o.prior_weight, "crackness = w base prob + (1 - w) vesselness");
  v("grow_threshold", o.grow_threshold, "growth joins pixels with crackness >= this");
  v("grow_band_px", o.grow_band_px, "[px] growth stays this close to the base mask");
  v("min_contrast", o.min_contrast, "growth needs this much local darkening");
  v("max_gap_px", o.max_gap_px, "[px] longest bridge between fragments");
  v("bridge_min_crackness", o.bridge_min_crackness, "mean crackness along a bridge");
}

/// Frangi vesselness (Frangi et al. 1998) of line structures, max over scales, CV_32F in [0, 1].
/// `grey`: CV_8U or CV_32F, one channel.
cv::Mat vesselness(const cv::Mat& grey, const ClassicOptions& opt);

/// Bridges fragments of `mask` (CV_8U) by minimal paths over cost 1 - crackness + 0.05 per pixel
/// step, at most `max_gap_px` long, kept when the mean crackness on the path reaches
/// `bridge_min_crackness`; Kruskal order (cheapest first, one bridge per pair of groups).
/// Returns the bridge pixels (CV_8U 0/255), drawn `width_px` wide; `bridges` counts them.
cv::Mat bridgeFragments(const cv::Mat& mask, const cv::Mat& crackness, const ClassicOptions& opt,
                        double width_px, int* bridges = nullptr);

class ClassicSegmenter : public PromptSegmenter {
 public:
  explicit ClassicSegmenter(ClassicOptions opt = {});
  std::string name() const override { return "classic"; }
  void setImage(const cv::Mat& bgr_crop) override;
  void setBasePrior(const cv::Mat& prob_crop) override;
  /// Always one mask (no multimask candidates); predicted_iou = mean crackness on the mask.
  std::vector<PromptMask> segment(const std::vector<PromptPoint>& points, bool multimask) override;
  /// The crackness map of the current crop (CV_32F [0, 1]), for overlays and tests.
  const cv::Mat& crackness() const { return crackness_; }
  /// Local contrast of the current crop: (background - grey) / background for dark cracks.
  const cv::Mat& contrast() const { return contrast_; }

 private:
  void updateCrackness();
  ClassicOptions opt_;
  cv::Mat vessel_, contrast_, prior_, crackness_;
};

}  // namespace crackscan::refine
