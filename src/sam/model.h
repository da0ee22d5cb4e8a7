#pragma once
// Segment Anything (Kirillov et al. 2023, "Segment Anything", sec. 3 and appendix A) and
// MobileSAM (Zhang et al. 2023, TinyViT-5M image encoder distilled from ViT-H) in LibTorch.
// Module and parameter names follow the official state-dict layout exactly, so the official
// checkpoints load key by key:
//   image_encoder.*   ViT (patch 16, windowed + global attention with decomposed relative
//                     positions, conv neck to 256 channels) or TinyViT (vit_t)
//   prompt_encoder.*  random-Fourier positional encoding + learned point/box/mask embeddings
//   mask_decoder.*    two-way transformer, 4 mask tokens + IoU token, hypernetwork MLPs
// This header declares the whole public model; the parts are implemented in vit_encoder.cc,
// tiny_vit_encoder.cc, prompt_encoder.cc, mask_decoder.cc, layers.cc, weights.cc and model.cc.
#include <torch/torch.h>

#include <memory>
#include <string>
#include <vector>

#include "sam/checkpoint.h"

namespace crackscan::sam {

/// ViT-B/L/H image encoder (SAM appendix A: MAE-pretrained ViT, 14x14 windows, a few global blocks).
struct VitConfig {
  int img_size = 1024;      ///< input side [px]
  int patch_size = 16;      ///< patch side [px]
  int embed_dim = 768;
  int depth = 12;
  int num_heads = 12;
  double mlp_ratio = 4.0;
  bool qkv_bias = true;
  bool use_rel_pos = true;
  int window_size = 14;     ///< [patches]; 0 = global everywhere
  std::vector<int> global_attn_indexes = {2, 5, 8, 11};
};

/// TinyViT image encoder of MobileSAM (TinyViT-5M widths).
struct TinyVitConfig {
  int img_size = 1024;
  std::vector<int> embed_dims = {64, 128, 160, 320};
  std::vector<int> depths = {2, 2, 6, 2};
  std::vector<int> num_heads = {2, 4, 5, 10};
  std::vector<int> window_sizes = {7, 7, 14, 7};
  double mlp_ratio = 4.0;
  double mbconv_expand_ratio = 4.0;
  int local_conv_size = 3;
  int num_classes = 1000;   ///< classifier head kept for the key layout (unused by SAM)
};

struct SamConfig {
  std::string model = "vit_b";     ///< vit_b | vit_l | vit_h | vit_t (MobileSAM) | custom
  bool tiny_vit = false;           ///< true: TinyViT encoder (tiny), else ViT (vit)
  VitConfig vit;
  TinyVitConfig tiny;
  int prompt_embed_dim = 256;      ///< neck output = prompt/decoder width
  int mask_in_chans = 16;          ///< mask-prompt downscaling width
  int decoder_depth = 2;           ///< two-way transformer blocks
  int decoder_heads = 8;
  int decoder_mlp_dim = 2048;
  int attention_downsample_rate = 2;
  int num_multimask_outputs = 3;
  int iou_head_depth = 3;
  int iou_head_hidden_dim = 256;

  int imageSize() const { return tiny_vit ? tiny.img_size : vit.img_size; }
  /// Side of the image embedding grid (64 for the official models).
  int embeddingSize() const { return imageSize() / 16; }
  /// Side of the low-resolution mask logits (256 for the official models).
  int lowResSize() const { return 4 * embeddingSize(); }
  /// Throws std::invalid_argument naming the bad field.
  void check() const;
};

/// The official configuration of vit_b | vit_l | vit_h | vit_t; throws naming an unknown model.
SamConfig samConfigFor(const std::string& model);

// ---- building blocks (exposed for tests)

/// LayerNorm over the channel axis of NCHW (eps 1e-6), as SAM's LayerNorm2d.
class LayerNorm2dImpl : public torch::nn::Module {
 public:
  explicit LayerNorm2dImpl(int channels, double eps = 1e-6);
  torch::Tensor forward(const torch::Tensor& x);
  torch::Tensor weight, bias;

