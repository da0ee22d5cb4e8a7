#pragma once
// SAM / MobileSAM behind refine::PromptSegmenter, so the prompt-based refinement stage can use it.
#include <memory>
#include <string>
#include <vector>

#include "refine/prompt_segmenter.h"
#include "sam/predictor.h"

namespace crackscan::sam {

struct SamSegmenterOptions {
  std::string checkpoint;       ///< official .pth / .pt file (or one from `crackscan sam make-random`)
  std::string model = "vit_b";  ///< vit_b | vit_l | vit_h | vit_t
  bool use_cuda = false;        ///< run on CUDA when the LibTorch build has it (else CPU)
  bool keep_logits = true;      ///< fill PromptMask::logits (crop-size CV_32F)

  /// Throws std::invalid_argument naming the bad field.
  void check() const;
};

class SamPromptSegmenter : public refine::PromptSegmenter {
 public:
  /// Loads the checkpoint (throws naming the file and any mismatching keys).
  explicit SamPromptSegmenter(const SamSegmenterOptions& options);
  /// Uses an already built model (tests, random weights).
  SamPromptSegmenter(Sam model, const std::string& model_name, bool keep_logits = true);

  std::string name() const override;
  void setImage(const cv::Mat& bgr_crop) override;
  /// Best first by predicted IoU.
  std::vector<refine::PromptMask> segment(const std::vector<refine::PromptPoint>& points,
                                          bool multimask) override;

 private:
  std::string model_name_;
  bool keep_logits_ = true;
  std::unique_ptr<SamPredictor> predictor_;
};

/// The device SAM runs on: CUDA if asked and available, else CPU.
torch::Device samDevice(bool want_cuda);

/// Factory for the refine stage / CLI: loads `checkpoint` as `model` (vit_b | vit_l | vit_h | vit_t).
std::unique_ptr<refine::PromptSegmenter> makeSamPromptSegmenter(const std::string& checkpoint,
                                                                 const std::string& model,
                                                                 bool use_cuda = false);

}  // namespace crackscan::sam
