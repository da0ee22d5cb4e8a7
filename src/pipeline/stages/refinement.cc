// Prompt-based refinement of the base masks (classic or SAM) and ridge tracking -> masks/, logs/.
#include "pipeline/stages/refinement.h"

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <filesystem>
#include <memory>
#include <vector>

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

struct RefinedKeyframe {
  refine::RefineResult rr;
  refine::RidgeTrackResult ridge;
};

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
  // Keyframes are independent: the classic refiner runs one per thread, each with its own
  // segmenter (its state is the current crop); SAM keeps one model and LibTorch's own threads.
  // Results are gathered and written in keyframe order, so the outputs do not depend on threads.
  std::vector<std::unique_ptr<refine::PromptSegmenter>> segmenters;
#ifdef CRACKSCAN_PIPELINE_WITH_SAM
  if (ro.method == "sam") segmenters.push_back(sam::makeSamPromptSegmenter(ro.sam_checkpoint, ro.sam_model));
#endif
  if (segmenters.empty())
    for (int w = 0; w < std::max(1, tbb::this_task_arena::max_concurrency()); ++w)
      segmenters.push_back(std::make_unique<refine::ClassicSegmenter>(ro.classic));
  auto refineKeyframe = [&](const Keyframe& k, refine::PromptSegmenter* segmenter) {
    const cv::Mat img = readImageOrThrow(keyframeImageFile(images, k.name), cv::IMREAD_COLOR);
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
    RefinedKeyframe out;
    {
      ScopedStep step("refinement/refine image");
      out.rr = refine::refineImage(img, prob, segmenter, opt);
    }
    if (ro.ridge_tracking) {
      ScopedStep ridge_step("refinement/ridge tracking");
      out.ridge = refine::extendAlongRidges(out.rr.mask, img, ro.ridge);
      out.rr.mask.setTo(255, out.ridge.added);
    }
    return out;
  };
  ProgressBar bar("refinement");
  int accepted = 0, rejected = 0, skipped = 0, ridge_ends = 0, ridge_extended = 0;
  std::uint64_t base_px = 0, final_px = 0;
  double ridge_px = 0;
  json logs = json::array();
  AsyncImageWriter writer;  // masks are encoded while the next keyframes are refined
  const std::size_t batch = segmenters.size();
  std::vector<RefinedKeyframe> done(batch);
  for (std::size_t first = 0; first < kfs.size(); first += batch) {
    const std::size_t n = std::min(batch, kfs.size() - first);
    tbb::parallel_for(std::size_t(0), n, [&](std::size_t j) { done[j] = refineKeyframe(kfs[first + j], segmenters[j].get()); });
    for (std::size_t j = 0; j < n; ++j) {
      const auto& k = kfs[first + j];
      refine::RefineResult& rr = done[j].rr;
      accepted += rr.accepted();
      rejected += rr.rejected();
      skipped += rr.skipped();
      base_px += cv::countNonZero(rr.base_mask);
      if (ro.ridge_tracking) {
        ridge_ends += done[j].ridge.ends;
        ridge_extended += done[j].ridge.extended;
        ridge_px += done[j].ridge.length_px;
      }
      final_px += cv::countNonZero(rr.mask);
      writer.write(png(masks, k.name), rr.mask, fastPng());
      writeFileAtomically((fs::path(log_dir) / (k.name + ".json")).string(), refine::refineLog(rr).dump(1) + "\n");
      logs.push_back({{"image", k.name}, {"crops", rr.crops.size()}, {"accepted", rr.accepted()},
                      {"rejected", rr.rejected()}, {"skipped", rr.skipped()}});
      done[j] = {};
    }
    bar.update(first + n, kfs.size());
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
