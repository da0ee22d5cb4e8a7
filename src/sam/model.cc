// The SAM model assembled from its parts: configuration checks, the official configurations and
// SamImpl. The parts live beside it: vit_encoder.cc, tiny_vit_encoder.cc (image encoders),
// prompt_encoder.{h,cc}, mask_decoder.{h,cc}, layers.{h,cc} (shared blocks), weights.cc
// (state-dict layout, loading, random weights).
#include "sam/model.h"

#include <set>
#include <stdexcept>

#include "sam/mask_decoder.h"
#include "sam/prompt_encoder.h"

namespace crackscan::sam {

using torch::Tensor;

namespace {

void require(bool ok, const std::string& field, const std::string& value) {
  if (!ok) throw std::invalid_argument("sam config: bad " + field + " = " + value);
}

}  // namespace

void SamConfig::check() const {
  const std::set<std::string> models = {"vit_b", "vit_l", "vit_h", "vit_t", "custom"};
  require(models.count(model) > 0, "model", "'" + model + "' (vit_b | vit_l | vit_h | vit_t | custom)");
  require(imageSize() >= 32 && imageSize() % 16 == 0, "img_size", std::to_string(imageSize()) + " (multiple of 16)");
  require(prompt_embed_dim >= 8 && prompt_embed_dim % 8 == 0 && prompt_embed_dim % decoder_heads == 0,
          "prompt_embed_dim", std::to_string(prompt_embed_dim));
  require(mask_in_chans >= 4 && mask_in_chans % 4 == 0, "mask_in_chans", std::to_string(mask_in_chans));
  require(decoder_depth >= 1, "decoder_depth", std::to_string(decoder_depth));
  require(decoder_heads >= 1, "decoder_heads", std::to_string(decoder_heads));
  require(attention_downsample_rate >= 1 && (prompt_embed_dim / attention_downsample_rate) % decoder_heads == 0,
          "attention_downsample_rate", std::to_string(attention_downsample_rate));
  require(num_multimask_outputs >= 1, "num_multimask_outputs", std::to_string(num_multimask_outputs));
  require(iou_head_depth >= 1, "iou_head_depth", std::to_string(iou_head_depth));
  if (tiny_vit) {
    const auto& t = tiny;
    const size_t n = t.embed_dims.size();
    require(n == 4, "tiny.embed_dims", std::to_string(n) + " stages (4)");
    require(t.depths.size() == n && t.num_heads.size() == n && t.window_sizes.size() == n, "tiny.depths/num_heads/window_sizes",
            "lengths differ from embed_dims");
    for (size_t i = 0; i < n; ++i) {
      require(t.embed_dims[i] > 0 && t.embed_dims[i] % 2 == 0, "tiny.embed_dims[" + std::to_string(i) + "]",
              std::to_string(t.embed_dims[i]));
      require(t.num_heads[i] > 0 && t.embed_dims[i] % t.num_heads[i] == 0, "tiny.num_heads[" + std::to_string(i) + "]",
              std::to_string(t.num_heads[i]));
      require(t.window_sizes[i] > 0, "tiny.window_sizes[" + std::to_string(i) + "]", std::to_string(t.window_sizes[i]));
    }
  } else {
    const auto& v = vit;
    require(v.patch_size == 16, "vit.patch_size", std::to_string(v.patch_size) + " (SAM's decoder expects 16)");
    require(v.embed_dim > 0 && v.num_heads > 0 && v.embed_dim % v.num_heads == 0, "vit.embed_dim/num_heads",
            std::to_string(v.embed_dim) + "/" + std::to_string(v.num_heads));
    require(v.depth >= 1, "vit.depth", std::to_string(v.depth));
    require(v.window_size >= 0, "vit.window_size", std::to_string(v.window_size));
    for (int g : v.global_attn_indexes)
      require(g >= 0 && g < v.depth, "vit.global_attn_indexes", std::to_string(g));
  }
}

SamConfig samConfigFor(const std::string& model) {
  SamConfig c;
  c.model = model;
  if (model == "vit_b") {
    c.vit.embed_dim = 768, c.vit.depth = 12, c.vit.num_heads = 12, c.vit.global_attn_indexes = {2, 5, 8, 11};
  } else if (model == "vit_l") {
    c.vit.embed_dim = 1024, c.vit.depth = 24, c.vit.num_heads = 16, c.vit.global_attn_indexes = {5, 11, 17, 23};
  } else if (model == "vit_h") {
    c.vit.embed_dim = 1280, c.vit.depth = 32, c.vit.num_heads = 16, c.vit.global_attn_indexes = {7, 15, 23, 31};
  } else if (model == "vit_t") {
    c.tiny_vit = true;
  } else {
    throw std::invalid_argument("sam: unknown model '" + model + "' (vit_b | vit_l | vit_h | vit_t)");
  }
  return c;
}

SamImpl::SamImpl(const SamConfig& cfg) : cfg_(cfg) {
  cfg.check();
  image_encoder = register_module<ImageEncoder>(
      "image_encoder", cfg.tiny_vit ? makeTinyVitEncoder(cfg.tiny, cfg.prompt_embed_dim)
                                    : makeVitEncoder(cfg.vit, cfg.prompt_embed_dim));
  prompt_encoder = register_module("prompt_encoder", std::make_shared<PromptEncoderImpl>(cfg));
  mask_decoder = register_module("mask_decoder", std::make_shared<MaskDecoderImpl>(cfg));
}

Tensor SamImpl::encodeImage(const Tensor& x) { return image_encoder->forward(x); }
PromptEmbeddings SamImpl::encodePrompts(const PromptTensors& p) { return prompt_encoder->forward(p); }
Tensor SamImpl::denseImagePe() { return prompt_encoder->densePe(); }
DecoderOutput SamImpl::decode(const Tensor& image_embedding, const PromptEmbeddings& prompts, bool multimask) {
  return mask_decoder->forward(image_embedding, denseImagePe(), prompts, multimask);
}

}  // namespace crackscan::sam
