#pragma once
// `segment eval --refiner`: base prediction, prompt-based refinement (src/refine) and the metrics
// of the final mask, the base mask and every merge x QA variant computed from the same crops.
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <map>
#include <string>
#include <vector>

#include "core/progress.h"
#include "refine/mask_ops.h"
#include "refine/prompt_segmenter.h"
#include "refine/refine.h"
#include "seg/dataset.h"
#include "seg/infer.h"
#include "seg/metrics.h"
#include "seg/model_io.h"

namespace crackscan::seg {

/// {images, iou, mean_image_iou, precision, recall, f1, tp, fp, fn, tn}.
nlohmann::json metricsJson(const SegMetrics& s);
/// Pools b into a: confusion counts added, per-image IoUs appended.
void mergeMetrics(SegMetrics& a, const SegMetrics& b);

/// Metrics of refined evaluations, per set or pooled.
struct RefineEvalAcc {
  SegMetrics final_mask, base;
  std::map<std::string, SegMetrics> variants;          ///< "union_qa", "union_noqa", "replace_qa", ...
  std::map<std::string, refine::Fragmentation> frag;   ///< per variant name ("final", "base", ...)
  long accepted = 0, rejected = 0, skipped = 0;        ///< crops
  double seconds = 0;                                  ///< [s] in refineImage

  void add(const refine::RefineResult& r, const cv::Mat& truth);
  void add(const RefineEvalAcc& o);
  /// metricsJson of the final mask plus base, variants, crops, fragments_per_crack, refine_seconds.
  nlohmann::json json() const;
};

struct RefineEvalOptions {
  std::string log_dir;     ///< per-image <stem>_refine.json and <stem>_overlay.png here ("" = none)
  std::string prob_cache;  ///< base probabilities cached here (prob_cache.h; "" = none)
};

/// Predicts (or reads from the cache), refines and accumulates every sample.
RefineEvalAcc evaluateRefined(LoadedModel& model, const std::vector<Sample>& samples, const PredictOptions& predict,
                              refine::PromptSegmenter* segmenter, const refine::RefineOptions& refine,
                              const RefineEvalOptions& options = {}, const ProgressCallback& progress = {});

}  // namespace crackscan::seg
