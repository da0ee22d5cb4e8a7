// Base crack segmentation of the keyframes: the model (LibTorch) or the crack maps of
// segmentation.masks_dir -> masks/ (binary) and prob/ (probability, 8 bit).
#include "pipeline/stages/segmentation.h"

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <filesystem>

#include "core/profile.h"
#include "core/atomic_file.h"
#include "core/progress.h"
#include "fusion/driver.h"
#include "pipeline/stage_context.h"
#include "pipeline/stages/keyframes.h"
#ifdef CRACKSCAN_PIPELINE_WITH_TORCH
#include <torch/torch.h>

#include "seg/infer.h"
#include "seg/model_io.h"
#endif

namespace crackscan::pipeline {
namespace {
namespace fs = std::filesystem;

void run(StageContext& ctx) {
  const std::string masks = ctx.own("masks");
  ensureDirectory(masks);
  const auto kfs = readKeyframes(ctx.file("keyframes/keyframes.json"));
  const SegmentationOptions& so = ctx.options.segmentation;
  ProgressBar bar("segmentation");
  if (!so.masks_dir.empty()) {
    if (!fs::is_directory(so.masks_dir)) throw std::runtime_error("segmentation.masks_dir " + so.masks_dir + ": not a folder");
    std::size_t n = 0;
    for (std::size_t i = 0; i < kfs.size(); ++i) {
      const std::string m = fusion::findMask(so.masks_dir, kfs[i].stamp, kfs[i].index);
      if (m.empty()) throw std::runtime_error(so.masks_dir + ": no crack map for keyframe " + kfs[i].name + ".png");
      cv::Mat mk = fusion::readCrackMap(m);
      writeImage(masks + "/" + kfs[i].name + ".png", cv::Mat(mk > 0));
      ++n;
      bar.update(i + 1, kfs.size());
    }
    ctx.record.summary = {{"source", so.masks_dir}, {"masks", n}, {"detail", "masks from " + so.masks_dir}};
    return;
  }
#ifdef CRACKSCAN_PIPELINE_WITH_TORCH
  const std::string probs = ctx.own("prob");
  ensureDirectory(probs);
  torch::set_num_threads(so.threads);
  const std::string model_path = so.model.empty() ? defaultModelPath() : so.model;
  if (!fs::exists(model_path)) throw std::runtime_error("segmentation.model " + model_path + ": file not found");
  auto m = seg::loadModel(model_path);
  m.net->to(seg::parseDevice(so.device));  // throws naming the device when this LibTorch has no CUDA
  const float thr = so.threshold >= 0 ? static_cast<float>(so.threshold) : m.threshold;
  seg::PredictOptions po;
  po.tile = so.tile;
  po.overlap = so.overlap;
  po.tile_batch = so.tile_batch;
  po.shape_filter = so.shape_filter;
  po.cascade_factor = so.cascade;
  po.cascade_threshold = so.cascade_threshold;
  po.cascade_tile = so.cascade_tile;
  seg::CascadeStats cascade_total;
  std::uint64_t crack_px = 0;
  double used_downscale = so.downscale;
  const std::string images = ctx.file("keyframes/images");
  AsyncImageWriter writer(3);  // the masks of keyframe k are encoded while k + 1 is segmented
  for (std::size_t i = 0; i < kfs.size(); ++i) {
    cv::Mat img;
    {
      ScopedStep step("segmentation/read image");
      img = readImageOrThrow(keyframeImageFile(images, kfs[i].name), cv::IMREAD_COLOR);
    }
    po.downscale = so.downscale > 0 ? so.downscale : std::max(1.0, static_cast<double>(img.cols) / so.auto_width_px);
    used_downscale = po.downscale;
    // The filter's sizes are in pixels of the network's input; the mask here is full resolution.
    po.shape_filter_options = seg::scaledShapeFilterOptions(seg::ShapeFilterOptions{}, po.downscale);
    cv::Mat prob, mask;
    {
      ScopedStep step("segmentation/network");
      seg::CascadeStats cs;
      prob = seg::predictProbability(m.net, m.norm, img, po, &cs);
      cascade_total.tiles += cs.tiles;
      cascade_total.fine_tiles += cs.fine_tiles;
    }
    {
      ScopedStep step("segmentation/mask + shape filter");
      mask = seg::binaryMask(prob, thr, po);
    }
    // Filtered-out pixels lose their probability too, so refinement and fusion agree.
    if (po.shape_filter) prob.setTo(0, (prob > thr) & ~mask);
    cv::Mat p8;
    prob.convertTo(p8, CV_8U, 255.0);
    crack_px += cv::countNonZero(mask);
    ScopedStep step("segmentation/write png (wait)");
    writer.write(probs + "/" + kfs[i].name + ".png", p8, fastPng());
    writer.write(masks + "/" + kfs[i].name + ".png", mask, fastPng());
    bar.update(i + 1, kfs.size());
  }
  writer.finish();
  ctx.record.summary = {{"model", model_path}, {"threshold", thr}, {"downscale", used_downscale}, {"masks", kfs.size()},
                        {"crack_pixels", crack_px}, {"cascade_tiles", cascade_total.tiles},
                        {"cascade_fine_tiles", cascade_total.fine_tiles},
                        {"detail", fmt::format("{} on {} keyframes (downscale {}{}), {} crack pixels",
                                               fs::path(model_path).filename().string(), kfs.size(), used_downscale,
                                               cascade_total.tiles > 0
                                                   ? fmt::format("; cascade: {} of {} fine tiles", cascade_total.fine_tiles,
                                                                 cascade_total.tiles)
                                                   : std::string(),
                                               crack_px)}};
#else
  throw std::runtime_error(
      "segmentation: this build has no LibTorch (CRACKSCAN_WITH_TORCH=OFF); set segmentation.masks_dir to a "
      "folder of crack maps");
#endif
}

}  // namespace

StageDef segmentationStage() {
  return {"segmentation", "04-segmentation",
          {"keyframes/keyframes.json", "keyframes/images", "keyframes/calibration.yaml"}, {"masks", "prob"}, {},
          {"segmentation"}, run};
}

}  // namespace crackscan::pipeline
