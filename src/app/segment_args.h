#pragma once
// Options shared by the `segment` sub-commands (cmd_segment*.cc): model path, image lists, the
// input-CLAHE override and the refiner settings (src/refine).
#include <CLI/CLI.hpp>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "refine/classic_segmenter.h"
#include "refine/prompt_segmenter.h"
#include "refine/refine.h"
#include "seg/dataset.h"

namespace crackscan::app {

void addSegmentTrainCommand(CLI::App& seg);    // cmd_segment.cc
void addSegmentPredictCommand(CLI::App& seg);  // cmd_segment_predict.cc
void addSegmentEvalCommand(CLI::App& seg);     // cmd_segment_eval.cc
void addSegmentRefineCommand(CLI::App& seg);   // cmd_segment_predict.cc

/// models/crackseg-default.pt relative to the source tree or the working directory.
std::string defaultSegModelPath();

/// The image, or the images (jpg jpeg png bmp tif tiff, sorted) of a folder. Throws when none.
std::vector<std::filesystem::path> listImages(const std::string& in);

/// `--clahe` / `--clahe-tile` on predict and eval: a one-run override of the model's input CLAHE.
struct ClaheArgs {
  float clip = -1;  // -1 = the model's, 0 = off
  int tile_px = 0;  // 0 = the model's
  void add(CLI::App* c);
  void apply(seg::Normalization& norm) const;
};

/// Refinement settings shared by `segment eval` and `segment refine` (src/refine).
struct RefinerArgs {
  std::string refiner = "none";  // none | classic | sam
  std::string sam_checkpoint, sam_model = "vit_b";
  std::string merge = "replace";
  bool no_qa = false;
  refine::RefineOptions opt;
  refine::ClassicOptions classic;

  void add(CLI::App* c);
  refine::RefineOptions options(float threshold) const;
  std::unique_ptr<refine::PromptSegmenter> makeSegmenter() const;
};

}  // namespace crackscan::app
