#include "sam/sam_segmenter.h"

#include <algorithm>
#include <cstring>
#include <numeric>
#include <stdexcept>

namespace crackscan::sam {

void SamSegmenterOptions::check() const {
  if (checkpoint.empty()) throw std::invalid_argument("sam segmenter: checkpoint is empty");
  samConfigFor(model);  // throws naming an unknown model
}

torch::Device samDevice(bool want_cuda) {
  return want_cuda && torch::cuda::is_available() ? torch::Device(torch::kCUDA) : torch::Device(torch::kCPU);
}

SamPromptSegmenter::SamPromptSegmenter(const SamSegmenterOptions& o) : model_name_(o.model), keep_logits_(o.keep_logits) {
  o.check();
  const torch::Device dev = samDevice(o.use_cuda);
  predictor_ = std::make_unique<SamPredictor>(loadSam(samConfigFor(o.model), o.checkpoint, dev), dev);
}

SamPromptSegmenter::SamPromptSegmenter(Sam model, const std::string& model_name, bool keep_logits)
    : model_name_(model_name), keep_logits_(keep_logits) {
  const torch::Device dev = model->parameters().empty() ? torch::Device(torch::kCPU) : model->parameters()[0].device();
  predictor_ = std::make_unique<SamPredictor>(std::move(model), dev);
}

std::string SamPromptSegmenter::name() const { return model_name_ == "vit_t" ? "mobile-sam" : "sam-" + model_name_; }

void SamPromptSegmenter::setImage(const cv::Mat& bgr_crop) { predictor_->setImage(bgr_crop); }

std::vector<refine::PromptMask> SamPromptSegmenter::segment(const std::vector<refine::PromptPoint>& points,
                                                            bool multimask) {
  std::vector<SamPoint> pts;
  for (const auto& p : points) pts.push_back({p.xy, p.label});
  const SamPrediction r = predictor_->predict(pts, multimask);
  std::vector<refine::PromptMask> out(r.masks.size());
  for (size_t m = 0; m < r.masks.size(); ++m) {
    out[m].mask = r.masks[m];
    out[m].predicted_iou = r.iou_predictions[static_cast<int64_t>(m)].item<float>();
    if (keep_logits_) {
      const torch::Tensor l = r.mask_logits[static_cast<int64_t>(m)].contiguous();
      out[m].logits = cv::Mat(r.masks[m].size(), CV_32F);
      std::memcpy(out[m].logits.data, l.data_ptr<float>(), static_cast<size_t>(l.numel()) * sizeof(float));
    }
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const refine::PromptMask& a, const refine::PromptMask& b) { return a.predicted_iou > b.predicted_iou; });
  return out;
}

std::unique_ptr<refine::PromptSegmenter> makeSamPromptSegmenter(const std::string& checkpoint,
                                                                 const std::string& model, bool use_cuda) {
  SamSegmenterOptions o;
  o.checkpoint = checkpoint;
  o.model = model;
  o.use_cuda = use_cuda;
  return std::make_unique<SamPromptSegmenter>(o);
}

}  // namespace crackscan::sam