 private:
  double eps_;
};
TORCH_MODULE(LayerNorm2d);

/// Relative position embeddings for q_size x k_size (SAM's get_rel_pos): linear interpolation of
/// the table when its length differs from 2*max(q,k)-1, then coordinates scaled to the larger side.
torch::Tensor relativePositions(int64_t q_size, int64_t k_size, const torch::Tensor& rel_pos);
/// attn[b, (qh,qw), (kh,kw)] += <q, Rh[qh,kh]> + <q, Rw[qw,kw]> (MViTv2's decomposed rel-pos).
torch::Tensor addDecomposedRelPos(torch::Tensor attn, const torch::Tensor& q,
                                  const torch::Tensor& rel_pos_h, const torch::Tensor& rel_pos_w,
                                  std::pair<int64_t, int64_t> q_size,
                                  std::pair<int64_t, int64_t> k_size);
/// [B,H,W,C] -> [B*nW, ws, ws, C] with zero padding to a multiple of ws; returns the padded size.
std::pair<torch::Tensor, std::pair<int64_t, int64_t>> windowPartition(const torch::Tensor& x, int64_t ws);
torch::Tensor windowUnpartition(const torch::Tensor& windows, int64_t ws,
                                std::pair<int64_t, int64_t> pad_hw, std::pair<int64_t, int64_t> hw);

/// Any image encoder: [B,3,S,S] normalised image -> [B,256,S/16,S/16] embedding.
class ImageEncoder : public torch::nn::Module {
 public:
  virtual torch::Tensor forward(const torch::Tensor& x) = 0;
};

std::shared_ptr<ImageEncoder> makeVitEncoder(const VitConfig& cfg, int out_chans);
std::shared_ptr<ImageEncoder> makeTinyVitEncoder(const TinyVitConfig& cfg, int out_chans);

class PromptEncoderImpl;
class MaskDecoderImpl;

/// Sparse + dense prompt embeddings for one prompt set.
struct PromptEmbeddings {
  torch::Tensor sparse;  ///< [B, N_tokens, C]
  torch::Tensor dense;   ///< [B, C, E, E]
};

/// Prompts in the model's input frame (resized image coordinates, before padding).
struct PromptTensors {
  torch::Tensor points;  ///< [B, N, 2] float (x, y) or undefined
  torch::Tensor labels;  ///< [B, N] int/float: 1 fg, 0 bg, -1 padding, 2/3 box corners
  torch::Tensor boxes;   ///< [B, 4] (x0, y0, x1, y1) or undefined
  torch::Tensor masks;   ///< [B, 1, 4E, 4E] low-res mask logits or undefined
};

struct DecoderOutput {
  torch::Tensor low_res_masks;   ///< [B, M, 4E, 4E] logits
  torch::Tensor iou_predictions; ///< [B, M]
};

class SamImpl : public torch::nn::Module {
 public:
  explicit SamImpl(const SamConfig& cfg);
  const SamConfig& config() const { return cfg_; }
  /// [B,3,S,S] normalised, padded image -> [B,C,E,E] embedding.
  torch::Tensor encodeImage(const torch::Tensor& x);
  PromptEmbeddings encodePrompts(const PromptTensors& p);
  /// Positional encoding of the embedding grid, [1, C, E, E].
  torch::Tensor denseImagePe();
  DecoderOutput decode(const torch::Tensor& image_embedding, const PromptEmbeddings& prompts,
                       bool multimask_output);
  std::shared_ptr<ImageEncoder> image_encoder;
  std::shared_ptr<PromptEncoderImpl> prompt_encoder;
  std::shared_ptr<MaskDecoderImpl> mask_decoder;

 private:
  SamConfig cfg_;
};
TORCH_MODULE(Sam);

/// Keys the official state dict has (parameters + persistent buffers), in module order.
std::vector<std::string> officialKeys(SamImpl& net);
/// The model's tensors in the official layout (CPU, float32), ready for writeStateDict.
StateDict samStateDict(SamImpl& net);

/// Copies a state dict into `net`. All missing, unexpected and mis-shaped keys are collected
/// and reported by name in one std::runtime_error (prefixed by `what`). Keys the official code
/// keeps optional (TinyViT's non-persistent attention_bias_idxs, its unused classifier head)
/// may be absent or present.
void loadSamWeights(SamImpl& net, const StateDict& sd, const std::string& what);

/// Builds the model of `cfg`, reads `path` and loads it; eval mode, on `device`.
Sam loadSam(const SamConfig& cfg, const std::string& path, torch::Device device = torch::kCPU);

/// Random weights in the official layout: PyTorch's default init, then every norm, bias,
/// relative-position, position and attention-bias tensor perturbed (so a numerical comparison
/// exercises every term). Deterministic for a seed.
Sam randomSam(const SamConfig& cfg, uint64_t seed);

/// Number of parameters.
int64_t parameterCount(torch::nn::Module& m);

}  // namespace crackscan::sam
