#pragma once
// SAM's prompt encoder (SAM sec. 3, appendix A): points and box corners as random-Fourier
// positional encodings plus learned embeddings (sparse), mask prompts downscaled by convs (dense).
// Internal to crackscan_sam: SamImpl (sam/model.h) owns one as "prompt_encoder".
#include <torch/torch.h>

#include <vector>

#include "sam/model.h"

namespace crackscan::sam {

namespace detail {

// Random Fourier features of normalised coordinates (Tancik et al. 2020): [sin, cos](2*pi*(2p-1)G).
class PositionEmbeddingRandomImpl : public torch::nn::Module {
 public:
  explicit PositionEmbeddingRandomImpl(int num_pos_feats);
  torch::Tensor encode(const torch::Tensor& coords01);
  /// [C, h, w] encoding of pixel centres of an h x w grid.
  torch::Tensor grid(int64_t h, int64_t w);
  /// coords [..., 2] in pixels of an image of size (H, W).
  torch::Tensor withCoords(const torch::Tensor& coords, int64_t H, int64_t W);
  torch::Tensor positional_encoding_gaussian_matrix;
};
TORCH_MODULE(PositionEmbeddingRandom);

}  // namespace detail

class PromptEncoderImpl : public torch::nn::Module {
 public:
  explicit PromptEncoderImpl(const SamConfig& c);
  PromptEmbeddings forward(const PromptTensors& p);
  /// Positional encoding of the embedding grid, [1, C, E, E].
  torch::Tensor densePe();

  detail::PositionEmbeddingRandom pe_layer{nullptr};
  torch::nn::ModuleList point_embeddings{nullptr};
  torch::nn::Embedding not_a_point_embed{nullptr}, no_mask_embed{nullptr};
  torch::nn::Sequential mask_downscaling{nullptr};

 private:
  int64_t dim_, grid_, img_;
  std::vector<torch::nn::Embedding> points_;
};

}  // namespace crackscan::sam
