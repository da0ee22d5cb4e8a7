// MobileNetV3-Large backbone (Howard et al. 2019, table 1), module for module as torchvision's
// `mobilenet_v3_large(dilated=True).features`, so that its state dict keys are ours.
#include <vector>

#include "seg/model.h"

namespace crackscan::seg {

namespace nn = torch::nn;

namespace {

enum class Act { None, ReLU, HardSwish };

// torchvision's Conv2dNormActivation: conv (no bias), BN (eps 1e-3), optional activation; children
// "0", "1", "2" as there. A Sequential with a typed forward so that Sequentials can hold it.
class ConvNormActImpl : public nn::SequentialImpl {
 public:
  ConvNormActImpl(int in, int out, int k, int stride, int dilation, int groups, Act act) {
    push_back(nn::Conv2d(nn::Conv2dOptions(in, out, k)
                             .stride(stride)
                             .padding((k - 1) / 2 * dilation)
                             .dilation(dilation)
                             .groups(groups)
                             .bias(false)));
    push_back(nn::BatchNorm2d(nn::BatchNorm2dOptions(out).eps(1e-3).momentum(0.01)));
    if (act == Act::ReLU) push_back(nn::ReLU(true));
    if (act == Act::HardSwish)
      push_back(nn::Functional([](const torch::Tensor& x) { return torch::hardswish(x); }));
  }
  torch::Tensor forward(torch::Tensor x) { return nn::SequentialImpl::forward(std::move(x)); }
};
TORCH_MODULE(ConvNormAct);

ConvNormAct convNormAct(int in, int out, int k, int stride, int dilation, int groups, Act act) {
  return ConvNormAct(in, out, k, stride, dilation, groups, act);
}

// Squeeze-and-excitation: global mean -> fc1 (ReLU) -> fc2 (hard sigmoid) -> channel scale.
class SqueezeExcitationImpl : public nn::Module {
 public:
  SqueezeExcitationImpl(int channels, int squeeze) {
    fc1_ = register_module("fc1", nn::Conv2d(nn::Conv2dOptions(channels, squeeze, 1).bias(true)));
    fc2_ = register_module("fc2", nn::Conv2d(nn::Conv2dOptions(squeeze, channels, 1).bias(true)));
  }
  torch::Tensor forward(const torch::Tensor& x) {
    auto s = x.mean({2, 3}, true);
    s = torch::hardsigmoid(fc2_->forward(torch::relu(fc1_->forward(s))));
    return x * s;
  }

 private:
  nn::Conv2d fc1_{nullptr}, fc2_{nullptr};
};
TORCH_MODULE(SqueezeExcitation);

int makeDivisible(double v, int divisor = 8) {
  int n = std::max(divisor, static_cast<int>(v + divisor / 2.0) / divisor * divisor);
  if (n < 0.9 * v) n += divisor;
  return n;
}

struct BlockConf {
  int in, k, expanded, out;
  bool se;
  Act act;
  int stride, dilation;
};

// Inverted residual: [1x1 expand] -> kxk depthwise -> [SE] -> 1x1 project (+ identity).
class InvertedResidualImpl : public nn::Module {
 public:
  explicit InvertedResidualImpl(const BlockConf& c) : residual_(c.stride == 1 && c.in == c.out) {
    block_ = nn::Sequential();
    if (c.expanded != c.in) block_->push_back(convNormAct(c.in, c.expanded, 1, 1, 1, 1, c.act));
    const int stride = c.dilation > 1 ? 1 : c.stride;
    block_->push_back(convNormAct(c.expanded, c.expanded, c.k, stride, c.dilation, c.expanded, c.act));
    if (c.se) block_->push_back(SqueezeExcitation(c.expanded, makeDivisible(c.expanded / 4)));
    block_->push_back(convNormAct(c.expanded, c.out, 1, 1, 1, 1, Act::None));
    register_module("block", block_);
  }
  torch::Tensor forward(const torch::Tensor& x) {
    auto y = block_->forward(x);
    return residual_ ? y + x : y;
  }

 private:
  nn::Sequential block_{nullptr};
  bool residual_;
};
TORCH_MODULE(InvertedResidual);

}  // namespace

MobileNetV3BackboneImpl::MobileNetV3BackboneImpl() {
  const Act RE = Act::ReLU, HS = Act::HardSwish;
  // Howard et al. table 1 (torchvision's bneck_conf); the last stage dilated for output stride 16.
  const std::vector<BlockConf> conf = {
      {16, 3, 16, 16, false, RE, 1, 1},     {16, 3, 64, 24, false, RE, 2, 1},
      {24, 3, 72, 24, false, RE, 1, 1},     {24, 5, 72, 40, true, RE, 2, 1},
      {40, 5, 120, 40, true, RE, 1, 1},     {40, 5, 120, 40, true, RE, 1, 1},
      {40, 3, 240, 80, false, HS, 2, 1},    {80, 3, 200, 80, false, HS, 1, 1},
      {80, 3, 184, 80, false, HS, 1, 1},    {80, 3, 184, 80, false, HS, 1, 1},
      {80, 3, 480, 112, true, HS, 1, 1},    {112, 3, 672, 112, true, HS, 1, 1},
      {112, 5, 672, 160, true, HS, 2, 2},   {160, 5, 960, 160, true, HS, 1, 2},
      {160, 5, 960, 160, true, HS, 1, 2}};
  features_ = nn::Sequential();
  features_->push_back(convNormAct(3, 16, 3, 2, 1, 1, HS));
  for (const auto& c : conf) features_->push_back(InvertedResidual(c));
  features_->push_back(convNormAct(160, 960, 1, 1, 1, 1, HS));
  register_module("features", features_);
}

BackboneFeatures MobileNetV3BackboneImpl::forward(const torch::Tensor& x) {
  BackboneFeatures f;
  torch::Tensor y = x;
  int i = 0;
  for (auto& m : *features_) {
    y = m.forward(y);
    if (i++ == 3) f.low = y;  // after the second stride-2 block: stride 4, 24 channels
  }
  f.high = y;
  return f;
}

}  // namespace crackscan::seg
