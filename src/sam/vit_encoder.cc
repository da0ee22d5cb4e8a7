// SAM's ViT image encoder (SAM appendix A): patch embedding, absolute positions, pre-norm blocks
// with windowed or global attention and decomposed relative positions (MViTv2), conv neck.
#include <algorithm>
#include <cmath>

#include "sam/layers.h"
#include "sam/model.h"

namespace crackscan::sam {

namespace nn = torch::nn;
namespace F = torch::nn::functional;
using torch::Tensor;

namespace {

using detail::conv;
using detail::MlpBlock;

// Attention budget per chunk of (batch x heads): 64 M floats (256 MB), so ViT-H's global
// 4096 x 4096 attention does not need gigabytes at once. Chunking does not change the result.
constexpr int64_t kAttnChunkElems = int64_t(64) << 20;

// Multi-head attention with decomposed relative position terms (SAM image_encoder.Attention).
class VitAttentionImpl : public nn::Module {
 public:
  VitAttentionImpl(int dim, int heads, bool qkv_bias, bool use_rel_pos, int64_t in_h, int64_t in_w)
      : heads_(heads), use_rel_pos_(use_rel_pos) {
    const int head_dim = dim / heads;
    scale_ = std::pow(static_cast<double>(head_dim), -0.5);
    qkv = register_module("qkv", nn::Linear(nn::LinearOptions(dim, 3 * dim).bias(qkv_bias)));
    proj = register_module("proj", nn::Linear(dim, dim));
    if (use_rel_pos) {
      rel_pos_h = register_parameter("rel_pos_h", torch::zeros({2 * in_h - 1, head_dim}));
      rel_pos_w = register_parameter("rel_pos_w", torch::zeros({2 * in_w - 1, head_dim}));
    }
  }
  // x: [B, H, W, C]
  Tensor forward(const Tensor& x) {
    const int64_t B = x.size(0), H = x.size(1), W = x.size(2), N = H * W;
    // qkv: [3, B*heads, N, head_dim]
    const Tensor t = qkv(x).reshape({B, N, 3, heads_, -1}).permute({2, 0, 3, 1, 4}).reshape({3, B * heads_, N, -1});
    const Tensor q = t[0], k = t[1], v = t[2];
    const int64_t BH = B * heads_;
    const int64_t chunk = std::max<int64_t>(1, kAttnChunkElems / (N * N));
    std::vector<Tensor> outs;
    for (int64_t s = 0; s < BH; s += chunk) {
      const int64_t e = std::min(BH, s + chunk);
      const Tensor qs = q.slice(0, s, e);
      // Scaled dot product (scale = head_dim^-0.5 applied to q, as the reference does).
      Tensor attn = torch::matmul(qs * scale_, k.slice(0, s, e).transpose(-2, -1));
      if (use_rel_pos_) attn = addDecomposedRelPos(attn, qs, rel_pos_h, rel_pos_w, {H, W}, {H, W});
      attn = attn.softmax(-1);
      outs.push_back(torch::matmul(attn, v.slice(0, s, e)));
    }
    Tensor o = outs.size() == 1 ? outs[0] : torch::cat(outs, 0);
    o = o.view({B, heads_, H, W, -1}).permute({0, 2, 3, 1, 4}).reshape({B, H, W, -1});
    return proj(o);
  }
  nn::Linear qkv{nullptr}, proj{nullptr};
  Tensor rel_pos_h, rel_pos_w;

 private:
  int64_t heads_;
  bool use_rel_pos_;
  double scale_;
};
TORCH_MODULE(VitAttention);

// Pre-norm transformer block; window attention unless window_size == 0 (global).
class VitBlockImpl : public nn::Module {
 public:
  VitBlockImpl(const VitConfig& c, int window_size, int64_t grid) : ws_(window_size) {
    norm1 = register_module("norm1", nn::LayerNorm(nn::LayerNormOptions({c.embed_dim}).eps(1e-6)));
    const int64_t in = window_size > 0 ? window_size : grid;
    attn = register_module("attn", VitAttention(c.embed_dim, c.num_heads, c.qkv_bias, c.use_rel_pos, in, in));
    norm2 = register_module("norm2", nn::LayerNorm(nn::LayerNormOptions({c.embed_dim}).eps(1e-6)));
    mlp = register_module("mlp", MlpBlock(c.embed_dim, static_cast<int>(c.embed_dim * c.mlp_ratio), true));
  }
  Tensor forward(const Tensor& x) {
    const Tensor shortcut = x;
    Tensor h = norm1(x);
    const int64_t H = h.size(1), W = h.size(2);
    std::pair<int64_t, int64_t> pad_hw;
    if (ws_ > 0) std::tie(h, pad_hw) = windowPartition(h, ws_);
    h = attn(h);
    if (ws_ > 0) h = windowUnpartition(h, ws_, pad_hw, {H, W});
    Tensor y = shortcut + h;
    return y + mlp(norm2(y));
  }
  nn::LayerNorm norm1{nullptr}, norm2{nullptr};
  VitAttention attn{nullptr};
  MlpBlock mlp{nullptr};

