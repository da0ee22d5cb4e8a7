// SAM's mask decoder: two-way transformer, upscaling, hypernetwork masks and IoU predictions.
#include "sam/mask_decoder.h"

#include <cmath>

namespace crackscan::sam {

namespace nn = torch::nn;
using torch::Tensor;

namespace detail {

DecoderAttentionImpl::DecoderAttentionImpl(int dim, int heads, int downsample) : heads_(heads) {
  const int internal = dim / downsample;
  q_proj = register_module("q_proj", nn::Linear(dim, internal));
  k_proj = register_module("k_proj", nn::Linear(dim, internal));
  v_proj = register_module("v_proj", nn::Linear(dim, internal));
  out_proj = register_module("out_proj", nn::Linear(internal, dim));
}

Tensor DecoderAttentionImpl::forward(const Tensor& q_in, const Tensor& k_in, const Tensor& v_in) {
  auto split = [&](const Tensor& t) {
    return t.reshape({t.size(0), t.size(1), heads_, t.size(2) / heads_}).transpose(1, 2);
  };
  const Tensor q = split(q_proj(q_in)), k = split(k_proj(k_in)), v = split(v_proj(v_in));
  const int64_t c_per_head = q.size(3);
  Tensor attn = torch::matmul(q, k.permute({0, 1, 3, 2}));
  attn = (attn / std::sqrt(static_cast<double>(c_per_head))).softmax(-1);
  Tensor o = torch::matmul(attn, v).transpose(1, 2);
  o = o.reshape({o.size(0), o.size(1), -1});
  return out_proj(o);
}

TwoWayBlockImpl::TwoWayBlockImpl(const SamConfig& c, bool skip_first_layer_pe) : skip_pe_(skip_first_layer_pe) {
  const int d = c.prompt_embed_dim;
  self_attn = register_module("self_attn", DecoderAttention(d, c.decoder_heads, 1));
  norm1 = register_module("norm1", nn::LayerNorm(nn::LayerNormOptions({d})));
  cross_attn_token_to_image = register_module(
      "cross_attn_token_to_image", DecoderAttention(d, c.decoder_heads, c.attention_downsample_rate));
  norm2 = register_module("norm2", nn::LayerNorm(nn::LayerNormOptions({d})));
  mlp = register_module("mlp", MlpBlock(d, c.decoder_mlp_dim, false));
  norm3 = register_module("norm3", nn::LayerNorm(nn::LayerNormOptions({d})));
  norm4 = register_module("norm4", nn::LayerNorm(nn::LayerNormOptions({d})));
  cross_attn_image_to_token = register_module(
      "cross_attn_image_to_token", DecoderAttention(d, c.decoder_heads, c.attention_downsample_rate));
}

std::pair<Tensor, Tensor> TwoWayBlockImpl::forward(Tensor queries, Tensor keys, const Tensor& query_pe,
                                                   const Tensor& key_pe) {
  if (skip_pe_) {
    queries = self_attn(queries, queries, queries);
  } else {
    const Tensor q = queries + query_pe;
    queries = queries + self_attn(q, q, queries);
  }
  queries = norm1(queries);
  Tensor q = queries + query_pe, k = keys + key_pe;
  queries = norm2(queries + cross_attn_token_to_image(q, k, keys));
  queries = norm3(queries + mlp(queries));
  q = queries + query_pe;
  k = keys + key_pe;
  keys = norm4(keys + cross_attn_image_to_token(k, q, queries));
  return {queries, keys};
}

TwoWayTransformerImpl::TwoWayTransformerImpl(const SamConfig& c) {
  layers = register_module("layers", nn::ModuleList());
  for (int i = 0; i < c.decoder_depth; ++i) {
    TwoWayBlock b(c, i == 0);
    layers->push_back(b);
    blocks_.push_back(b);
  }
  final_attn_token_to_image = register_module(
      "final_attn_token_to_image",
      DecoderAttention(c.prompt_embed_dim, c.decoder_heads, c.attention_downsample_rate));
  norm_final_attn = register_module("norm_final_attn", nn::LayerNorm(nn::LayerNormOptions({c.prompt_embed_dim})));
}

std::pair<Tensor, Tensor> TwoWayTransformerImpl::forward(const Tensor& image, const Tensor& image_pe,
                                                         const Tensor& tokens) {
  const Tensor img = image.flatten(2).permute({0, 2, 1});
  const Tensor pe = image_pe.flatten(2).permute({0, 2, 1});
  Tensor queries = tokens, keys = img;
  for (auto& b : blocks_) std::tie(queries, keys) = b(queries, keys, tokens, pe);
  const Tensor q = queries + tokens, k = keys + pe;
  queries = norm_final_attn(queries + final_attn_token_to_image(q, k, keys));
  return {queries, keys};
}

HeadMlpImpl::HeadMlpImpl(int in, int hidden, int out, int depth) {
  layers = register_module("layers", nn::ModuleList());
  for (int i = 0; i < depth; ++i) {
    nn::Linear l(i == 0 ? in : hidden, i == depth - 1 ? out : hidden);
    layers->push_back(l);
    lin_.push_back(l);
  }
}

Tensor HeadMlpImpl::forward(Tensor x) {
  for (size_t i = 0; i < lin_.size(); ++i) {
    x = lin_[i](x);
    if (i + 1 < lin_.size()) x = torch::relu(x);
  }
  return x;
}

}  // namespace detail

MaskDecoderImpl::MaskDecoderImpl(const SamConfig& c) : num_mask_tokens_(c.num_multimask_outputs + 1) {
  using detail::HeadMlp;
  const int d = c.prompt_embed_dim;
  transformer = register_module("transformer", detail::TwoWayTransformer(c));
  iou_token = register_module("iou_token", nn::Embedding(1, d));
  mask_tokens = register_module("mask_tokens", nn::Embedding(num_mask_tokens_, d));
  output_upscaling = register_module(
      "output_upscaling",
      nn::Sequential(nn::ConvTranspose2d(nn::ConvTranspose2dOptions(d, d / 4, 2).stride(2)), LayerNorm2d(d / 4),
                     nn::GELU(), nn::ConvTranspose2d(nn::ConvTranspose2dOptions(d / 4, d / 8, 2).stride(2)),
                     nn::GELU()));
  output_hypernetworks_mlps = register_module("output_hypernetworks_mlps", nn::ModuleList());
  for (int i = 0; i < num_mask_tokens_; ++i) {
    HeadMlp m(d, d, d / 8, 3);
    output_hypernetworks_mlps->push_back(m);
    hyper_.push_back(m);
  }
  iou_prediction_head = register_module(
      "iou_prediction_head", HeadMlp(d, c.iou_head_hidden_dim, num_mask_tokens_, c.iou_head_depth));
}

DecoderOutput MaskDecoderImpl::forward(const Tensor& image_embedding, const Tensor& image_pe,
                                       const PromptEmbeddings& p, bool multimask) {
  Tensor out_tokens = torch::cat({iou_token->weight, mask_tokens->weight}, 0);
  out_tokens = out_tokens.unsqueeze(0).expand({p.sparse.size(0), -1, -1});
  const Tensor tokens = torch::cat({out_tokens, p.sparse}, 1);
  const int64_t nb = tokens.size(0);
  Tensor src = image_embedding.repeat_interleave(nb, 0) + p.dense;
  const Tensor pos = image_pe.repeat_interleave(nb, 0);
  const int64_t b = src.size(0), c = src.size(1), h = src.size(2), w = src.size(3);
  auto [hs, keys] = transformer(src, pos, tokens);
  const Tensor iou_out = hs.select(1, 0);
  const Tensor mask_out = hs.slice(1, 1, 1 + num_mask_tokens_);
  src = keys.transpose(1, 2).reshape({b, c, h, w});
  const Tensor up = output_upscaling->forward(src);
  std::vector<Tensor> hyper;
  for (int i = 0; i < num_mask_tokens_; ++i) hyper.push_back(hyper_[i](mask_out.select(1, i)));
  const Tensor hyper_in = torch::stack(hyper, 1);  // [b, M, C/8]
  const int64_t uc = up.size(1), uh = up.size(2), uw = up.size(3);
  Tensor masks = torch::matmul(hyper_in, up.reshape({b, uc, uh * uw})).view({b, -1, uh, uw});
  Tensor iou = iou_prediction_head(iou_out);
  // Multimask: the 3 ambiguity-aware outputs; single: the first token's mask (SAM sec. 3).
  DecoderOutput o;
  o.low_res_masks = multimask ? masks.slice(1, 1) : masks.slice(1, 0, 1);
  o.iou_predictions = multimask ? iou.slice(1, 1) : iou.slice(1, 0, 1);
  return o;
}

}  // namespace crackscan::sam
