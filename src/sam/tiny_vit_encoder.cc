// MobileSAM's TinyViT image encoder (Zhang et al. 2023; TinyViT-5M, Wu et al. 2022): conv patch
// embedding, an MBConv stage, three window-attention stages with LeViT attention biases, conv neck.
#include <cmath>
#include <map>

#include "sam/layers.h"
#include "sam/model.h"

namespace crackscan::sam {

namespace nn = torch::nn;
namespace F = torch::nn::functional;
using torch::Tensor;

namespace {

using detail::conv;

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

}  // namespace

std::shared_ptr<ImageEncoder> makeTinyVitEncoder(const TinyVitConfig& cfg, int out_chans) {
  return std::make_shared<TinyVitEncoder>(cfg, out_chans);
}

}  // namespace crackscan::sam
