#pragma once
// Prompt-based refinement of a base crack mask (method.md section 1): plan crops and prompts,
// run any PromptSegmenter per crop, quality-assess each refined crop against the base mask,
// fall back to the base mask where it fails, merge into exactly one final mask per image.
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "core/field_visitor.h"
#include "refine/prompt_segmenter.h"
#include "refine/prompts.h"
#include "refine/quality.h"

namespace crackscan::refine {

/// How accepted refined crops enter the final mask.
enum class MergeRule {
  kUnion,    ///< base OR refined (reference code; refinement can only add pixels)
  kReplace,  ///< inside each accepted crop the key area's base pixels are replaced by the refined mask
};
MergeRule mergeRuleFromString(const std::string& s);  ///< "union" | "replace"; throws naming the value
std::string toString(MergeRule m);

struct RefineOptions {
  PromptOptions prompts;
  QaOptions qa;
  MergeRule merge = MergeRule::kReplace;  ///< both measured in docs/refinement.md
  bool apply_qa = true;                 ///< false = ablation "prompts without QA" (every crop accepted)
  bool multimask = false;               ///< ask for the segmenter's candidates; the first passing QA wins
  float threshold = 0.5f;               ///< base probability -> base mask
  void check() const;
};

/// The YAML keys of RefineOptions (core/field_visitor.h); `merge` is set by the caller.
template <class V>
void visitFields(RefineOptions& o, V& v) {
  v("apply_qa", o.apply_qa, "quality assessment with fallback to the base mask");
  v("multimask", o.multimask, "ask for several candidates (SAM)");
  v("threshold", o.threshold, "base probability -> base mask");
  visitFields(o.prompts, v);
  auto qa = prefixKeys(v, "qa_");
  visitFields(o.qa, qa);
}

/// What happened to one crop.
struct CropRecord {
  Crop crop;
  bool segmented = false;               ///< false: skipped (too few prompts), base kept
  std::string skip_reason;
  std::vector<cv::Mat> candidates;      ///< refined masks, crop size, 0/255, best first
  std::vector<float> predicted_iou;     ///< per candidate
  std::vector<QaResult> qa;             ///< per assessed candidate (stops at the first accepted)
  int chosen = -1;                      ///< candidate accepted by QA, -1 = rejected -> base kept
};

struct RefineResult {
  std::string segmenter;                ///< PromptSegmenter::name(), "none" without one
  cv::Mat base_mask;                    ///< CV_8U 0/255
  cv::Mat mask;                         ///< final mask (options' merge rule and QA setting)
  PromptPlan plan;
  std::vector<CropRecord> crops;        ///< same order as plan.crops
  int accepted() const;
  int rejected() const;
  int skipped() const;
};

/// Refines one image. `bgr`: CV_8UC3; `base_prob`: CV_32FC1 in [0, 1], same size. `segmenter`
/// may be null (result = base mask). Throws std::invalid_argument on mismatched inputs and
/// std::runtime_error naming the segmenter when it returns a mask of the wrong size.
RefineResult refineImage(const cv::Mat& bgr, const cv::Mat& base_prob, PromptSegmenter* segmenter,
                         const RefineOptions& opt);

/// The final mask for another merge rule / QA setting from the same crops (for ablations:
/// `apply_qa = false` accepts every segmented crop's first candidate).
cv::Mat composeMask(const RefineResult& r, MergeRule rule, bool apply_qa);

/// Per-image log: key areas, crops, prompts (image coordinates), decisions and reasons.
nlohmann::json refineLog(const RefineResult& r);

/// Overlay: kept crack pixels yellow, added green, removed red; crop boxes green (accepted),
/// red (rejected), grey (skipped); positive prompts magenta, negatives cyan.
cv::Mat drawOverlay(const cv::Mat& bgr, const RefineResult& r);

}  // namespace crackscan::refine
