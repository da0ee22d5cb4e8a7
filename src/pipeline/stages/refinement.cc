// Prompt-based refinement of the base masks (classic or SAM) and ridge tracking -> masks/, logs/.
#include "pipeline/stages/refinement.h"

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <memory>

#include "core/atomic_file.h"
#include "core/progress.h"
#include "core/profile.h"
#include "pipeline/stage_context.h"
#include "pipeline/stages/keyframes.h"
#include "refine/classic_segmenter.h"
#include "refine/refine.h"
#ifdef CRACKSCAN_PIPELINE_WITH_SAM
#include "sam/sam_segmenter.h"
#endif

namespace crackscan::pipeline {
namespace {
namespace fs = std::filesystem;
using json = nlohmann::json;

void run(StageContext& ctx) {
  const std::string masks = ctx.own("masks");
  ensureDirectory(masks);
  const auto kfs = readKeyframes(ctx.file("keyframes/keyframes.json"));
  const RefinementOptions& ro = ctx.options.refinement;
  const std::string images = ctx.file("keyframes/images"), base_masks = ctx.file("segmentation/masks"),
                    base_probs = ctx.file("segmentation/prob");
  auto png = [](const std::string& dir, const std::string& name) { return dir + "/" + name + ".png"; };
#ifdef CRACKSCAN_PIPELINE_WITH_SAM
  const bool sam_available = true;
#else
  const bool sam_available = false;  // src/sam needs LibTorch
#endif
  if (ro.method == "none" || (ro.method == "sam" && !sam_available)) {
    for (const auto& k : kfs) {
      const std::string src = png(base_masks, k.name);
      if (!fs::exists(src)) throw std::runtime_error(src + ": base mask missing (rerun --from segmentation)");
      copyFileAtomically(src, png(masks, k.name));
    }
    if (ro.method == "none") {
      ctx.record.status = "skipped";
      ctx.record.summary = {{"method", "none"}, {"detail", "refinement.method none: base masks used"}};
    } else {
      ctx.record.status = "not available";
      ctx.record.summary = {{"method", "sam"}, {"detail", "SAM is not available in this build: base masks used"}};
      ctx.warn("refinement: SAM is not available in this build (no LibTorch); the base masks are used unchanged");
    }
    return;
  }
  const std::string log_dir = ctx.own("logs");
  ensureDirectory(log_dir);
  refine::RefineOptions opt = ro.refine;
  opt.merge = refine::mergeRuleFromString(ro.merge);
  std::unique_ptr<refine::PromptSegmenter> segmenter;
#ifdef CRACKSCAN_PIPELINE_WITH_SAM
  if (ro.method == "sam") segmenter = sam::makeSamPromptSegmenter(ro.sam_checkpoint, ro.sam_model);
#endif
  if (!segmenter) segmenter = std::make_unique<refine::ClassicSegmenter>(ro.classic);
  ProgressBar bar("refinement");
  int accepted = 0, rejected = 0, skipped = 0, ridge_ends = 0, ridge_extended = 0;
  std::uint64_t base_px = 0, final_px = 0;
  double ridge_px = 0;
  json logs = json::array();
  AsyncImageWriter writer;  // the mask of keyframe k is encoded while k + 1 is refined
  for (std::size_t i = 0; i < kfs.size(); ++i) {
    const auto& k = kfs[i];
    const cv::Mat img = readImageOrThrow(png(images, k.name), cv::IMREAD_COLOR);
    const cv::Mat base = readImageOrThrow(png(base_masks, k.name), cv::IMREAD_GRAYSCALE);
    cv::Mat prob;
    const std::string prob_path = png(base_probs, k.name);
    if (fs::exists(prob_path)) {
      readImageOrThrow(prob_path, cv::IMREAD_GRAYSCALE).convertTo(prob, CV_32F, 1.0 / 255);
      // Keep refine's base mask (prob > threshold) identical to the segmentation's mask.
      const cv::Mat on = base > 0;
      cv::Mat hi, lo;
      cv::max(prob, opt.threshold + 0.01, hi);
      cv::min(prob, opt.threshold - 0.01, lo);
      hi.copyTo(prob, on);
      lo.copyTo(prob, ~on);
    } else {
      cv::Mat(base > 0).convertTo(prob, CV_32F, 1.0 / 255);  // masks without probabilities
    }
    refine::RefineResult rr;
    {
      ScopedStep step("refinement/refine image");
      rr = refine::refineImage(img, prob, segmenter.get(), opt);
    }
    accepted += rr.accepted();
    rejected += rr.rejected();
    skipped += rr.skipped();
    base_px += cv::countNonZero(rr.base_mask);
    if (ro.ridge_tracking) {
      ScopedStep ridge_step("refinement/ridge tracking");
      const refine::RidgeTrackResult t = refine::extendAlongRidges(rr.mask, img, ro.ridge);
      rr.mask.setTo(255, t.added);
      ridge_ends += t.ends;
      ridge_extended += t.extended;
      ridge_px += t.length_px;
    }
    final_px += cv::countNonZero(rr.mask);
    writer.write(png(masks, k.name), rr.mask, fastPng());
    writeFileAtomically((fs::path(log_dir) / (k.name + ".json")).string(), refine::refineLog(rr).dump(1) + "\n");
    logs.push_back({{"image", k.name}, {"crops", rr.crops.size()}, {"accepted", rr.accepted()},
                    {"rejected", rr.rejected()}, {"skipped", rr.skipped()}});
    bar.update(i + 1, kfs.size());
  }
  writer.finish();
  bar.finish();
  writeFileAtomically(ctx.own("summary.json"), json{{"images", logs}}.dump(1) + "\n");
  ctx.record.summary = {{"method", ro.method}, {"accepted", accepted}, {"rejected", rejected}, {"skipped", skipped},
                        {"base_pixels", base_px}, {"final_pixels", final_px}, {"ridge_ends", ridge_ends},
                        {"ridge_extended", ridge_extended}, {"ridge_length_px", ridge_px},
                        {"detail", fmt::format("{}: {} crops accepted, {} rejected (base kept), {} skipped; ridge "
                                               "tracking extended {} of {} ends by {:.0f} px; crack pixels {} -> {}",
                                               ro.method, accepted, rejected, skipped, ridge_extended, ridge_ends,
                                               ridge_px, base_px, final_px)}};
}

}  // namespace

StageDef refinementStage() {
  return {"refinement", "05-refinement", {"keyframes/keyframes.json", "keyframes/images", "segmentation/masks"},
          {"masks", "logs"}, {}, {"refinement"}, run};
}

}  // namespace crackscan::pipeline
