#include "seg/model.h"

#include <stdexcept>

namespace crackscan::seg {

namespace nn = torch::nn;

void SegModelConfig::check() const {
  if (backbone != "resnet18" && backbone != "resnet34" && backbone != "resnet50" &&
      backbone != "resnet101" && backbone != "mobilenet_v3_large")
    throw std::invalid_argument("SegModelConfig.backbone: unknown '" + backbone +
                                "' (resnet18|resnet34|resnet50|resnet101|mobilenet_v3_large)");
  if (backbone == "mobilenet_v3_large" && output_stride != 16)
    throw std::invalid_argument("SegModelConfig.output_stride must be 16 for mobilenet_v3_large");
  if (width < 4) throw std::invalid_argument("SegModelConfig.width must be >= 4");
  if (output_stride != 8 && output_stride != 16)
    throw std::invalid_argument("SegModelConfig.output_stride must be 8 or 16");
  if (aspp_channels < 4) throw std::invalid_argument("SegModelConfig.aspp_channels must be >= 4");
  if (aspp_rates.empty()) throw std::invalid_argument("SegModelConfig.aspp_rates is empty");
  for (int r : aspp_rates)
    if (r < 1) throw std::invalid_argument("SegModelConfig.aspp_rates must be >= 1");
  if (low_level_channels < 1 || decoder_channels < 4)
    throw std::invalid_argument("SegModelConfig.low_level_channels/decoder_channels too small");
  if (dropout < 0 || dropout >= 1) throw std::invalid_argument("SegModelConfig.dropout not in [0,1)");
}

SegModelConfig SegModelConfig::paperResNet101() {
  SegModelConfig c;
  c.backbone = "resnet101";
  c.width = 64;
  c.aspp_channels = 256;
  c.low_level_channels = 48;
  c.decoder_channels = 256;
  return c;
}

namespace {

nn::Conv2d conv(int in, int out, int k, int stride = 1, int dilation = 1) {
  return nn::Conv2d(nn::Conv2dOptions(in, out, k)
                        .stride(stride)
                        .padding(dilation * (k / 2))
                        .dilation(dilation)
                        .bias(false));
}

nn::Sequential convBnRelu(int in, int out, int k, int dilation = 1) {
  return nn::Sequential(conv(in, out, k, 1, dilation), nn::BatchNorm2d(out), nn::ReLU(true));
}

// ResNet basic block (two 3x3) or bottleneck (1x1-3x3-1x1, expansion 4).
class ResBlockImpl : public nn::Module {
 public:
  ResBlockImpl(int in, int planes, int stride, int dilation, bool bottleneck) {
    const int exp = bottleneck ? 4 : 1;
    if (bottleneck) {
      body_ = nn::Sequential(conv(in, planes, 1), nn::BatchNorm2d(planes), nn::ReLU(true),
                             conv(planes, planes, 3, stride, dilation), nn::BatchNorm2d(planes),
                             nn::ReLU(true), conv(planes, planes * exp, 1),
                             nn::BatchNorm2d(planes * exp));
    } else {
      body_ = nn::Sequential(conv(in, planes, 3, stride, dilation), nn::BatchNorm2d(planes),
                             nn::ReLU(true), conv(planes, planes, 3, 1, dilation),
                             nn::BatchNorm2d(planes));
    }
    register_module("body", body_);
    if (stride != 1 || in != planes * exp) {
      down_ = nn::Sequential(conv(in, planes * exp, 1, stride), nn::BatchNorm2d(planes * exp));
      register_module("down", down_);
    }
  }
  torch::Tensor forward(const torch::Tensor& x) {
    auto y = body_->forward(x);
    return torch::relu(y + (down_ ? down_->forward(x) : x));
  }

