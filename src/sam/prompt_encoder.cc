// SAM's prompt encoder: sparse (points, boxes) and dense (mask) prompt embeddings.
#include "sam/prompt_encoder.h"

#include <cmath>

#include "sam/layers.h"

namespace crackscan::sam {

namespace nn = torch::nn;
using detail::conv;
using torch::Tensor;

namespace detail {

PositionEmbeddingRandomImpl::PositionEmbeddingRandomImpl(int num_pos_feats) {
  positional_encoding_gaussian_matrix =
      register_buffer("positional_encoding_gaussian_matrix", torch::randn({2, num_pos_feats}));
}

Tensor PositionEmbeddingRandomImpl::encode(const Tensor& coords01) {
  Tensor c = 2 * coords01 - 1;
  c = torch::matmul(c, positional_encoding_gaussian_matrix);
  c = (2 * M_PI) * c;
  return torch::cat({torch::sin(c), torch::cos(c)}, -1);
}

Tensor PositionEmbeddingRandomImpl::grid(int64_t h, int64_t w) {
  const auto opts = positional_encoding_gaussian_matrix.options();
  const Tensor g = torch::ones({h, w}, opts);
  const Tensor y = (g.cumsum(0) - 0.5) / static_cast<double>(h);
  const Tensor x = (g.cumsum(1) - 0.5) / static_cast<double>(w);
  return encode(torch::stack({x, y}, -1)).permute({2, 0, 1});
}

Tensor PositionEmbeddingRandomImpl::withCoords(const Tensor& coords, int64_t H, int64_t W) {
  Tensor c = coords.to(torch::kFloat32).clone();
  c.select(-1, 0).div_(static_cast<double>(W));
  c.select(-1, 1).div_(static_cast<double>(H));
  return encode(c);
}

}  // namespace detail

PromptEncoderImpl::PromptEncoderImpl(const SamConfig& c)
    : dim_(c.prompt_embed_dim), grid_(c.embeddingSize()), img_(c.imageSize()) {
  pe_layer = register_module("pe_layer", detail::PositionEmbeddingRandom(dim_ / 2));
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

PromptEmbeddings PromptEncoderImpl::forward(const PromptTensors& p) {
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

Tensor PromptEncoderImpl::densePe() { return pe_layer->grid(grid_, grid_).unsqueeze(0); }

}  // namespace crackscan::sam
