#include "sam/model.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <stdexcept>

namespace crackscan::sam {

namespace nn = torch::nn;
namespace F = torch::nn::functional;
using torch::Tensor;

namespace {

std::string shapeStr(c10::IntArrayRef s) {
  std::string out = "[";
  for (size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + "]";
}

void require(bool ok, const std::string& field, const std::string& value) {
  if (!ok) throw std::invalid_argument("sam config: bad " + field + " = " + value);
}

nn::Conv2d conv(int in, int out, int k, int stride = 1, int pad = 0, bool bias = true, int groups = 1) {
  return nn::Conv2d(nn::Conv2dOptions(in, out, k).stride(stride).padding(pad).bias(bias).groups(groups));
}

// Attention budget per chunk of (batch x heads): 64 M floats (256 MB), so ViT-H's global
// 4096 x 4096 attention does not need gigabytes at once. Chunking does not change the result.
constexpr int64_t kAttnChunkElems = int64_t(64) << 20;

// ============================================================================ ViT encoder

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

// Transformer MLP (lin1 -> act -> lin2).
class MlpBlockImpl : public nn::Module {
 public:
  MlpBlockImpl(int dim, int hidden, bool gelu) : gelu_(gelu) {
    lin1 = register_module("lin1", nn::Linear(dim, hidden));
    lin2 = register_module("lin2", nn::Linear(hidden, dim));
  }
  Tensor forward(const Tensor& x) {
    const Tensor h = lin1(x);
    return lin2(gelu_ ? F::gelu(h) : torch::relu(h));
  }
  nn::Linear lin1{nullptr}, lin2{nullptr};

 private:
  bool gelu_;
};
TORCH_MODULE(MlpBlock);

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

// ============================================================================ TinyViT encoder

// Conv (no bias) + BatchNorm, children "c" and "bn".
class Conv2dBNImpl : public nn::Module {
 public:
  Conv2dBNImpl(int a, int b, int ks = 1, int stride = 1, int pad = 0, int groups = 1) {
    c = register_module("c", conv(a, b, ks, stride, pad, false, groups));
    bn = register_module("bn", nn::BatchNorm2d(b));
  }
  Tensor forward(const Tensor& x) { return bn(c(x)); }
  nn::Conv2d c{nullptr};
  nn::BatchNorm2d bn{nullptr};
};
TORCH_MODULE(Conv2dBN);

class TinyPatchEmbedImpl : public nn::Module {
 public:
  explicit TinyPatchEmbedImpl(int dim) {
    seq = register_module("seq", nn::Sequential(Conv2dBN(3, dim / 2, 3, 2, 1), nn::GELU(),
                                                Conv2dBN(dim / 2, dim, 3, 2, 1)));
  }
  Tensor forward(const Tensor& x) { return seq->forward(x); }
  nn::Sequential seq{nullptr};
};
TORCH_MODULE(TinyPatchEmbed);

// Inverted residual (MobileNetV2) block of TinyViT's first stage.
class MBConvImpl : public nn::Module {
 public:
  MBConvImpl(int dim, double expand) {
    const int hidden = static_cast<int>(dim * expand);
    conv1 = register_module("conv1", Conv2dBN(dim, hidden, 1));
    conv2 = register_module("conv2", Conv2dBN(hidden, hidden, 3, 1, 1, hidden));
    conv3 = register_module("conv3", Conv2dBN(hidden, dim, 1));
  }
  Tensor forward(const Tensor& x) {
    Tensor h = F::gelu(conv1(x));
    h = F::gelu(conv2(h));
    h = conv3(h);
    return F::gelu(h + x);
  }
  Conv2dBN conv1{nullptr}, conv2{nullptr}, conv3{nullptr};
};
TORCH_MODULE(MBConv);

// Conv patch merging; MobileSAM keeps the resolution at the last merge (stride 1) so the
// encoder ends at 1/16 of the input like SAM's ViT.
class PatchMergingImpl : public nn::Module {
 public:
  PatchMergingImpl(int64_t res, int dim, int out_dim, int stride) : res_(res) {
    conv1 = register_module("conv1", Conv2dBN(dim, out_dim, 1));
    conv2 = register_module("conv2", Conv2dBN(out_dim, out_dim, 3, stride, 1, out_dim));
    conv3 = register_module("conv3", Conv2dBN(out_dim, out_dim, 1));
  }
  // x: [B, C, H, W] or [B, H*W, C] -> [B, L', C']
  Tensor forward(Tensor x) {
    if (x.dim() == 3) x = x.reshape({x.size(0), res_, res_, -1}).permute({0, 3, 1, 2});
    x = F::gelu(conv1(x));
    x = F::gelu(conv2(x));
    x = conv3(x);
    return x.flatten(2).transpose(1, 2);
  }
  Conv2dBN conv1{nullptr}, conv2{nullptr}, conv3{nullptr};

 private:
  int64_t res_;
};
TORCH_MODULE(PatchMerging);

// TinyViT attention: per-head [q | k | v] channel groups and a learned bias per relative offset
// (|dy|, |dx|) within the window (LeViT-style attention biases).
class TinyAttentionImpl : public nn::Module {
 public:
  TinyAttentionImpl(int dim, int heads, int64_t res) : heads_(heads) {
    key_dim_ = dim / heads;
    scale_ = std::pow(static_cast<double>(key_dim_), -0.5);
    norm = register_module("norm", nn::LayerNorm(nn::LayerNormOptions({dim})));
    qkv = register_module("qkv", nn::Linear(dim, 3 * key_dim_ * heads));
    proj = register_module("proj", nn::Linear(key_dim_ * heads, dim));
    std::map<std::pair<int64_t, int64_t>, int64_t> offsets;
    std::vector<int64_t> idxs;
    const int64_t N = res * res;
    for (int64_t p1 = 0; p1 < N; ++p1)
      for (int64_t p2 = 0; p2 < N; ++p2) {
        const auto off = std::make_pair(std::abs(p1 / res - p2 / res), std::abs(p1 % res - p2 % res));
        auto it = offsets.find(off);
        if (it == offsets.end()) it = offsets.emplace(off, static_cast<int64_t>(offsets.size())).first;
        idxs.push_back(it->second);
      }
    attention_biases = register_parameter("attention_biases",
                                          torch::zeros({heads, static_cast<int64_t>(offsets.size())}));
    attention_bias_idxs = register_buffer("attention_bias_idxs",
                                          torch::tensor(idxs, torch::kLong).view({N, N}));
  }
  Tensor forward(const Tensor& x) {
    const int64_t B = x.size(0), N = x.size(1);
    const auto parts = qkv(norm(x)).view({B, N, heads_, -1}).split_with_sizes({key_dim_, key_dim_, key_dim_}, 3);
    const Tensor q = parts[0].permute({0, 2, 1, 3}), k = parts[1].permute({0, 2, 1, 3}),
                 v = parts[2].permute({0, 2, 1, 3});
    const Tensor bias = attention_biases.index({torch::indexing::Slice(), attention_bias_idxs});
    const Tensor attn = (torch::matmul(q, k.transpose(-2, -1)) * scale_ + bias).softmax(-1);
    return proj(torch::matmul(attn, v).transpose(1, 2).reshape({B, N, -1}));
  }
  nn::LayerNorm norm{nullptr};
  nn::Linear qkv{nullptr}, proj{nullptr};
  Tensor attention_biases, attention_bias_idxs;

 private:
  int64_t heads_, key_dim_;
  double scale_;
};
TORCH_MODULE(TinyAttention);

class TinyMlpImpl : public nn::Module {
 public:
  TinyMlpImpl(int dim, int hidden) {
    norm = register_module("norm", nn::LayerNorm(nn::LayerNormOptions({dim})));
    fc1 = register_module("fc1", nn::Linear(dim, hidden));
    fc2 = register_module("fc2", nn::Linear(hidden, dim));
  }
  Tensor forward(const Tensor& x) { return fc2(F::gelu(fc1(norm(x)))); }
  nn::LayerNorm norm{nullptr};
  nn::Linear fc1{nullptr}, fc2{nullptr};
};
TORCH_MODULE(TinyMlp);

// Window attention (zero padding to whole windows) + depthwise local conv + MLP.
class TinyViTBlockImpl : public nn::Module {
 public:
  TinyViTBlockImpl(int dim, int64_t res, int heads, int ws, double mlp_ratio, int local_conv)
      : res_(res), ws_(ws) {
    attn = register_module("attn", TinyAttention(dim, heads, ws));
    mlp = register_module("mlp", TinyMlp(dim, static_cast<int>(dim * mlp_ratio)));
    local_conv_ = register_module("local_conv", Conv2dBN(dim, dim, local_conv, 1, local_conv / 2, dim));
  }
  // x: [B, L, C] with L = res * res
  Tensor forward(const Tensor& x) {
    const int64_t B = x.size(0), L = x.size(1), C = x.size(2), H = res_, W = res_;
    Tensor h;
    if (H == ws_ && W == ws_) {
      h = attn(x);
    } else {
      h = x.reshape({B, H, W, C});
      const int64_t pad_b = (ws_ - H % ws_) % ws_, pad_r = (ws_ - W % ws_) % ws_;
      if (pad_b > 0 || pad_r > 0) h = F::pad(h, F::PadFuncOptions({0, 0, 0, pad_r, 0, pad_b}));
      const int64_t pH = H + pad_b, pW = W + pad_r, nH = pH / ws_, nW = pW / ws_;
      h = h.reshape({B, nH, ws_, nW, ws_, C}).transpose(2, 3).reshape({B * nH * nW, ws_ * ws_, C});
      h = attn(h);
      h = h.reshape({B, nH, nW, ws_, ws_, C}).transpose(2, 3).reshape({B, pH, pW, C});
      if (pad_b > 0 || pad_r > 0) h = h.slice(1, 0, H).slice(2, 0, W).contiguous();
      h = h.reshape({B, L, C});
    }
    Tensor y = x + h;
    y = local_conv_(y.transpose(1, 2).reshape({B, C, H, W}));
    y = y.reshape({B, C, L}).transpose(1, 2);
    return y + mlp(y);
  }
  TinyAttention attn{nullptr};
  TinyMlp mlp{nullptr};
  Conv2dBN local_conv_{nullptr};

 private:
  int64_t res_, ws_;
};
TORCH_MODULE(TinyViTBlock);

// One TinyViT stage: blocks (MBConv in stage 0, TinyViT blocks after) + optional patch merging.
class TinyStageImpl : public nn::Module {
 public:
  TinyStageImpl(const TinyVitConfig& c, int i, int64_t res) {
    const int dim = c.embed_dims[i];
    blocks = register_module("blocks", nn::ModuleList());
    for (int b = 0; b < c.depths[i]; ++b) {
      if (i == 0) {
        MBConv m(dim, c.mbconv_expand_ratio);
        blocks->push_back(m);
        mb_.push_back(m);
      } else {
        TinyViTBlock t(dim, res, c.num_heads[i], c.window_sizes[i], c.mlp_ratio, c.local_conv_size);
        blocks->push_back(t);
        vit_.push_back(t);
      }
    }
    const int last = static_cast<int>(c.embed_dims.size()) - 1;
    if (i < last) {
      const int stride = i + 1 == last ? 1 : 2;
      downsample = register_module("downsample", PatchMerging(res, dim, c.embed_dims[i + 1], stride));
    }
  }
  Tensor forward(Tensor x) {
    for (auto& m : mb_) x = m(x);
    for (auto& t : vit_) x = t(x);
    if (downsample) x = downsample(x);
    return x;
  }
  nn::ModuleList blocks{nullptr};
  PatchMerging downsample{nullptr};

 private:
  std::vector<MBConv> mb_;
  std::vector<TinyViTBlock> vit_;
};
TORCH_MODULE(TinyStage);

class TinyVitEncoder : public ImageEncoder {
 public:
  TinyVitEncoder(const TinyVitConfig& c, int out_chans) : grid_(c.img_size / 16) {
    patch_embed_ = register_module("patch_embed", TinyPatchEmbed(c.embed_dims[0]));
    layers_ = register_module("layers", nn::ModuleList());
    const int64_t patches = c.img_size / 4;
    const int n = static_cast<int>(c.embed_dims.size());
    for (int i = 0; i < n; ++i) {
      // Resolutions 1/4, 1/8, 1/16, 1/16 (the last merge keeps the resolution).
      const int shift = i == n - 1 ? i - 1 : i;
      TinyStage s(c, i, patches >> shift);
      layers_->push_back(s);
      stages_.push_back(s);
    }
    const int last = c.embed_dims.back();
    norm_head_ = register_module("norm_head", nn::LayerNorm(nn::LayerNormOptions({last})));
    if (c.num_classes > 0) head_ = register_module("head", nn::Linear(last, c.num_classes));
    neck_ = register_module("neck", nn::Sequential(conv(last, out_chans, 1, 1, 0, false), LayerNorm2d(out_chans),
                                                   conv(out_chans, out_chans, 3, 1, 1, false),
                                                   LayerNorm2d(out_chans)));
  }
  Tensor forward(const Tensor& x) override {
    Tensor h = patch_embed_(x);
    for (auto& s : stages_) h = s(h);
    const int64_t B = h.size(0), C = h.size(2);
    return neck_->forward(h.reshape({B, grid_, grid_, C}).permute({0, 3, 1, 2}));
  }

 private:
  int64_t grid_;
  TinyPatchEmbed patch_embed_{nullptr};
  nn::ModuleList layers_{nullptr};
  std::vector<TinyStage> stages_;
  nn::LayerNorm norm_head_{nullptr};
  nn::Linear head_{nullptr};
  nn::Sequential neck_{nullptr};
};

// ============================================================================ prompt encoder

// Random Fourier features of normalised coordinates (Tancik et al. 2020): [sin, cos](2*pi*(2p-1)G).
class PositionEmbeddingRandomImpl : public nn::Module {
 public:
  explicit PositionEmbeddingRandomImpl(int num_pos_feats) {
    positional_encoding_gaussian_matrix =
        register_buffer("positional_encoding_gaussian_matrix", torch::randn({2, num_pos_feats}));
  }
  Tensor encode(const Tensor& coords01) {
    Tensor c = 2 * coords01 - 1;
    c = torch::matmul(c, positional_encoding_gaussian_matrix);
    c = (2 * M_PI) * c;
    return torch::cat({torch::sin(c), torch::cos(c)}, -1);
  }
  // [C, h, w] encoding of pixel centres of an h x w grid.
  Tensor grid(int64_t h, int64_t w) {
    const auto opts = positional_encoding_gaussian_matrix.options();
    const Tensor g = torch::ones({h, w}, opts);
    const Tensor y = (g.cumsum(0) - 0.5) / static_cast<double>(h);
    const Tensor x = (g.cumsum(1) - 0.5) / static_cast<double>(w);
    return encode(torch::stack({x, y}, -1)).permute({2, 0, 1});
  }
  // coords [..., 2] in pixels of an image of size (H, W).
  Tensor withCoords(const Tensor& coords, int64_t H, int64_t W) {
    Tensor c = coords.to(torch::kFloat32).clone();
    c.select(-1, 0).div_(static_cast<double>(W));
    c.select(-1, 1).div_(static_cast<double>(H));
    return encode(c);
  }
  Tensor positional_encoding_gaussian_matrix;
};
TORCH_MODULE(PositionEmbeddingRandom);

}  // namespace

class PromptEncoderImpl : public nn::Module {
 public:
  explicit PromptEncoderImpl(const SamConfig& c)
      : dim_(c.prompt_embed_dim), grid_(c.embeddingSize()), img_(c.imageSize()) {
    pe_layer = register_module("pe_layer", PositionEmbeddingRandom(dim_ / 2));
    point_embeddings = register_module("point_embeddings", nn::ModuleList());
    for (int i = 0; i < 4; ++i) {  // negative, positive, box top-left, box bottom-right
      nn::Embedding e(1, dim_);
      point_embeddings->push_back(e);
      points_.push_back(e);
    }
    not_a_point_embed = register_module("not_a_point_embed", nn::Embedding(1, dim_));
    const int m = c.mask_in_chans;
    mask_downscaling = register_module(
        "mask_downscaling",
        nn::Sequential(conv(1, m / 4, 2, 2), LayerNorm2d(m / 4), nn::GELU(), conv(m / 4, m, 2, 2),
                       LayerNorm2d(m), nn::GELU(), conv(m, dim_, 1)));
    no_mask_embed = register_module("no_mask_embed", nn::Embedding(1, dim_));
  }

