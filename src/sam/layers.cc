// Building blocks shared by the encoders and the decoder: SAM's LayerNorm2d.
#include "sam/model.h"

namespace crackscan::sam {

using torch::Tensor;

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

}  // namespace crackscan::sam
