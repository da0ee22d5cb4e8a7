#pragma once
// SAM inference as the official SamPredictor does it: one image-encoder pass per image
// (`setImage`), then any number of cheap prompt -> mask decodes (`predict`).
// Preprocessing: BGR -> RGB, longest side resized to the model's input size (1024) with PIL-style
// bilinear resampling (ResizeLongestSide goes through PIL, which filters when downscaling),
// per-channel mean/std normalisation, zero padding to a square. Post-processing: low-res logits
// upsampled to the padded input, the padding cropped, resized to the image, threshold 0.
#include <opencv2/core.hpp>
#include <torch/torch.h>

#include <string>
#include <vector>

#include "sam/model.h"

namespace crackscan::sam {

/// A point prompt in original image pixels (x right, y down).
struct SamPoint {
  cv::Point2f xy;
  int label = 1;  ///< 1 foreground, 0 background
};

struct SamPrediction {
  std::vector<cv::Mat> masks;     ///< M masks, CV_8U 0/255, the image size
  torch::Tensor mask_logits;      ///< [M, H, W] float32 logits at the image size (CPU)
  torch::Tensor low_res_logits;   ///< [M, 4E, 4E] float32 (256 x 256 for the official models)
  torch::Tensor iou_predictions;  ///< [M] float32
  /// Index of the mask with the highest predicted IoU.
  int best() const;
};

/// Size after resizing the longest side of (h, w) to `long_side` (rounding as ResizeLongestSide).
cv::Size preprocessSize(int h, int w, int long_side);
/// Bilinear resampling as PIL's Image.resize(BILINEAR) does for 8-bit images (triangle filter
/// widened by the scale when downscaling, 22-bit fixed-point coefficients, horizontal then
/// vertical pass with 8-bit rounding in between). CV_8UC1/3.
cv::Mat resizeBilinearPil(const cv::Mat& src, cv::Size size);
/// Points from the original (h, w) frame to the resized frame.
std::vector<cv::Point2f> transformCoords(const std::vector<cv::Point2f>& xy, cv::Size original, int long_side);
/// [1,3,S,S] normalised, zero-padded model input from a BGR CV_8UC3 image; `input_size` receives
/// the resized (unpadded) size.
torch::Tensor preprocessImage(const cv::Mat& bgr, int long_side, cv::Size* input_size);
/// Low-res logits [B,M,h,w] -> [B,M,H,W] at the original size (upsample to S, crop, resize).
torch::Tensor postprocessMasks(const torch::Tensor& low_res, cv::Size input_size, cv::Size original_size,
                               int long_side);

class SamPredictor {
 public:
  /// `device`: torch::kCPU or a CUDA device (the model is moved there).
  explicit SamPredictor(Sam model, torch::Device device = torch::kCPU);

  /// Encodes one BGR CV_8UC3 image (throws naming the type if it is not one).
  void setImage(const cv::Mat& bgr);
  bool hasImage() const { return embedding_.defined(); }

  /// Masks for point prompts (and an optional box x0,y0,x1,y1 in image pixels) on the current
  /// image; 3 masks when `multimask`, else 1. At least one point or a box is needed.
  SamPrediction predict(const std::vector<SamPoint>& points, bool multimask,
                        const cv::Rect2f* box = nullptr);

  /// [1, C, E, E] float32 image embedding of the current image (on the model's device).
  const torch::Tensor& imageEmbedding() const { return embedding_; }
  cv::Size originalSize() const { return original_size_; }
  cv::Size inputSize() const { return input_size_; }
  Sam& model() { return model_; }

 private:
  Sam model_;
  torch::Device device_;
  torch::Tensor embedding_;
  cv::Size original_size_, input_size_;
};

}  // namespace crackscan::sam
