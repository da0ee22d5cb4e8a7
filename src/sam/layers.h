#pragma once
// Building blocks shared by SAM's image encoders, prompt encoder and mask decoder (internal to
// crackscan_sam; the public LayerNorm2d is declared in sam/model.h and defined in layers.cc).
#include <torch/torch.h>

namespace crackscan::sam::detail {

inline torch::nn::Conv2d conv(int in, int out, int k, int stride = 1, int pad = 0, bool bias = true,
                              int groups = 1) {
  namespace nn = torch::nn;
  return nn::Conv2d(nn::Conv2dOptions(in, out, k).stride(stride).padding(pad).bias(bias).groups(groups));
}

// Transformer MLP (lin1 -> act -> lin2): GELU in the ViT blocks, ReLU in the two-way transformer.
class MlpBlockImpl : public torch::nn::Module {
 public:
  MlpBlockImpl(int dim, int hidden, bool gelu) : gelu_(gelu) {
    lin1 = register_module("lin1", torch::nn::Linear(dim, hidden));
    lin2 = register_module("lin2", torch::nn::Linear(hidden, dim));
  }
  torch::Tensor forward(const torch::Tensor& x) {
    const torch::Tensor h = lin1(x);
    return lin2(gelu_ ? torch::nn::functional::gelu(h) : torch::relu(h));
  }
  torch::nn::Linear lin1{nullptr}, lin2{nullptr};

 private:
  bool gelu_;
};
TORCH_MODULE(MlpBlock);

}  // namespace crackscan::sam::detail