 private:
  int64_t ws_;
};
TORCH_MODULE(VitBlock);

class PatchEmbedImpl : public nn::Module {
 public:
  PatchEmbedImpl(int patch, int in_chans, int dim) {
    proj = register_module("proj", conv(in_chans, dim, patch, patch));
  }
  Tensor forward(const Tensor& x) { return proj(x).permute({0, 2, 3, 1}); }  // -> [B, H, W, C]
  nn::Conv2d proj{nullptr};
};
TORCH_MODULE(PatchEmbed);

class VitEncoder : public ImageEncoder {
 public:
  VitEncoder(const VitConfig& c, int out_chans) {
    const int64_t grid = c.img_size / c.patch_size;
    patch_embed_ = register_module("patch_embed", PatchEmbed(c.patch_size, 3, c.embed_dim));
    pos_embed_ = register_parameter("pos_embed", torch::zeros({1, grid, grid, c.embed_dim}));
    blocks_ = register_module("blocks", nn::ModuleList());
    for (int i = 0; i < c.depth; ++i) {
      const bool global = std::find(c.global_attn_indexes.begin(), c.global_attn_indexes.end(), i) !=
                          c.global_attn_indexes.end();
      VitBlock b(c, global ? 0 : c.window_size, grid);
      blocks_->push_back(b);
      typed_.push_back(b);
    }
    neck_ = register_module("neck", nn::Sequential(conv(c.embed_dim, out_chans, 1, 1, 0, false),
                                                   LayerNorm2d(out_chans),
                                                   conv(out_chans, out_chans, 3, 1, 1, false),
                                                   LayerNorm2d(out_chans)));
  }
  Tensor forward(const Tensor& x) override {
    Tensor h = patch_embed_(x) + pos_embed_;  // absolute positions, same grid as the input
    for (auto& b : typed_) h = b(h);
    return neck_->forward(h.permute({0, 3, 1, 2}));
  }

 private:
  PatchEmbed patch_embed_{nullptr};
  Tensor pos_embed_;
  nn::ModuleList blocks_{nullptr};
  std::vector<VitBlock> typed_;
  nn::Sequential neck_{nullptr};
};

}  // namespace

Tensor relativePositions(int64_t q_size, int64_t k_size, const Tensor& rel_pos) {
  const int64_t max_rel = 2 * std::max(q_size, k_size) - 1;
  Tensor table = rel_pos;
  if (rel_pos.size(0) != max_rel) {
    table = F::interpolate(rel_pos.reshape({1, rel_pos.size(0), -1}).permute({0, 2, 1}),
                           F::InterpolateFuncOptions()
                               .size(std::vector<int64_t>{max_rel})
                               .mode(torch::kLinear)
                               .align_corners(false));
    table = table.reshape({-1, max_rel}).permute({1, 0});
  }
  // Coordinates scaled to the longer side when q and k sizes differ (float32, truncated, as the
  // reference computes them).
  const auto fopt = torch::TensorOptions().dtype(torch::kFloat32).device(rel_pos.device());
  const double qs = std::max(static_cast<double>(k_size) / q_size, 1.0);
  const double ks = std::max(static_cast<double>(q_size) / k_size, 1.0);
  const Tensor qc = torch::arange(q_size, fopt).unsqueeze(1) * qs;
  const Tensor kc = torch::arange(k_size, fopt).unsqueeze(0) * ks;
  const Tensor rel = (qc - kc) + (k_size - 1) * ks;
  return table.index({rel.to(torch::kLong)});
}

Tensor addDecomposedRelPos(Tensor attn, const Tensor& q, const Tensor& rel_pos_h, const Tensor& rel_pos_w,
                           std::pair<int64_t, int64_t> q_size, std::pair<int64_t, int64_t> k_size) {
  const auto [qh, qw] = q_size;
  const auto [kh, kw] = k_size;
  const Tensor Rh = relativePositions(qh, kh, rel_pos_h);
  const Tensor Rw = relativePositions(qw, kw, rel_pos_w);
  const int64_t B = q.size(0), dim = q.size(2);
  const Tensor r_q = q.reshape({B, qh, qw, dim});
  const Tensor rel_h = torch::einsum("bhwc,hkc->bhwk", {r_q, Rh});
  const Tensor rel_w = torch::einsum("bhwc,wkc->bhwk", {r_q, Rw});
  return (attn.view({B, qh, qw, kh, kw}) + rel_h.unsqueeze(4) + rel_w.unsqueeze(3)).view({B, qh * qw, kh * kw});
}

std::pair<Tensor, std::pair<int64_t, int64_t>> windowPartition(const Tensor& x, int64_t ws) {
  const int64_t B = x.size(0), H = x.size(1), W = x.size(2), C = x.size(3);
  const int64_t pad_h = (ws - H % ws) % ws, pad_w = (ws - W % ws) % ws;
  Tensor p = x;
  if (pad_h > 0 || pad_w > 0) p = F::pad(x, F::PadFuncOptions({0, 0, 0, pad_w, 0, pad_h}));
  const int64_t Hp = H + pad_h, Wp = W + pad_w;
  p = p.reshape({B, Hp / ws, ws, Wp / ws, ws, C}).permute({0, 1, 3, 2, 4, 5}).contiguous().view({-1, ws, ws, C});
  return {p, {Hp, Wp}};
}

Tensor windowUnpartition(const Tensor& windows, int64_t ws, std::pair<int64_t, int64_t> pad_hw,
                         std::pair<int64_t, int64_t> hw) {
  const auto [Hp, Wp] = pad_hw;
  const auto [H, W] = hw;
  const int64_t B = windows.size(0) / (Hp * Wp / ws / ws);
  Tensor x = windows.reshape({B, Hp / ws, Wp / ws, ws, ws, -1}).permute({0, 1, 3, 2, 4, 5}).contiguous().view({B, Hp, Wp, -1});
  if (Hp > H || Wp > W) x = x.slice(1, 0, H).slice(2, 0, W).contiguous();
  return x;
}

std::shared_ptr<ImageEncoder> makeVitEncoder(const VitConfig& cfg, int out_chans) {
  return std::make_shared<VitEncoder>(cfg, out_chans);
}

}  // namespace crackscan::sam
