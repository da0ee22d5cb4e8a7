#pragma once
// SAM's mask decoder (SAM sec. 3, appendix A, fig. 14): a two-way transformer between the prompt
// tokens (IoU token, mask tokens, sparse prompts) and the image embedding, transposed-conv
// upscaling, hypernetwork MLPs per mask token and an IoU prediction head.
// Internal to crackscan_sam: SamImpl (sam/model.h) owns one as "mask_decoder".
#include <torch/torch.h>

#include <utility>
#include <vector>

#include "sam/layers.h"
#include "sam/model.h"

namespace crackscan::sam {

namespace detail {

// Attention with an optional down-projection of q/k/v (SAM transformer.Attention).
class DecoderAttentionImpl : public torch::nn::Module {
 public:
  DecoderAttentionImpl(int dim, int heads, int downsample);
  torch::Tensor forward(const torch::Tensor& q_in, const torch::Tensor& k_in, const torch::Tensor& v_in);
  torch::nn::Linear q_proj{nullptr}, k_proj{nullptr}, v_proj{nullptr}, out_proj{nullptr};

 private:
  int64_t heads_;
};
TORCH_MODULE(DecoderAttention);

// Token self-attention, token->image and image->token cross-attention (SAM fig. 14).
class TwoWayBlockImpl : public torch::nn::Module {
 public:
  TwoWayBlockImpl(const SamConfig& c, bool skip_first_layer_pe);
  std::pair<torch::Tensor, torch::Tensor> forward(torch::Tensor queries, torch::Tensor keys,
                                                  const torch::Tensor& query_pe, const torch::Tensor& key_pe);
  DecoderAttention self_attn{nullptr}, cross_attn_token_to_image{nullptr}, cross_attn_image_to_token{nullptr};
  torch::nn::LayerNorm norm1{nullptr}, norm2{nullptr}, norm3{nullptr}, norm4{nullptr};
  MlpBlock mlp{nullptr};

 private:
  bool skip_pe_;
};
TORCH_MODULE(TwoWayBlock);

class TwoWayTransformerImpl : public torch::nn::Module {
 public:
  explicit TwoWayTransformerImpl(const SamConfig& c);
  /// image [B,C,h,w], pe [B,C,h,w], tokens [B,N,C] -> (tokens [B,N,C], image [B,hw,C])
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& image, const torch::Tensor& image_pe,
                                                  const torch::Tensor& tokens);
  torch::nn::ModuleList layers{nullptr};
  DecoderAttention final_attn_token_to_image{nullptr};
  torch::nn::LayerNorm norm_final_attn{nullptr};

 private:
  std::vector<TwoWayBlock> blocks_;
};
TORCH_MODULE(TwoWayTransformer);

// MLP with ReLU between layers (hypernetworks, IoU head).
class HeadMlpImpl : public torch::nn::Module {
 public:
  HeadMlpImpl(int in, int hidden, int out, int depth);
  torch::Tensor forward(torch::Tensor x);
  torch::nn::ModuleList layers{nullptr};

 private:
  std::vector<torch::nn::Linear> lin_;
};
TORCH_MODULE(HeadMlp);

}  // namespace detail

class MaskDecoderImpl : public torch::nn::Module {
 public:
  explicit MaskDecoderImpl(const SamConfig& c);
  DecoderOutput forward(const torch::Tensor& image_embedding, const torch::Tensor& image_pe,
                        const PromptEmbeddings& p, bool multimask);

  detail::TwoWayTransformer transformer{nullptr};
  torch::nn::Embedding iou_token{nullptr}, mask_tokens{nullptr};
  torch::nn::Sequential output_upscaling{nullptr};
  torch::nn::ModuleList output_hypernetworks_mlps{nullptr};
  detail::HeadMlp iou_prediction_head{nullptr};

 private:
  int num_mask_tokens_;
  std::vector<detail::HeadMlp> hyper_;
};

}  // namespace crackscan::sam