 private:
  nn::Sequential body_{nullptr}, down_{nullptr};
};
TORCH_MODULE(ResBlock);

}  // namespace

ResNetBackboneImpl::ResNetBackboneImpl(const SegModelConfig& cfg) {
  cfg.check();
  std::vector<int> blocks;
  bool bottleneck = false;
  if (cfg.backbone == "resnet18") blocks = {2, 2, 2, 2};
  if (cfg.backbone == "resnet34") blocks = {3, 4, 6, 3};
  if (cfg.backbone == "resnet50") blocks = {3, 4, 6, 3}, bottleneck = true;
  if (cfg.backbone == "resnet101") blocks = {3, 4, 23, 3}, bottleneck = true;
  const int exp = bottleneck ? 4 : 1;
  const int w = cfg.width;
  stem_ = nn::Sequential(nn::Conv2d(nn::Conv2dOptions(3, w, 7).stride(2).padding(3).bias(false)),
                         nn::BatchNorm2d(w), nn::ReLU(true),
                         nn::MaxPool2d(nn::MaxPool2dOptions(3).stride(2).padding(1)));
  // Atrous: replace the stride of the last stage(s) by dilation (multi-grid not used).
  const bool os8 = cfg.output_stride == 8;
  int in = w;
  auto make = [&](int planes, int n, int stride, int dilation) {
    nn::Sequential s;
    for (int i = 0; i < n; ++i) {
      // The first block of a dilated stage uses half the dilation (as in torchvision).
      const int d = (i == 0 && dilation > 1) ? std::max(1, dilation / 2) : dilation;
      s->push_back(ResBlock(in, planes, i == 0 ? stride : 1, d, bottleneck));
      in = planes * exp;
    }
    return s;
  };
  layer1_ = make(w, blocks[0], 1, 1);
  low_channels_ = in;
  layer2_ = make(2 * w, blocks[1], 2, 1);
  layer3_ = os8 ? make(4 * w, blocks[2], 1, 2) : make(4 * w, blocks[2], 2, 1);
  layer4_ = os8 ? make(8 * w, blocks[3], 1, 4) : make(8 * w, blocks[3], 1, 2);
  high_channels_ = in;
  register_module("stem", stem_);
  register_module("layer1", layer1_);
  register_module("layer2", layer2_);
  register_module("layer3", layer3_);
  register_module("layer4", layer4_);
}

BackboneFeatures ResNetBackboneImpl::forward(const torch::Tensor& x) {
  BackboneFeatures f;
  f.low = layer1_->forward(stem_->forward(x));
  f.high = layer4_->forward(layer3_->forward(layer2_->forward(f.low)));
  return f;
}

AsppImpl::AsppImpl(int in, int out, const std::vector<int>& rates, bool pooling, double dropout) {
  branches_.push_back(convBnRelu(in, out, 1));
  for (int r : rates) branches_.push_back(convBnRelu(in, out, 3, r));
  for (size_t i = 0; i < branches_.size(); ++i)
    register_module("branch" + std::to_string(i), branches_[i]);
  int n = static_cast<int>(branches_.size());
  if (pooling) {
    // No BatchNorm on the 1x1 pooled map: BN needs more than one value per channel in training.
    pool_ = nn::Sequential(nn::AdaptiveAvgPool2d(nn::AdaptiveAvgPool2dOptions({1, 1})),
                           nn::Conv2d(nn::Conv2dOptions(in, out, 1).bias(true)), nn::ReLU(true));
    register_module("pool", pool_);
    ++n;
  }
  project_ = nn::Sequential(conv(n * out, out, 1), nn::BatchNorm2d(out), nn::ReLU(true),
                            nn::Dropout(nn::DropoutOptions(dropout)));
  register_module("project", project_);
}

torch::Tensor AsppImpl::forward(const torch::Tensor& x) {
  std::vector<torch::Tensor> ys;
  for (auto& b : branches_) ys.push_back(b->forward(x));
  if (pool_) {
    auto p = pool_->forward(x);
    ys.push_back(p.expand({x.size(0), p.size(1), x.size(2), x.size(3)}));
  }
  return project_->forward(torch::cat(ys, 1));
}

DeepLabV3PlusImpl::DeepLabV3PlusImpl(const SegModelConfig& cfg) : cfg_(cfg) {
  cfg.check();
  int low_ch = 0, high_ch = 0;
  if (cfg.backbone == "mobilenet_v3_large") {
    mobilenet_ = register_module("backbone", MobileNetV3Backbone());
    low_ch = mobilenet_->lowChannels(), high_ch = mobilenet_->highChannels();
  } else {
    backbone_ = register_module("backbone", ResNetBackbone(cfg));
    low_ch = backbone_->lowChannels(), high_ch = backbone_->highChannels();
  }
  std::vector<int> rates = cfg.aspp_rates;
  if (cfg.output_stride == 8)
    for (int& r : rates) r *= 2;
  aspp_ = register_module("aspp", Aspp(high_ch, cfg.aspp_channels, rates, cfg.aspp_pooling, cfg.dropout));
  low_proj_ = register_module("low_proj", convBnRelu(low_ch, cfg.low_level_channels, 1));
  decoder_ = register_module(
      "decoder",
      nn::Sequential(conv(cfg.aspp_channels + cfg.low_level_channels, cfg.decoder_channels, 3),
                     nn::BatchNorm2d(cfg.decoder_channels), nn::ReLU(true),
                     conv(cfg.decoder_channels, cfg.decoder_channels, 3),
                     nn::BatchNorm2d(cfg.decoder_channels), nn::ReLU(true)));
  classifier_ = register_module(
      "classifier", nn::Conv2d(nn::Conv2dOptions(cfg.decoder_channels, 1, 1).bias(true)));
  // Kaiming init for convs, unit BN (LibTorch defaults are Kaiming-uniform with a=sqrt(5)).
  for (auto& m : modules(false)) {
    if (auto* c = m->as<nn::Conv2d>()) {
      nn::init::kaiming_normal_(c->weight, 0.0, torch::kFanOut, torch::kReLU);
    }
  }
  // Start the classifier at the crack prior (~3 %) so early BCE is not dominated by background.
  torch::NoGradGuard ng;
  classifier_->weight.normal_(0.0, 0.01);
  classifier_->bias.fill_(-3.5);
  // Channels-last: oneDNN convolutions are several times faster on CPU than the NCHW path.
  for (auto& p : parameters())
    if (p.dim() == 4) p.set_data(p.contiguous(at::MemoryFormat::ChannelsLast));
}

torch::Tensor DeepLabV3PlusImpl::forward(const torch::Tensor& x) {
  namespace F = torch::nn::functional;
  const auto size = std::vector<int64_t>{x.size(2), x.size(3)};
  const auto xc = x.contiguous(at::MemoryFormat::ChannelsLast);
  auto f = backbone_ ? backbone_->forward(xc) : mobilenet_->forward(xc);
  auto high = aspp_->forward(f.high);
  auto low = low_proj_->forward(f.low);
  high = F::interpolate(high, F::InterpolateFuncOptions()
                                  .size(std::vector<int64_t>{low.size(2), low.size(3)})
                                  .mode(torch::kBilinear)
                                  .align_corners(false));
  auto y = classifier_->forward(decoder_->forward(torch::cat({high, low}, 1)));
  return F::interpolate(
             y, F::InterpolateFuncOptions().size(size).mode(torch::kBilinear).align_corners(false))
      .contiguous();
}

torch::Device parseDevice(const std::string& name) {
  if (name == "cpu") return torch::Device(torch::kCPU);
  if (name != "cuda" && name.rfind("cuda:", 0) != 0)
    throw std::invalid_argument("device: unknown '" + name + "' (cpu | cuda | cuda:N)");
  if (!torch::cuda::is_available())
    throw std::runtime_error("device '" + name +
                             "': this build of LibTorch has no CUDA, or no CUDA GPU is visible; "
                             "see docs/pretrained.md to build against a CUDA LibTorch");
  try {
    return torch::Device(name);
  } catch (const std::exception& e) {
    throw std::invalid_argument("device: bad '" + name + "' (cpu | cuda | cuda:N)");
  }
}

int64_t parameterCount(torch::nn::Module& m) {
  int64_t n = 0;
  for (const auto& p : m.parameters()) n += p.numel();
  return n;
}

}  // namespace crackscan::seg