  PromptEmbeddings forward(const PromptTensors& p) {
    const auto opts = not_a_point_embed->weight.options();
    int64_t bs = 1;
    if (p.points.defined()) bs = p.points.size(0);
    else if (p.boxes.defined()) bs = p.boxes.size(0);
    else if (p.masks.defined()) bs = p.masks.size(0);
    PromptEmbeddings out;
    out.sparse = torch::empty({bs, 0, dim_}, opts);
    if (p.points.defined()) {
      Tensor pts = p.points.to(opts) + 0.5;  // pixel centres
      Tensor labels = p.labels.to(opts);
      if (!p.boxes.defined()) {  // a padding point stands in for the missing box
        pts = torch::cat({pts, torch::zeros({bs, 1, 2}, opts)}, 1);
        labels = torch::cat({labels, -torch::ones({bs, 1}, opts)}, 1);
      }
      Tensor e = pe_layer->withCoords(pts, img_, img_);
      const Tensor l = labels.unsqueeze(-1);
      e = torch::where(l == -1, not_a_point_embed->weight, e);
      for (int k = 0; k < 4; ++k) e = torch::where(l == k, e + points_[k]->weight, e);
      out.sparse = torch::cat({out.sparse, e}, 1);
    }
    if (p.boxes.defined()) {
      const Tensor corners = (p.boxes.to(opts) + 0.5).reshape({-1, 2, 2});
      Tensor e = pe_layer->withCoords(corners, img_, img_);
      e = torch::stack({e.select(1, 0) + points_[2]->weight.squeeze(0),
                        e.select(1, 1) + points_[3]->weight.squeeze(0)}, 1);
      out.sparse = torch::cat({out.sparse, e}, 1);
    }
    if (p.masks.defined())
      out.dense = mask_downscaling->forward(p.masks.to(opts));
    else
      out.dense = no_mask_embed->weight.reshape({1, -1, 1, 1}).expand({bs, -1, grid_, grid_});
    return out;
  }
  Tensor densePe() { return pe_layer->grid(grid_, grid_).unsqueeze(0); }

  PositionEmbeddingRandom pe_layer{nullptr};
  nn::ModuleList point_embeddings{nullptr};
  nn::Embedding not_a_point_embed{nullptr}, no_mask_embed{nullptr};
  nn::Sequential mask_downscaling{nullptr};

 private:
  int64_t dim_, grid_, img_;
  std::vector<nn::Embedding> points_;
};

namespace {

// ============================================================================ mask decoder

// Attention with an optional down-projection of q/k/v (SAM transformer.Attention).
class DecoderAttentionImpl : public nn::Module {
 public:
  DecoderAttentionImpl(int dim, int heads, int downsample) : heads_(heads) {
    const int internal = dim / downsample;
    q_proj = register_module("q_proj", nn::Linear(dim, internal));
    k_proj = register_module("k_proj", nn::Linear(dim, internal));
    v_proj = register_module("v_proj", nn::Linear(dim, internal));
    out_proj = register_module("out_proj", nn::Linear(internal, dim));
  }
  Tensor forward(const Tensor& q_in, const Tensor& k_in, const Tensor& v_in) {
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
  nn::Linear q_proj{nullptr}, k_proj{nullptr}, v_proj{nullptr}, out_proj{nullptr};

 private:
  int64_t heads_;
};
TORCH_MODULE(DecoderAttention);

// Token self-attention, token->image and image->token cross-attention (SAM fig. 14).
class TwoWayBlockImpl : public nn::Module {
 public:
  TwoWayBlockImpl(const SamConfig& c, bool skip_first_layer_pe) : skip_pe_(skip_first_layer_pe) {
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
  std::pair<Tensor, Tensor> forward(Tensor queries, Tensor keys, const Tensor& query_pe, const Tensor& key_pe) {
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
  DecoderAttention self_attn{nullptr}, cross_attn_token_to_image{nullptr}, cross_attn_image_to_token{nullptr};
  nn::LayerNorm norm1{nullptr}, norm2{nullptr}, norm3{nullptr}, norm4{nullptr};
  MlpBlock mlp{nullptr};

 private:
  bool skip_pe_;
};
TORCH_MODULE(TwoWayBlock);

class TwoWayTransformerImpl : public nn::Module {
 public:
  explicit TwoWayTransformerImpl(const SamConfig& c) {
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
  // image [B,C,h,w], pe [B,C,h,w], tokens [B,N,C] -> (tokens [B,N,C], image [B,hw,C])
  std::pair<Tensor, Tensor> forward(const Tensor& image, const Tensor& image_pe, const Tensor& tokens) {
    const Tensor img = image.flatten(2).permute({0, 2, 1});
    const Tensor pe = image_pe.flatten(2).permute({0, 2, 1});
    Tensor queries = tokens, keys = img;
    for (auto& b : blocks_) std::tie(queries, keys) = b(queries, keys, tokens, pe);
    const Tensor q = queries + tokens, k = keys + pe;
    queries = norm_final_attn(queries + final_attn_token_to_image(q, k, keys));
    return {queries, keys};
  }
  nn::ModuleList layers{nullptr};
  DecoderAttention final_attn_token_to_image{nullptr};
  nn::LayerNorm norm_final_attn{nullptr};

 private:
  std::vector<TwoWayBlock> blocks_;
};
TORCH_MODULE(TwoWayTransformer);

// MLP with ReLU between layers (hypernetworks, IoU head).
class HeadMlpImpl : public nn::Module {
 public:
  HeadMlpImpl(int in, int hidden, int out, int depth) {
    layers = register_module("layers", nn::ModuleList());
    for (int i = 0; i < depth; ++i) {
      nn::Linear l(i == 0 ? in : hidden, i == depth - 1 ? out : hidden);
      layers->push_back(l);
      lin_.push_back(l);
    }
  }
  Tensor forward(Tensor x) {
    for (size_t i = 0; i < lin_.size(); ++i) {
      x = lin_[i](x);
      if (i + 1 < lin_.size()) x = torch::relu(x);
    }
    return x;
  }
  nn::ModuleList layers{nullptr};

 private:
  std::vector<nn::Linear> lin_;
};
TORCH_MODULE(HeadMlp);

}  // namespace

class MaskDecoderImpl : public nn::Module {
 public:
  explicit MaskDecoderImpl(const SamConfig& c) : num_mask_tokens_(c.num_multimask_outputs + 1) {
    const int d = c.prompt_embed_dim;
    transformer = register_module("transformer", TwoWayTransformer(c));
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

  DecoderOutput forward(const Tensor& image_embedding, const Tensor& image_pe, const PromptEmbeddings& p,
                        bool multimask) {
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

  TwoWayTransformer transformer{nullptr};
  nn::Embedding iou_token{nullptr}, mask_tokens{nullptr};
  nn::Sequential output_upscaling{nullptr};
  nn::ModuleList output_hypernetworks_mlps{nullptr};
  HeadMlp iou_prediction_head{nullptr};

 private:
  int num_mask_tokens_;
  std::vector<HeadMlp> hyper_;
};

// ============================================================================ public pieces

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

LayerNorm2dImpl::LayerNorm2dImpl(int channels, double eps) : eps_(eps) {
  weight = register_parameter("weight", torch::ones({channels}));
  bias = register_parameter("bias", torch::zeros({channels}));
}

Tensor LayerNorm2dImpl::forward(const Tensor& x) {
  // Biased variance over channels, per pixel; same op order as SAM's LayerNorm2d.
  const Tensor u = x.mean(1, true);
  const Tensor s = (x - u).pow(2).mean(1, true);
  const Tensor y = (x - u) / torch::sqrt(s + eps_);
  return weight.view({1, -1, 1, 1}) * y + bias.view({1, -1, 1, 1});
}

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

std::shared_ptr<ImageEncoder> makeTinyVitEncoder(const TinyVitConfig& cfg, int out_chans) {
  return std::make_shared<TinyVitEncoder>(cfg, out_chans);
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

namespace {

bool nonPersistent(const std::string& key) {
  const std::string s = ".attention_bias_idxs";
  return key.size() >= s.size() && key.compare(key.size() - s.size(), s.size(), s) == 0;
}

// Parameters and buffers by full key, module by module (PyTorch's state_dict order).
std::vector<std::pair<std::string, Tensor>> namedTensors(SamImpl& net) {
  std::vector<std::pair<std::string, Tensor>> out;
  for (const auto& m : net.named_modules("", true)) {
    const std::string prefix = m.key().empty() ? "" : m.key() + ".";
    for (const auto& p : m.value()->named_parameters(false))
      if (p.value().defined()) out.emplace_back(prefix + p.key(), p.value());
    for (const auto& b : m.value()->named_buffers(false))
      if (b.value().defined()) out.emplace_back(prefix + b.key(), b.value());
  }
  return out;
}

bool optionalKey(const SamImpl& net, const std::string& key) {
  if (!net.config().tiny_vit) return false;
  return nonPersistent(key) || key.rfind("image_encoder.norm_head.", 0) == 0 ||
         key.rfind("image_encoder.head.", 0) == 0;
}

std::string joinList(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += "\n  " + x;
  return s;
}

}  // namespace

std::vector<std::string> officialKeys(SamImpl& net) {
  std::vector<std::string> keys;
  for (const auto& [k, t] : namedTensors(net))
    if (!nonPersistent(k)) keys.push_back(k);
  return keys;
}

StateDict samStateDict(SamImpl& net) {
  StateDict sd;
  for (const auto& [k, t] : namedTensors(net))
    if (!nonPersistent(k)) sd.add(k, t.detach().to(torch::kCPU).contiguous());
  return sd;
}

void loadSamWeights(SamImpl& net, const StateDict& sd, const std::string& what) {
  const auto named = namedTensors(net);
  std::set<std::string> expected;
  std::vector<std::string> missing, unexpected, misshaped;
  for (const auto& [k, t] : named) {
    expected.insert(k);
    if (!sd.has(k)) {
      if (!optionalKey(net, k) && !nonPersistent(k)) missing.push_back(k + " " + shapeStr(t.sizes()));
      continue;
    }
    const Tensor& s = sd.at(k);
    if (s.sizes() != t.sizes())
      misshaped.push_back(k + ": file " + shapeStr(s.sizes()) + ", model " + shapeStr(t.sizes()));
  }
  for (const auto& k : sd.keys)
    if (!expected.count(k)) unexpected.push_back(k + " " + shapeStr(sd.at(k).sizes()));
  if (!missing.empty() || !unexpected.empty() || !misshaped.empty()) {
    std::string msg = what + " does not match SAM model '" + net.config().model + "':";
    if (!missing.empty()) msg += "\n" + std::to_string(missing.size()) + " missing key(s):" + joinList(missing);
    if (!unexpected.empty()) msg += "\n" + std::to_string(unexpected.size()) + " unexpected key(s):" + joinList(unexpected);
    if (!misshaped.empty()) msg += "\n" + std::to_string(misshaped.size()) + " mis-shaped key(s):" + joinList(misshaped);
    throw std::runtime_error(msg);
  }
  torch::NoGradGuard ng;
  for (auto& [k, t] : named)
    if (sd.has(k)) t.copy_(sd.at(k));
}

Sam loadSam(const SamConfig& cfg, const std::string& path, torch::Device device) {
  if (!std::filesystem::exists(path)) throw std::runtime_error("sam: no checkpoint file '" + path + "'");
  Sam net(cfg);
  const StateDict sd = readStateDict(path);
  loadSamWeights(*net, sd, "checkpoint '" + path + "'");
  net->to(device);
  net->eval();
  return net;
}

Sam randomSam(const SamConfig& cfg, uint64_t seed) {
  torch::manual_seed(seed);
  Sam net(cfg);
  torch::NoGradGuard ng;
  auto ends = [](const std::string& k, const std::string& s) {
    return k.size() >= s.size() && k.compare(k.size() - s.size(), s.size(), s) == 0;
  };
  for (auto& [k, t] : namedTensors(*net)) {
    if (!t.is_floating_point()) continue;
    if (ends(k, "rel_pos_h") || ends(k, "rel_pos_w") || ends(k, "pos_embed")) t.normal_(0.0, 0.02);
    else if (ends(k, "attention_biases")) t.normal_(0.0, 0.1);
    else if (ends(k, "running_var")) t.uniform_(0.5, 1.5);
    else if (ends(k, "running_mean")) t.normal_(0.0, 0.1);
    else if (t.dim() == 1 && ends(k, ".weight")) t.normal_(1.0, 0.1);  // norm scales
    else if (t.dim() == 1 && ends(k, ".bias")) t.normal_(0.0, 0.02);
  }
  net->eval();
  return net;
}

int64_t parameterCount(torch::nn::Module& m) {
  int64_t n = 0;
  for (const auto& p : m.parameters()) n += p.numel();
  return n;
}

}  // namespace crackscan::sam
